// Controllers that need no learning: the paper's geometric K-Means baseline,
// `hover` and `random`.  They act through the same discrete actions as the
// learned policies, so every method runs through the same environment.
//
// K-Means (the paper's baseline): each slot, cluster all users into
// (alive UAVs + 1) groups, warm-started from the last slot's centroids; the
// group nearest the GBS is left to the GBS; each alive UAV flies toward a
// distinct remaining centroid, matched to minimise the total flight distance
// (exactly for up to 8 UAVs, greedily beyond); after a failure the survivors
// re-cluster into one group fewer, keeping the centroids they were flying to.
#ifndef SERVICES_ENVSIM_RUN_CONTROLLERS_H_
#define SERVICES_ENVSIM_RUN_CONTROLLERS_H_

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "common/action_choice.h"
#include "common/policy.h"
#include "common/status.h"
#include "services/envsim/env/network_env.h"
#include "services/envsim/model/channel_model.h"
#include "services/envsim/model/random.h"
#include "services/envsim/model/slot_evaluator.h"

namespace tag::envsim {

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  // Called after each env.Reset, for episode `episode` of a run of seed
  // `run_seed` (common/seeds.h): a controller's own randomness comes from
  // ControllerSeed(run_seed, episode), a policy's choices from
  // ChoiceRandom(run_seed, episode, slot, agent), as an actor's do.
  virtual void Reset(const UavNetworkEnv& env, uint64_t run_seed, int64_t episode) = 0;
  // Fills one action per agent (failed agents: hover; the env ignores them).
  virtual void Act(const UavNetworkEnv& env, std::vector<int>& actions) = 0;
};

class HoverController : public Controller {
 public:
  std::string name() const override { return "hover"; }
  void Reset(const UavNetworkEnv&, uint64_t, int64_t) override {}
  void Act(const UavNetworkEnv& env, std::vector<int>& actions) override;
};

class RandomController : public Controller {
 public:
  std::string name() const override { return "random"; }
  void Reset(const UavNetworkEnv&, uint64_t run_seed, int64_t episode) override;
  void Act(const UavNetworkEnv& env, std::vector<int>& actions) override;

 private:
  Rng rng_;
};

class KMeansController : public Controller {
 public:
  // `max_iterations` Lloyd iterations a slot (warm starts converge in a few).
  explicit KMeansController(int max_iterations = 10) : max_iterations_(max_iterations) {}
  std::string name() const override { return "kmeans"; }
  void Reset(const UavNetworkEnv& env, uint64_t run_seed, int64_t episode) override;
  void Act(const UavNetworkEnv& env, std::vector<int>& actions) override;

  // Last slot's centroids (x, y) and each agent's target centroid (-1: none).
  const std::vector<Eigen::Vector2d>& centroids() const { return centroids_; }
  const std::vector<int>& target_of_agent() const { return target_; }

 private:
  void Recluster(const UserPositions& users, int groups);
  void Lloyd(const UserPositions& users);

  int max_iterations_;
  Rng rng_;
  std::vector<Eigen::Vector2d> centroids_;
  std::vector<int> target_;  // per agent: index into centroids_
  std::vector<int> label_;   // per user
};

