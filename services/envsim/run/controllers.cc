#include "services/envsim/run/controllers.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>

namespace tag::envsim {

void HoverController::Act(const UavNetworkEnv& env, std::vector<int>& actions) {
  actions.assign(env.spec().num_agents, kHoverAction);
}

void PolicyController::Act(const UavNetworkEnv& env, std::vector<int>& actions) {
  const int K = env.spec().num_agents, dim = env.spec().obs_dim;
  obs_.resize(static_cast<size_t>(K) * dim);
  env.Observations(obs_.data());
  actions.assign(K, kHoverAction);
  log_probs_.resize(static_cast<size_t>(K) * policy_.num_actions());
  policy_.LogProbsBatch(obs_.data(), K, log_probs_.data());
  for (int k = 0; k < K; ++k) {
    if (!env.uavs()[k].alive) continue;
    const float* lp = &log_probs_[static_cast<size_t>(k) * policy_.num_actions()];
    const ChoiceKey key{run_seed_, static_cast<uint64_t>(episode_), static_cast<uint32_t>(env.slot()),
                        static_cast<uint32_t>(k)};
    actions[k] = ChooseAction(policy_, lp, sample_ ? ChoiceMode::kSample : ChoiceMode::kGreedy,
                              0.0, key)
                     .action;
  }
}

void RandomController::Reset(const UavNetworkEnv&, uint64_t run_seed, int64_t episode) {
  rng_ = MakeStream(ControllerSeed(run_seed, episode), RandomStream::kInit);
}

void RandomController::Act(const UavNetworkEnv& env, std::vector<int>& actions) {
  std::uniform_int_distribution<int> pick(0, kNumActions - 1);
  actions.resize(env.spec().num_agents);
  for (int& a : actions) a = pick(rng_);
}

int ActionToward(const UavKinematics& kin, const UavState& uav, const Eigen::Vector3d& target) {
  int best = kHoverAction;
  double best_d = std::numeric_limits<double>::infinity();
  for (int a = 0; a < kNumActions; ++a) {
    Eigen::Vector3d pos, vel;
    kin.Predict(uav, a, &pos, &vel);
    const double d = (pos - target).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = a;
    }
  }
  return best;
}

std::vector<int> MatchAgentsToTargets(const std::vector<std::vector<double>>& cost) {
  const int n = static_cast<int>(cost.size());
  if (n == 0) return {};
  const int t = static_cast<int>(cost[0].size());
  std::vector<int> best(n, -1);
  if (n <= 8 && t <= 9) {
    // Exhaustive over the ordered choices of n targets among t.
    std::vector<int> perm(t);
    std::iota(perm.begin(), perm.end(), 0);
    double best_cost = std::numeric_limits<double>::infinity();
    do {
      double c = 0;
      for (int a = 0; a < n; ++a) c += cost[a][perm[a]];
      if (c < best_cost) {
        best_cost = c;
        best.assign(perm.begin(), perm.begin() + n);
      }
    } while (std::next_permutation(perm.begin(), perm.end()));
    return best;
  }
  std::vector<bool> used_agent(n, false), used_target(t, false);
  for (int round = 0; round < std::min(n, t); ++round) {
    double c_min = std::numeric_limits<double>::infinity();
    int ba = -1, bt = -1;
    for (int a = 0; a < n; ++a) {
      if (used_agent[a]) continue;
      for (int j = 0; j < t; ++j)
        if (!used_target[j] && cost[a][j] < c_min) {
          c_min = cost[a][j];
          ba = a;
          bt = j;
        }
    }
    used_agent[ba] = used_target[bt] = true;
    best[ba] = bt;
  }
  return best;
}

void KMeansController::Reset(const UavNetworkEnv& env, uint64_t run_seed, int64_t episode) {
  rng_ = MakeStream(ControllerSeed(run_seed, episode), RandomStream::kInit);
  centroids_.clear();
  target_.assign(env.spec().num_agents, -1);
}

