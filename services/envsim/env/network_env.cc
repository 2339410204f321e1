#include "services/envsim/env/network_env.h"

#include <numeric>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

namespace tag::envsim {

namespace {
// The spec normalises observation distances by 1000 m (the area's side).
constexpr double kObsDistanceScale_m = 1000.0;
constexpr double kObsGridCell_m = 200.0;  // 3 x 3 cells centred on the UAV
}  // namespace

UavNetworkEnv::UavNetworkEnv(const SimConfig& cfg)
    : cfg_(cfg),
      channel_(ChannelParamsOf(cfg)),
      evaluator_(SlotEvaluatorParamsOf(cfg)),
      kinematics_(KinematicsParamsOf(cfg)),
      mobility_(cfg.users, cfg.uav.count, cfg.area.size_m, cfg.episode.slot_s) {
  spec_ = rollout::MakeEnvSpec(cfg.uav.count, cfg.users.count, cfg.episode.slots);
  const int k_count = cfg.uav.count + 1;
  nodes_.x_m.resize(k_count);
  nodes_.y_m.resize(k_count);
  nodes_.z_m.resize(k_count);
  active_.assign(k_count, true);
  speeds_.assign(cfg.uav.count, 0.0);
  uavs_.resize(cfg.uav.count);
  start_pos_m_.resize(cfg.uav.count);
  served_sum_x_m_.resize(k_count);
  served_sum_y_m_.resize(k_count);
  grid_share_.resize(cfg.users.count + 1);
  const float per_user = 1.0f / static_cast<float>(cfg.users.count);
  grid_share_[0] = 0.0f;
  for (int c = 1; c <= cfg.users.count; ++c) grid_share_[c] = grid_share_[c - 1] + per_user;
  Reset(0);
}

void UavNetworkEnv::Reset(uint64_t seed, MobilityPhase phase) {
  init_rng_ = MakeStream(seed, RandomStream::kInit);
  user_rng_ = MakeStream(seed, RandomStream::kUsers);
  uav_rng_ = MakeStream(seed, RandomStream::kUavNoise);
  fail_rng_ = MakeStream(seed, RandomStream::kFailures);

  // Take-off: uniform over a disc of start_radius around the GBS.
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (UavState& u : uavs_) {
    const double r = cfg_.uav.start_radius_m * std::sqrt(unit(init_rng_));
    const double a = 2.0 * std::numbers::pi * unit(init_rng_);
    u.pos_m = {cfg_.gbs.x_m + r * std::cos(a), cfg_.gbs.y_m + r * std::sin(a),
               cfg_.uav.start_altitude_m};
    u.vel_mps.setZero();
    u.alive = true;
    kinematics_.Clamp(u);
  }
  kinematics_.Separate(uavs_);

  mobility_.Reset(phase, user_rng_);

  std::normal_distribution<double> shadow(0.0, cfg_.channel.gbs_shadowing_std_db);
  gbs_shadow_gain_.resize(cfg_.users.count);
  for (int m = 0; m < cfg_.users.count; ++m)
    gbs_shadow_gain_[m] = std::pow(10.0, -shadow(init_rng_) / 10.0);

  failed_this_episode_.assign(spec_.num_agents, false);
  grounded_.assign(spec_.num_agents, false);
  GroundUnusedUavs(seed);
  PlanFailure();
  slot_ = 0;
  Associate(/*count_handoffs=*/false);
  ApplyDueFailure();
}

void UavNetworkEnv::GroundUnusedUavs(uint64_t seed) {
  active_fleet_ = spec_.num_agents;
  if (cfg_.uav.active_min <= 0 || cfg_.uav.active_min >= spec_.num_agents) return;
  // Its own stream: the other draws are those of a fixed fleet.
  Rng rng = MakeStream(seed, RandomStream::kFleet);
  active_fleet_ = std::uniform_int_distribution<int>(cfg_.uav.active_min, spec_.num_agents)(rng);
  std::vector<int> order(spec_.num_agents);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  for (int i = active_fleet_; i < spec_.num_agents; ++i) {
    UavState& u = uavs_[order[i]];
    u.alive = false;
    u.vel_mps.setZero();
    failed_this_episode_[order[i]] = true;  // not a failure candidate either
    grounded_[order[i]] = true;
  }
}

void UavNetworkEnv::PlanFailure() {
  failures_.clear();
  const FailureConfig& f = cfg_.failure;
  const int count = FailureCount(f, active_fleet_);
  // The draws for one failure are those of the first version (whether, then
  // when), so its runs stay the same bit for bit.
  if (f.mode == FailureMode::kRandom) {
    std::bernoulli_distribution happens(f.probability);
    std::uniform_int_distribution<int> slot(f.earliest_slot, f.latest_slot);
    if (!happens(fail_rng_)) return;
    std::vector<int> slots(count, slot(fail_rng_));
    if (f.staggered)
      for (int i = 1; i < count; ++i) slots[i] = slot(fail_rng_);
    std::sort(slots.begin(), slots.end());
    for (int s : slots) failures_.push_back({s, -1, -1, false});
  } else if (f.mode == FailureMode::kScheduled) {
    // -1: drawn among the alive at the failure slot
    for (int i = 0; i < count; ++i) failures_.push_back({f.slot, f.uav, -1, false});
  }
}

int UavNetworkEnv::AliveCount() const {
  return static_cast<int>(std::count_if(uavs_.begin(), uavs_.end(),
                                        [](const UavState& u) { return u.alive; }));
}

void UavNetworkEnv::FailUav(int agent) {
  assert(agent >= 0 && agent < spec_.num_agents);
  UavState& u = uavs_[agent];
  u.alive = false;
  u.vel_mps.setZero();  // it ceases all locomotion where it is
  failed_this_episode_[agent] = true;
}

void UavNetworkEnv::RecoverUav(int agent) {
  assert(agent >= 0 && agent < spec_.num_agents);
  if (!grounded_[agent]) uavs_[agent].alive = true;  // a UAV not flying this episode stays out
}

StepResult UavNetworkEnv::Step(const std::vector<int>& actions) {
  assert(static_cast<int>(actions.size()) == spec_.num_agents);
  assert(!IsDone());
  StepResult result;
  for (int k = 0; k < spec_.num_agents; ++k) start_pos_m_[k] = uavs_[k].pos_m;
  result.separations = kinematics_.Move(uavs_, actions, uav_rng_);
  double flown_m = 0;
  for (int k = 0; k < spec_.num_agents; ++k) flown_m += (uavs_[k].pos_m - start_pos_m_[k]).norm();
  result.mean_uav_distance_m = flown_m / spec_.num_agents;
  mobility_.Step(user_rng_);
  Associate(/*count_handoffs=*/slot_ > 0);
  result.metrics = last_metrics_;
  result.slot = slot_;
  ++slot_;
  result.done = IsDone();
  ApplyDueFailure();
  return result;
}

void UavNetworkEnv::ApplyDueFailure() {
  // A failure due at slot t happens as slot t begins, so slot t's
  // observations already show it and the failed UAV takes no action; a UAV
  // due back at slot t serves slot t.
  if (IsDone()) return;
  for (PlannedFailure& p : failures_) {
    if (p.happened && p.recover_slot == slot_ && p.agent >= 0) RecoverUav(p.agent);
  }
  for (PlannedFailure& p : failures_) {
    if (p.happened || p.slot != slot_) continue;
    p.happened = true;
    int agent = p.agent;
    if (agent < 0) {  // a random alive UAV that has not failed yet
      std::vector<int> candidates;
      for (int k = 0; k < spec_.num_agents; ++k)
        if (uavs_[k].alive && !failed_this_episode_[k]) candidates.push_back(k);
      if (candidates.empty()) continue;
      std::uniform_int_distribution<size_t> pick(0, candidates.size() - 1);
      agent = candidates[pick(fail_rng_)];
      p.agent = agent;
    }
    FailUav(agent);
    if (cfg_.failure.recover_after_slots > 0)
      p.recover_slot = slot_ + cfg_.failure.recover_after_slots;
  }
}

void UavNetworkEnv::Associate(bool count_handoffs) {
  nodes_.x_m[0] = cfg_.gbs.x_m;
  nodes_.y_m[0] = cfg_.gbs.y_m;
  nodes_.z_m[0] = cfg_.gbs.height_m;
  for (int k = 0; k < spec_.num_agents; ++k) {
    const UavState& u = uavs_[k];
    nodes_.x_m[k + 1] = u.pos_m.x();
    nodes_.y_m[k + 1] = u.pos_m.y();
    nodes_.z_m[k + 1] = u.pos_m.z();
    active_[k + 1] = u.alive;
    speeds_[k] = u.vel_mps.norm();
  }
  channel_.ReceivedPowerMw(nodes_, mobility_.positions(), gbs_shadow_gain_, rx_mw_);
  static const std::vector<int> kNoPrevious;
  last_metrics_ = evaluator_.Evaluate(rx_mw_, active_, speeds_,
                                      count_handoffs ? prev_serving_ : kNoPrevious, detail_);
  prev_serving_ = detail_.serving;
  const UserPositions& users = mobility_.positions();
  std::fill(served_sum_x_m_.begin(), served_sum_x_m_.end(), 0.0);
  std::fill(served_sum_y_m_.begin(), served_sum_y_m_.end(), 0.0);
  for (int m = 0; m < users.size(); ++m) {
    served_sum_x_m_[detail_.serving[m]] += users.x_m[m];
    served_sum_y_m_[detail_.serving[m]] += users.y_m[m];
  }
}

void UavNetworkEnv::Observation(int agent, float* out) const {
  const int n = spec_.num_agents;
  std::fill(out, out + spec_.obs_dim, 0.0f);
  const UavState& me = uavs_[agent];
  if (!me.alive) return;
  const double v_max = cfg_.uav.max_speed_mps;
  const double corridor = cfg_.uav.max_altitude_m - cfg_.uav.min_altitude_m;
  out[ObservationLayout::kSelf] =
      static_cast<float>(corridor > 0 ? (me.pos_m.z() - cfg_.uav.min_altitude_m) / corridor : 0);
  for (int i = 0; i < 3; ++i) out[ObservationLayout::kSelf + 1 + i] = me.vel_mps[i] / v_max;
  const Eigen::Vector3d gbs(cfg_.gbs.x_m, cfg_.gbs.y_m, cfg_.gbs.height_m);
  for (int i = 0; i < 3; ++i)
    out[ObservationLayout::kGbs + i] = (gbs[i] - me.pos_m[i]) / kObsDistanceScale_m;

  // Neighbours present (alive, within R_comm) first, nearest first; zeros after.
  struct Near {
    double d;
    int j;
  };
  Near present[64];
  std::vector<Near> present_heap;
  Near* near = present;
  if (n > 64) {
    present_heap.resize(n);
    near = present_heap.data();
  }
  int count = 0;
  for (int j = 0; j < n; ++j) {
    if (j == agent || !uavs_[j].alive) continue;
    const double d = (uavs_[j].pos_m - me.pos_m).norm();
    if (d <= cfg_.uav.comm_range_m) near[count++] = {d, j};
  }
  std::sort(near, near + count,
            [](const Near& a, const Near& b) { return a.d < b.d || (a.d == b.d && a.j < b.j); });
  for (int s = 0; s < count; ++s) {
    float* slot = out + ObservationLayout::kNeighbours + s * ObservationLayout::kNeighbourSize;
    const UavState& other = uavs_[near[s].j];
    for (int i = 0; i < 3; ++i) {
      slot[i] = (other.pos_m[i] - me.pos_m[i]) / kObsDistanceScale_m;
      slot[3 + i] = other.vel_mps[i] / v_max;
    }
    slot[6] = 1.0f;
  }

  // User cues: 3 x 3 grid of 200 m cells centred on the UAV (row-major in y),
  // and the share and centroid offset of the users this UAV serves.
  const UserPositions& users = mobility_.positions();
  const int m_count = users.size();
  const double x0 = me.pos_m.x() - 1.5 * kObsGridCell_m;
  const double y0 = me.pos_m.y() - 1.5 * kObsGridCell_m;
  constexpr double kInvCell = 1.0 / kObsGridCell_m;
  const double* ux = users.x_m.data();
  const double* uy = users.y_m.data();
  // Four histograms, one per user of each group of four: consecutive users
  // mostly fall in the same cell (outside), and one histogram would chain
  // every increment on the last.
  int counts[4][10] = {};
  constexpr int kChunk = 256;
  int cell[kChunk];  // a chunk's cells (9: outside the grid)
  for (int begin = 0; begin < m_count; begin += kChunk) {
    const int len = std::min(kChunk, m_count - begin);
    for (int i = 0; i < len; ++i) {  // vectorised: no branch, no scatter
      const double gx = (ux[begin + i] - x0) * kInvCell;
      const double gy = (uy[begin + i] - y0) * kInvCell;
      const bool inside = (gx >= 0) & (gx < 3) & (gy >= 0) & (gy < 3);  // '&': no branch
      cell[i] = inside ? static_cast<int>(gy) * 3 + static_cast<int>(gx) : 9;
    }
    int i = 0;
    for (; i + 4 <= len; i += 4) {
      ++counts[0][cell[i]];
      ++counts[1][cell[i + 1]];
      ++counts[2][cell[i + 2]];
      ++counts[3][cell[i + 3]];
    }
    for (; i < len; ++i) ++counts[0][cell[i]];
  }
  float* grid = out + ObservationLayout::Grid(n);
  for (int c = 0; c < 9; ++c)
    grid[c] = grid_share_[counts[0][c] + counts[1][c] + counts[2][c] + counts[3][c]];
  const int node = agent + 1;
  const int served = detail_.load[node];
  float* srv = out + ObservationLayout::Served(n);
  srv[0] = static_cast<float>(served) / m_count;
  if (served > 0) {
    srv[1] = (served_sum_x_m_[node] / served - me.pos_m.x()) / kObsDistanceScale_m;
    srv[2] = (served_sum_y_m_[node] / served - me.pos_m.y()) / kObsDistanceScale_m;
  }
}

void UavNetworkEnv::Observations(float* out) const {
  for (int k = 0; k < spec_.num_agents; ++k) Observation(k, out + k * spec_.obs_dim);
}

void UavNetworkEnv::GlobalState(float* out) const {
  const int n = spec_.num_agents;
  std::fill(out, out + spec_.state_dim, 0.0f);
  const double size = cfg_.area.size_m;
  const double corridor = cfg_.uav.max_altitude_m - cfg_.uav.min_altitude_m;
  const int m_count = spec_.num_users;
  for (int k = 0; k < n; ++k) {
    const UavState& u = uavs_[k];
    if (!u.alive) continue;  // zero padding
    float* f = out + k * rollout::GlobalStateLayout::kPerUav;
    f[0] = u.pos_m.x() / size;
    f[1] = u.pos_m.y() / size;
    f[2] = corridor > 0 ? (u.pos_m.z() - cfg_.uav.min_altitude_m) / corridor : 0;
    for (int i = 0; i < 3; ++i) f[3 + i] = u.vel_mps[i] / cfg_.uav.max_speed_mps;
    f[6] = u.alive ? 1.0f : 0.0f;
    f[7] = static_cast<float>(detail_.load[k + 1]) / m_count;
  }
  out[rollout::GlobalStateLayout::kPerUav * n] = static_cast<float>(detail_.load[0]) / m_count;
  UserGrid(out + rollout::GlobalStateLayout::kPerUav * n + 1);
}

void UavNetworkEnv::UserGrid(float* grid) const {
  const int side = rollout::GlobalStateLayout::kGridSide;
  const double size = cfg_.area.size_m;
  const int m_count = spec_.num_users;
  std::fill(grid, grid + side * side, 0.0f);
  const UserPositions& users = mobility_.positions();
  for (int m = 0; m < m_count; ++m) {
    const int gx = std::min(side - 1, static_cast<int>(users.x_m[m] / size * side));
    const int gy = std::min(side - 1, static_cast<int>(users.y_m[m] / size * side));
    grid[gy * side + gx] += 1.0f / m_count;
  }
}

void UavNetworkEnv::CriticNeighbours(int agent, float* neighbours, float* mask) const {
  const int n = spec_.num_agents;
  const int nd = rollout::CriticGraphLayout::kNeighbourDim;
  std::fill(neighbours, neighbours + n * nd, 0.0f);
  std::fill(mask, mask + n, 0.0f);
  const UavState& me = uavs_[agent];
  if (!me.alive) return;

  auto fill = [&](float* f, const Eigen::Vector3d& pos, const Eigen::Vector3d& vel, int node,
                  bool is_gbs, bool in_range) {
    for (int i = 0; i < 3; ++i) {
      f[i] = (pos[i] - me.pos_m[i]) / kObsDistanceScale_m;
      f[3 + i] = vel[i] / cfg_.uav.max_speed_mps;
    }
    const int load = detail_.load[node];
    f[6] = static_cast<float>(load) / spec_.num_users;
    f[7] = is_gbs ? 1.0f : 0.0f;
    if (load > 0) {
      f[8] = (served_sum_x_m_[node] / load - me.pos_m.x()) / kObsDistanceScale_m;
      f[9] = (served_sum_y_m_[node] / load - me.pos_m.y()) / kObsDistanceScale_m;
    }
    f[rollout::CriticGraphLayout::kInRange] = in_range ? 1.0f : 0.0f;
  };
  fill(neighbours, Eigen::Vector3d(cfg_.gbs.x_m, cfg_.gbs.y_m, cfg_.gbs.height_m),
       Eigen::Vector3d::Zero(), 0, true, true);
  mask[0] = 1.0f;
  int slot = 1;
  for (int j = 0; j < n; ++j) {
    if (j == agent) continue;
    const UavState& u = uavs_[j];
    if (u.alive) {
      const bool in_range = (u.pos_m - me.pos_m).norm() <= cfg_.uav.comm_range_m;
      fill(neighbours + slot * nd, u.pos_m, u.vel_mps, j + 1, false, in_range);
      mask[slot] = 1.0f;
    }
    ++slot;
  }
}

}  // namespace tag::envsim
