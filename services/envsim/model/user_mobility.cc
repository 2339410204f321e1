#include "services/envsim/model/user_mobility.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace tag::envsim {

UserMobility::UserMobility(const UserConfig& users, int uav_count, double area_size_m,
                           double slot_s)
    : cfg_(users),
      size_m_(area_size_m),
      slot_s_(slot_s),
      clustered_(users.distribution == UserDistribution::kClustered),
      group_count_(uav_count + 1) {
  pos_.x_m.resize(users.count);
  pos_.y_m.resize(users.count);
}

double UserMobility::Reflect(double v, bool* flipped) const {
  // Mirror at the borders of [0, size]; the clamp only guards steps longer than the area.
  if (v < 0.0) {
    *flipped = true;
    v = -v;
  } else if (v > size_m_) {
    *flipped = true;
    v = 2.0 * size_m_ - v;
  }
  return std::clamp(v, 0.0, size_m_);
}

void UserMobility::Reset(MobilityPhase phase, Rng& rng) {
  phase_ = phase;
  const int m_count = cfg_.count;
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
  if (clustered_) {
    std::uniform_real_distribution<double> in_margin(cfg_.cluster_margin_m,
                                                     size_m_ - cfg_.cluster_margin_m);
    centre_.resize(group_count_, 2);
    heading_rad_.resize(group_count_);
    for (int j = 0; j < group_count_; ++j) {
      centre_(j, 0) = in_margin(rng);
      centre_(j, 1) = in_margin(rng);
      heading_rad_[j] = angle(rng);
    }
    offset_.resize(m_count, 2);
    group_.resize(m_count);
    const double limit = cfg_.offset_limit_sigmas * cfg_.cluster_sigma_m;
    for (int m = 0; m < m_count; ++m) {
      group_[m] = static_cast<int>(static_cast<long>(m) * group_count_ / m_count);
      double ox = cfg_.cluster_sigma_m * normal_(rng), oy = cfg_.cluster_sigma_m * normal_(rng);
      const double r = std::hypot(ox, oy);
      if (r > limit) {
        ox *= limit / r;
        oy *= limit / r;
      }
      offset_(m, 0) = ox;
      offset_(m, 1) = oy;
      bool flipped = false;
      pos_.x_m[m] = Reflect(centre_(group_[m], 0) + ox, &flipped);
      pos_.y_m[m] = Reflect(centre_(group_[m], 1) + oy, &flipped);
    }
  } else {
    std::uniform_real_distribution<double> in_area(0.0, size_m_);
    vel_.resize(m_count, 2);
    mean_vel_.resize(m_count, 2);
    for (int m = 0; m < m_count; ++m) {
      pos_.x_m[m] = in_area(rng);
      pos_.y_m[m] = in_area(rng);
      const double h = angle(rng);
      mean_vel_(m, 0) = cfg_.gm_mean_speed_mps * std::cos(h);
      mean_vel_(m, 1) = cfg_.gm_mean_speed_mps * std::sin(h);
      vel_.row(m) = mean_vel_.row(m);  // start at the mean velocity
    }
  }
}

void UserMobility::Step(Rng& rng) {
  if (clustered_) {
    StepGroups(rng);
  } else {
    StepGaussMarkov(rng);
  }
}