// A greedy coverage planner, which models what K-Means ignores: the load a
// node shares, the interference between nodes and the antennas' footprints.
// Every `replan_every` slots, and whenever the alive fleet changes, it
// places each alive UAV on a point of a grid over the area (the centres of
// square cells about `cell_m` wide, 12 x 12 over the paper's 1000 m, 22 x 22
// over 1844 m at 16 UAVs; at the take-off altitude) by coordinate ascent: two
// passes over the alive UAVs in index order, each moved to the grid point
// that maximises the slot's coverage with the others where they are placed,
// evaluated with the model's own association, SINR and rates at the users'
// current positions (mean path loss: no shadowing), ties broken by the
// users' rates toward R_th (each user's min(R_m / R_th, 1), weighted 0.01).
// A UAV starts from its last point (from the point nearest it the first
// time) and moves only for a better score.  Then each flies the action
// toward its point, as K-Means flies toward its centroid.  No randomness.
// (The attribution study's strong non-learning baseline.)
class GreedyCoverageController : public Controller {
 public:
  explicit GreedyCoverageController(double cell_m = 1000.0 / 12, int replan_every = 5)
      : cell_m_(cell_m), replan_every_(replan_every) {}
  std::string name() const override { return "greedy"; }
  void Reset(const UavNetworkEnv& env, uint64_t run_seed, int64_t episode) override;
  void Act(const UavNetworkEnv& env, std::vector<int>& actions) override;

  // The score of an evaluated slot: coverage + 0.01 x mean(min(R_m / R_th, 1)).
  static double Score(const SlotMetrics& m, const SlotDetail& d, double rate_threshold_bps);
  // Each agent's grid point (-1: none) and the points' positions (x, y, z).
  const std::vector<int>& point_of_agent() const { return point_; }
  Eigen::Vector3d PointPosition(int point) const;

 private:
  void Replan(const UavNetworkEnv& env);

  double cell_m_;
  int grid_side_ = 0, replan_every_;
  double side_m_ = 0, altitude_m_ = 0;  // the area's side and the take-off altitude
  std::unique_ptr<ChannelModel> channel_;
  std::unique_ptr<SlotEvaluator> evaluator_;
  NodePositions candidates_;      // the GBS, then grid point c at column 1 + c
  Eigen::ArrayXXd rx_all_mw_, rx_mw_;
  SlotDetail detail_;
  std::vector<int> point_;        // per agent
  std::vector<bool> alive_then_;  // the alive fleet at the last plan
  int slots_since_plan_ = 0;
};

// A trained policy (TAG-MAPPO, MLP-MAPPO or QMIX weights) run on each alive
// agent's local observation, chosen by ChooseAction (common/action_choice.h)
// as an actor process chooses: greedy (the most probable action, or for QMIX
// the argmax Q), or with `sample` drawn from the policy as in training.
class PolicyController : public Controller {
 public:
  PolicyController(PolicyWeights weights, std::string method, bool sample = false)
      : policy_(std::move(weights)), method_(std::move(method)), sample_(sample) {}
  std::string name() const override { return method_; }
  void Reset(const UavNetworkEnv&, uint64_t run_seed, int64_t episode) override {
    run_seed_ = run_seed;
    episode_ = episode;
  }
  void Act(const UavNetworkEnv& env, std::vector<int>& actions) override;

 private:
  ActorPolicy policy_;
  std::string method_;
  bool sample_;
  uint64_t run_seed_ = 0;
  int64_t episode_ = 0;
  std::vector<float> obs_, log_probs_;
};

// `kmeans`, `greedy`, `hover` or `random`.
StatusOr<std::unique_ptr<Controller>> MakeController(const std::string& name);

// Reads a policy file (a PolicyBlob, e.g. <run>/policy.tagw) for `spec`'s
// observation and action sizes, the architecture `arch_kind` (mlp or
// attention) and the given hidden width.
StatusOr<PolicyWeights> ReadPolicyFile(const std::string& path, const rollout::EnvSpec& spec,
                                       const std::string& arch_kind,
                                       int hidden = 64);

// Matches agents to targets minimising the summed distance; cost(a, t) is
// agent a's distance to target t.  Returns the target per agent.  Exact for
// up to 8 agents, greedy (cheapest pair first) beyond.
std::vector<int> MatchAgentsToTargets(const std::vector<std::vector<double>>& cost);

// The action whose noise-free next position is nearest `target` (ties: lower index).
int ActionToward(const UavKinematics& kin, const UavState& uav, const Eigen::Vector3d& target);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_RUN_CONTROLLERS_H_
