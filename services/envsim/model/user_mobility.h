// UserMobility: ground users' positions over an episode.
//
// clustered (urban, suburban): Reference Point Group Mobility (Hong et al.,
// MSWiM 1999): K_U + 1 group centres move at the group speed with Gaussian
// heading noise; each user's offset from its centre does a bounded random walk.
// uniform (rural): Gauss-Markov velocities (Liang & Haas, INFOCOM 1999) with a
// per-user mean velocity.  Phases `merging` / `evacuation` send the centres
// (rural: the mean velocities) straight toward / away from the map centre.
// Parameters and details: docs/model.md, "Users and mobility".
#ifndef SERVICES_ENVSIM_MODEL_USER_MOBILITY_H_
#define SERVICES_ENVSIM_MODEL_USER_MOBILITY_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/phases.h"
#include "services/envsim/model/channel_model.h"
#include "services/envsim/model/random.h"

namespace tag::envsim {

enum class UserDistribution { kClustered, kUniform };  // RPGM groups, or Gauss-Markov

// The users' parameters: the scenario's `users:` section.
struct UserConfig {
  int count = 140;                    // M
  UserDistribution distribution = UserDistribution::kClustered;
  double cluster_margin_m = 100.0;    // cluster centres uniform in [margin, size - margin]^2
  double cluster_sigma_m = 50.0;      // sigma_c
  double group_speed_mps = 10.0;      // RPGM centre speed (standard phase)
  double heading_noise_deg = 15.0;    // RPGM heading perturbation std per slot
  double offset_walk_std_m = 1.0;     // per-slot random walk of a user's offset
  double offset_limit_sigmas = 3.0;   // offsets kept within this many sigma_c
  double gm_memory = 0.8;             // Gauss-Markov alpha
  double gm_mean_speed_mps = 5.0;     // |v_bar|
  double gm_noise_std_mps = 2.0;      // eps std per axis
  double max_speed_mps = 15.0;        // user speed cap
  double merging_speed_mps = 10.0;    // phase `merging`: toward the map centre
  double evacuation_speed_mps = 15.0; // phase `evacuation`: away from the map centre
};

// The phases and their schedule: common/phases.h.

class UserMobility {
 public:
  UserMobility(const UserConfig& users, int uav_count, double area_size_m, double slot_s);

  void Reset(MobilityPhase phase, Rng& rng);
  void Step(Rng& rng);

  const UserPositions& positions() const { return pos_; }
  bool clustered() const { return clustered_; }
  // Clustered only: group centres and each user's group.
  const Eigen::ArrayX2d& centres() const { return centre_; }
  const std::vector<int>& group_of_user() const { return group_; }

 private:
  void StepGroups(Rng& rng);
  void StepGaussMarkov(Rng& rng);
  double Reflect(double v, bool* flipped) const;

  UserConfig cfg_;
  double size_m_, slot_s_;
  bool clustered_;
  int group_count_;
  MobilityPhase phase_ = MobilityPhase::kStandard;
  UserPositions pos_;
  // clustered
  Eigen::ArrayX2d centre_;
  Eigen::ArrayXd heading_rad_;
  Eigen::ArrayX2d offset_;
  std::vector<int> group_;
  // uniform (Gauss-Markov)
  Eigen::ArrayX2d vel_, mean_vel_;
  std::normal_distribution<double> normal_{0.0, 1.0};  // Reset only
  NormalSampler noise_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_USER_MOBILITY_H_