void UserMobility::StepGroups(Rng& rng) {
  const double cx = 0.5 * size_m_, cy = 0.5 * size_m_;
  const double heading_std = cfg_.heading_noise_deg * std::numbers::pi / 180.0;
  const int m_count = cfg_.count;
  // One batch a slot: group heading noise first, then two per user offset.
  const double* z = noise_.Draw(rng, group_count_ + 2 * m_count);
  for (int j = 0; j < group_count_; ++j) {
    double& x = centre_(j, 0);
    double& y = centre_(j, 1);
    if (phase_ == MobilityPhase::kStandard) {
      heading_rad_[j] += heading_std * z[j];
      const double step = cfg_.group_speed_mps * slot_s_;
      x += step * std::cos(heading_rad_[j]);
      y += step * std::sin(heading_rad_[j]);
      bool fx = false, fy = false;
      x = Reflect(x, &fx);
      y = Reflect(y, &fy);
      if (fx) heading_rad_[j] = std::numbers::pi - heading_rad_[j];
      if (fy) heading_rad_[j] = -heading_rad_[j];
    } else {
      // Straight toward (merging) or away from (evacuation) the map centre.
      double dx = cx - x, dy = cy - y;
      const double dist = std::hypot(dx, dy);
      if (phase_ == MobilityPhase::kMerging) {
        const double step = std::min(cfg_.merging_speed_mps * slot_s_, dist);
        if (dist > 0) {
          x += dx / dist * step;
          y += dy / dist * step;
        }
      } else {
        double ux = -dx, uy = -dy;
        if (dist > 0) {
          ux /= dist;
          uy /= dist;
        } else {  // exactly at the centre: leave along the group's heading
          ux = std::cos(heading_rad_[j]);
          uy = std::sin(heading_rad_[j]);
        }
        bool flipped = false;
        x = Reflect(x + ux * cfg_.evacuation_speed_mps * slot_s_, &flipped);
        y = Reflect(y + uy * cfg_.evacuation_speed_mps * slot_s_, &flipped);
      }
    }
  }
  const double limit = cfg_.offset_limit_sigmas * cfg_.cluster_sigma_m;
  const double* walk = z + group_count_;
  for (int m = 0; m < m_count; ++m) {
    double ox = offset_(m, 0) + cfg_.offset_walk_std_m * walk[2 * m];
    double oy = offset_(m, 1) + cfg_.offset_walk_std_m * walk[2 * m + 1];
    const double r2 = ox * ox + oy * oy;
    if (r2 > limit * limit) {
      const double s = limit / std::sqrt(r2);
      ox *= s;
      oy *= s;
    }
    offset_(m, 0) = ox;
    offset_(m, 1) = oy;
    bool flipped = false;
    pos_.x_m[m] = Reflect(centre_(group_[m], 0) + ox, &flipped);
    pos_.y_m[m] = Reflect(centre_(group_[m], 1) + oy, &flipped);
  }
}

void UserMobility::StepGaussMarkov(Rng& rng) {
  const double a = cfg_.gm_memory;
  const double noise_scale = std::sqrt(1.0 - a * a) * cfg_.gm_noise_std_mps;
  const double cx = 0.5 * size_m_, cy = 0.5 * size_m_;
  const int m_count = cfg_.count;
  const double* z = noise_.Draw(rng, 2 * m_count);
  for (int m = 0; m < m_count; ++m) {
    double& x = pos_.x_m[m];
    double& y = pos_.y_m[m];
    if (phase_ != MobilityPhase::kStandard) {
      // The mean velocity points toward (merging) or away from (evacuation) the centre.
      const double sign = phase_ == MobilityPhase::kMerging ? 1.0 : -1.0;
      const double speed =
          phase_ == MobilityPhase::kMerging ? cfg_.merging_speed_mps : cfg_.evacuation_speed_mps;
      const double dx = sign * (cx - x), dy = sign * (cy - y);
      const double dist = std::hypot(dx, dy);
      if (dist > 1e-9) {
        mean_vel_(m, 0) = speed * dx / dist;
        mean_vel_(m, 1) = speed * dy / dist;
      }
    }
    double vx = a * vel_(m, 0) + (1.0 - a) * mean_vel_(m, 0) + noise_scale * z[2 * m];
    double vy = a * vel_(m, 1) + (1.0 - a) * mean_vel_(m, 1) + noise_scale * z[2 * m + 1];
    const double speed = std::hypot(vx, vy);
    if (speed > cfg_.max_speed_mps) {
      vx *= cfg_.max_speed_mps / speed;
      vy *= cfg_.max_speed_mps / speed;
    }
    bool fx = false, fy = false;
    x = Reflect(x + vx * slot_s_, &fx);
    y = Reflect(y + vy * slot_s_, &fy);
    if (fx) {
      vx = -vx;
      mean_vel_(m, 0) = -mean_vel_(m, 0);
    }
    if (fy) {
      vy = -vy;
      mean_vel_(m, 1) = -mean_vel_(m, 1);
    }
    vel_(m, 0) = vx;
    vel_(m, 1) = vy;
  }
}

}  // namespace tag::envsim