void KMeansController::Recluster(const UserPositions& users, int groups) {
  // k-means++ seeding (Arthur & Vassilvitskii 2007).
  const int m_count = users.size();
  centroids_.clear();
  std::uniform_int_distribution<int> first(0, m_count - 1);
  const int f = first(rng_);
  centroids_.emplace_back(users.x_m[f], users.y_m[f]);
  std::vector<double> d2(m_count);
  while (static_cast<int>(centroids_.size()) < groups) {
    for (int m = 0; m < m_count; ++m) {
      double best = std::numeric_limits<double>::infinity();
      for (const auto& c : centroids_)
        best = std::min(best, (Eigen::Vector2d(users.x_m[m], users.y_m[m]) - c).squaredNorm());
      d2[m] = best;
    }
    std::discrete_distribution<int> pick(d2.begin(), d2.end());
    const int p = pick(rng_);
    centroids_.emplace_back(users.x_m[p], users.y_m[p]);
  }
}

void KMeansController::Lloyd(const UserPositions& users) {
  const int m_count = users.size();
  const int k = static_cast<int>(centroids_.size());
  label_.assign(m_count, -1);
  std::vector<Eigen::Vector2d> sum(k);
  std::vector<int> count(k);
  for (int it = 0; it < max_iterations_; ++it) {
    bool changed = false;
    for (int m = 0; m < m_count; ++m) {
      const Eigen::Vector2d p(users.x_m[m], users.y_m[m]);
      int best = 0;
      double best_d = std::numeric_limits<double>::infinity();
      for (int j = 0; j < k; ++j) {
        const double d = (p - centroids_[j]).squaredNorm();
        if (d < best_d) {
          best_d = d;
          best = j;
        }
      }
      changed |= (label_[m] != best);
      label_[m] = best;
    }
    if (!changed) break;
    std::fill(sum.begin(), sum.end(), Eigen::Vector2d::Zero());
    std::fill(count.begin(), count.end(), 0);
    for (int m = 0; m < m_count; ++m) {
      sum[label_[m]] += Eigen::Vector2d(users.x_m[m], users.y_m[m]);
      ++count[label_[m]];
    }
    for (int j = 0; j < k; ++j) {
      if (count[j] > 0) {
        centroids_[j] = sum[j] / count[j];
      } else {  // an empty group restarts at the user farthest from its centroid
        int far = 0;
        double far_d = -1;
        for (int m = 0; m < m_count; ++m) {
          const double d =
              (Eigen::Vector2d(users.x_m[m], users.y_m[m]) - centroids_[label_[m]]).squaredNorm();
          if (d > far_d) {
            far_d = d;
            far = m;
          }
        }
        centroids_[j] = Eigen::Vector2d(users.x_m[far], users.y_m[far]);
      }
    }
  }
}

