// What an agent sees and does: the local observation's layout and the 11
// discrete actions (the spec's "Local observation" and "Actions").  The
// simulator makes observations of this shape and takes these actions; the
// actors and the learner read and choose them.  Here, not in the simulator,
// so an actor process needs no part of the simulator to check a message.
#ifndef COMMON_AGENT_INTERFACE_H_
#define COMMON_AGENT_INTERFACE_H_

namespace tag {

// Action indices: 0 hover; 1/2 +x/-x slow; 3/4 +y/-y slow; 5/6 +x/-x fast;
// 7/8 +y/-y fast; 9/10 +z/-z (services/envsim/model/uav_kinematics.h moves them).
inline constexpr int kNumActions = 11;
inline constexpr int kHoverAction = 0;

// Offsets of the parts of a local observation of a fleet of K_U UAVs.
struct ObservationLayout {
  static constexpr int kSelf = 0;       // [(z - 80)/40, v / V_max] (4)
  static constexpr int kGbs = 4;        // (p_GBS - p_k) / 1000 (3)
  static constexpr int kNeighbours = 7; // K_U - 1 slots of [dp/1000 (3), v/V_max (3), present]
  static constexpr int kNeighbourSize = 7;
  static int Grid(int num_agents) { return kNeighbours + kNeighbourSize * (num_agents - 1); }
  static int Served(int num_agents) { return Grid(num_agents) + 9; }  // share, centroid (2)
  static int Size(int num_agents) { return Served(num_agents) + 3; }
};

}  // namespace tag

#endif  // COMMON_AGENT_INTERFACE_H_
