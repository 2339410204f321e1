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
#include "services/envsim/env/sim_config.h"

namespace tag::envsim {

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