void KMeansController::Act(const UavNetworkEnv& env, std::vector<int>& actions) {
  const int n = env.spec().num_agents;
  const SimConfig& cfg = env.config();
  const UserPositions& users = env.users();
  actions.assign(n, kHoverAction);
  std::vector<int> alive;
  for (int k = 0; k < n; ++k)
    if (env.UavAlive(k)) alive.push_back(k);
  const int groups = static_cast<int>(alive.size()) + 1;

  if (static_cast<int>(centroids_.size()) == groups + 1) {
    // One or more UAVs failed since the last slot: drop the centroids that
    // only failed UAVs were flying to, so survivors keep their targets.
    std::vector<Eigen::Vector2d> kept;
    std::vector<bool> keep(centroids_.size(), true);
    for (int k = 0; k < n; ++k)
      if (!env.UavAlive(k) && target_[k] >= 0) keep[target_[k]] = false;
    for (size_t j = 0; j < centroids_.size(); ++j)
      if (keep[j]) kept.push_back(centroids_[j]);
    centroids_ = kept;
  }
  if (static_cast<int>(centroids_.size()) != groups) Recluster(users, groups);
  Lloyd(users);

  // The group nearest the GBS stays with the GBS.
  const Eigen::Vector2d gbs(cfg.gbs.x_m, cfg.gbs.y_m);
  int gbs_group = 0;
  for (int j = 1; j < groups; ++j)
    if ((centroids_[j] - gbs).squaredNorm() < (centroids_[gbs_group] - gbs).squaredNorm())
      gbs_group = j;
  std::vector<int> remaining;
  for (int j = 0; j < groups; ++j)
    if (j != gbs_group) remaining.push_back(j);

  std::vector<std::vector<double>> cost(alive.size(), std::vector<double>(remaining.size()));
  for (size_t a = 0; a < alive.size(); ++a) {
    const Eigen::Vector2d p = env.uavs()[alive[a]].pos_m.head<2>();
    for (size_t t = 0; t < remaining.size(); ++t)
      cost[a][t] = (p - centroids_[remaining[t]]).norm();
  }
  const std::vector<int> match = MatchAgentsToTargets(cost);
  target_.assign(n, -1);
  for (size_t a = 0; a < alive.size(); ++a) {
    const int k = alive[a];
    const Eigen::Vector2d& c = centroids_[remaining[match[a]]];
    target_[k] = remaining[match[a]];
    const Eigen::Vector3d goal(c.x(), c.y(), cfg.uav.start_altitude_m);
    actions[k] = ActionToward(env.kinematics(), env.uavs()[k], goal);
  }
}

double GreedyCoverageController::Score(const SlotMetrics& m, const SlotDetail& d,
                                       double rate_threshold_bps) {
  const double toward = (d.rate_bps / rate_threshold_bps).min(1.0).mean();
  return m.coverage + 0.01 * toward;
}

void GreedyCoverageController::Reset(const UavNetworkEnv& env, uint64_t, int64_t) {
  const SimConfig& cfg = env.config();
  side_m_ = cfg.area.size_m;
  altitude_m_ = cfg.uav.start_altitude_m;
  if (!channel_) {
    grid_side_ = std::max(1, static_cast<int>(std::lround(side_m_ / cell_m_)));
    channel_ = std::make_unique<ChannelModel>(ChannelParamsOf(cfg));
    evaluator_ = std::make_unique<SlotEvaluator>(SlotEvaluatorParamsOf(cfg));
    const int points = grid_side_ * grid_side_;
    candidates_.x_m.resize(1 + points);
    candidates_.y_m.resize(1 + points);
    candidates_.z_m.resize(1 + points);
    candidates_.x_m[0] = cfg.gbs.x_m;
    candidates_.y_m[0] = cfg.gbs.y_m;
    candidates_.z_m[0] = cfg.gbs.height_m;
    for (int c = 0; c < points; ++c) {
      const Eigen::Vector3d p = PointPosition(c);
      candidates_.x_m[1 + c] = p.x();
      candidates_.y_m[1 + c] = p.y();
      candidates_.z_m[1 + c] = p.z();
    }
  }
  point_.assign(env.spec().num_agents, -1);
  alive_then_.clear();
  slots_since_plan_ = 0;
}

Eigen::Vector3d GreedyCoverageController::PointPosition(int point) const {
  // Cell centres of the grid over the area, at the take-off altitude.
  return {(point % grid_side_ + 0.5) * side_m_ / grid_side_,
          (point / grid_side_ + 0.5) * side_m_ / grid_side_, altitude_m_};
}

void GreedyCoverageController::Replan(const UavNetworkEnv& env) {
  const SimConfig& cfg = env.config();
  const int n = env.spec().num_agents, points = grid_side_ * grid_side_;
  const UserPositions& users = env.users();
  const Eigen::ArrayXd no_shadow = Eigen::ArrayXd::Ones(users.size());
  channel_->ReceivedPowerMw(candidates_, users, no_shadow, rx_all_mw_);
  std::vector<bool> active(n + 1, false);
  active[0] = true;
  for (int k = 0; k < n; ++k) active[k + 1] = env.UavAlive(k);
  rx_mw_.resize(users.size(), n + 1);
  rx_mw_.col(0) = rx_all_mw_.col(0);
  for (int k = 0; k < n; ++k) {
    if (!env.UavAlive(k)) {
      rx_mw_.col(k + 1).setZero();  // inactive: masked by the evaluator anyway
      continue;
    }
    if (point_[k] < 0) {  // the first plan: the grid point nearest the UAV
      double best = std::numeric_limits<double>::infinity();
      for (int c = 0; c < points; ++c) {
        const double d = (PointPosition(c).head<2>() - env.uavs()[k].pos_m.head<2>()).squaredNorm();
        if (d < best) {
          best = d;
          point_[k] = c;
        }
      }
    }
    rx_mw_.col(k + 1) = rx_all_mw_.col(1 + point_[k]);
  }
  const std::vector<double> speeds(n, 0.0);  // power does not enter the score
  const std::vector<int> no_previous;        // nor do handoffs
  const double threshold = cfg.reward.rate_threshold_bps;
  double current = Score(evaluator_->Evaluate(rx_mw_, active, speeds, no_previous, detail_),
                         detail_, threshold);
  for (int pass = 0; pass < 2; ++pass)
    for (int k = 0; k < n; ++k) {
      if (!env.UavAlive(k)) continue;
      int best = point_[k];
      for (int c = 0; c < points; ++c) {
        if (c == point_[k]) continue;
        rx_mw_.col(k + 1) = rx_all_mw_.col(1 + c);
        const double score =
            Score(evaluator_->Evaluate(rx_mw_, active, speeds, no_previous, detail_), detail_,
                  threshold);
        if (score > current) {  // strictly better: a UAV keeps its point on a tie
          current = score;
          best = c;
        }
      }
      point_[k] = best;
      rx_mw_.col(k + 1) = rx_all_mw_.col(1 + best);
    }
}

void GreedyCoverageController::Act(const UavNetworkEnv& env, std::vector<int>& actions) {
  const int n = env.spec().num_agents;
  std::vector<bool> alive(n);
  for (int k = 0; k < n; ++k) alive[k] = env.UavAlive(k);
  if (alive != alive_then_ || slots_since_plan_ >= replan_every_) {
    Replan(env);
    alive_then_ = alive;
    slots_since_plan_ = 0;
  }
  ++slots_since_plan_;
  actions.assign(n, kHoverAction);
  for (int k = 0; k < n; ++k)
    if (alive[k]) actions[k] = ActionToward(env.kinematics(), env.uavs()[k], PointPosition(point_[k]));
}

StatusOr<std::unique_ptr<Controller>> MakeController(const std::string& name) {
  if (name == "kmeans") return std::unique_ptr<Controller>(new KMeansController());
  if (name == "hover") return std::unique_ptr<Controller>(new HoverController());
  if (name == "random") return std::unique_ptr<Controller>(new RandomController());
  if (name == "greedy") return std::unique_ptr<Controller>(new GreedyCoverageController());
  return Status::Error("unknown controller '" + name +
                       "' (expected kmeans, greedy, hover or random)");
}

StatusOr<PolicyWeights> ReadPolicyFile(const std::string& path, const rollout::EnvSpec& spec,
                                       const std::string& arch_kind, int hidden) {
  StatusOr<PolicyArch> arch = PolicyArch::OfKind(arch_kind, spec.obs_dim, spec.num_actions, hidden);
  if (!arch.ok()) return arch.status();
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error("cannot read policy file '" + path + "'");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  StatusOr<PolicyWeights> w = DecodePolicyBlobAnyFleet(bytes, *arch);  // zero-shot at other sizes
  if (!w.ok()) return Status::Error("policy file '" + path + "': " + w.status().message());
  return w;
}

}  // namespace tag::envsim
