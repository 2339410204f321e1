// EnvSimNode: a batch of E environments as a DDS service.
//
// On each RUN_ITERATION command of the learner (tag/v1/learner/control) it
// resets its environments for the iteration's episodes and runs them in
// lockstep: every slot it publishes each agent's observations for all E
// environments in one message (tag/v1/env/obs/<k>), waits for the actions
// (tag/v1/actor/action; a live actor that misses the deadline gets hover for
// that slot, counted), steps, and streams the slot to the learner
// (tag/v1/env/rollout), then the bootstrap state with the episodes' metrics.
//
// Evaluation (EvaluationOptions.episodes > 0): no learner.  It runs that many
// episodes itself, in iterations of E, with whatever weights the actors run
// (greedy or sampled), and records them in a run folder like any run
// (config.yaml, metrics.csv, trace.csv).
//
// Node failure: each actor's action writer asserts liveliness.  When it is
// lost (the actor process died, SIGKILL included) the agent's UAV fails in
// every environment at once (FailUav: it stops serving and interfering) and
// the episode goes on; an actor seen again rejoins from the next episode.
#ifndef SERVICES_ENVSIM_NODE_ENVSIM_NODE_H_
#define SERVICES_ENVSIM_NODE_ENVSIM_NODE_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/dds/dds.h"
#include "common/status.h"
#include "services/envsim/node/fleet_frame.h"
#include "services/envsim/run/run_record.h"
#include "services/envsim/env/sim_config.h"
#include "services/envsim/env/step_record.h"
#include "services/envsim/env/vector_env.h"

namespace tag::envsim {

// Scripted fault injection: when env 0 of this envsim is at episode
// `episode`, slot `slot`, print "FAULT kill-actor <agent>" on stdout (the
// launcher, which owns the actor processes, then SIGKILLs that actor), and
// hold the slot until that actor's liveliness is lost (at most
// kFaultHoldS): the failure then lands on that very slot, however fast the
// remaining slots would have run.
inline constexpr double kFaultHoldS = 5.0;
struct FaultSpec {
  int agent = 0;
  int64_t episode = 0;
  int slot = 0;
};
// Parses "agent:episode:slot".
StatusOr<FaultSpec> ParseFaultSpec(const std::string& text);

struct EvaluationOptions {
  int64_t episodes = 0;         // 0: serve the learner's iterations instead
  std::string run_dir;          // where the run folder goes
  std::string method = "tag-mappo";  // the CSVs' method column
  std::string phase = "standard";
  bool greedy = true;           // the most probable action, as an actor in evaluation
};

struct EnvSimOptions {
  int envsim_id = 0;
  int num_envs = 8;
  uint64_t seed = 0;
  SimConfig sim;
  int domain = 0;
  std::string profile_file;
  double liveliness_lease_s = 0.5;
  double action_timeout_s = 0.25;      // a slot's deadline for the actions
  double first_slot_timeout_s = 30.0;  // slot 0: actors may still be loading weights
  std::vector<FaultSpec> faults;
  EvaluationOptions evaluate;
};

struct EnvSimCounters {
  uint64_t slots = 0, missed_actions = 0, stale_actions = 0, bad_actions = 0;
  uint64_t liveliness_failures = 0, resent_observations = 0;
  uint64_t faults_announced = 0;  // "FAULT kill-actor" lines printed (scripted faults)
  std::vector<double> round_trip_us;  // obs published -> every action in, per complete slot
  // The q-quantile (0..1) of round_trip_us, 0 if empty.
  double RoundTripQuantileUs(double q) const;
};

class EnvSimNode {
 public:
  Status Configure(const EnvSimOptions& opt);
  // Serves iterations until SHUTDOWN or Stop(); in evaluation, runs the
  // episodes asked for and records them.
  Status Run();
  void Stop() { stop_ = true; }
  const EnvSimCounters& counters() const { return counters_; }
  std::vector<std::string> DropReport() const { return dds_.DropReport(); }
  void AddDropsTo(RunSummary* summary) const { dds_.AddDropsTo(summary); }

 private:
  // `record` (evaluation) gets every slot's trace row; `rows` the episodes.
  Status RunIteration(uint64_t iteration, uint64_t min_version, int64_t first_episode,
                      MobilityPhase phase, bool greedy, uint64_t learner_instance,
                      RunFolder* record, std::vector<EpisodeRow>* rows,
                      uint64_t* oldest_version);
  Status Evaluate();
  void DrainLiveliness(StepRecord* rec);
  // Checks one actions sample against slot t: a valid answer that this slot
  // still waits for fills `rec` and returns its agent (and policy version);
  // a malformed one is counted bad, another slot's or agent's stale: -1.
  // Any valid sample marks its agent present (a restarted actor).
  int AcceptActions(const dds::Sample& sample, uint64_t iteration, int t, uint64_t min_version,
                    const std::vector<bool>& waiting, StepRecord* rec, uint64_t* policy_version);

  EnvSimOptions opt_;
  std::unique_ptr<VectorEnv> venv_;
  dds::DdsContext dds_;
  std::vector<std::unique_ptr<dds::EnvelopeWriter>> obs_writers_;  // per agent
  std::unique_ptr<dds::EnvelopeWriter> rollout_writer_;
  std::unique_ptr<dds::EnvelopeReader> action_reader_, control_reader_;
  std::map<uint64_t, int> writer_agent_;  // action writer -> agent
  std::vector<bool> present_;             // agent has a live actor
  std::atomic<bool> stop_{false};
  EnvSimCounters counters_;
  // The live view (tag/v1/env/monitor): envsim 0's environment 0, at most
  // 20 frames a second, written only while a monitor is matched.  Per-agent health for it: each actor's
  // latest policy version, missed deadlines and recent round trips.
  void PublishFleetFrame(uint64_t iteration, int64_t episode, MobilityPhase phase,
                         const StepResult& result);
  std::unique_ptr<dds::EnvelopeWriter> monitor_writer_;
  std::chrono::steady_clock::time_point last_frame_{};
  struct AgentHealth {
    uint64_t policy_version = 0, missed_slots = 0;
    std::vector<double> round_trip_us;  // a ring of the latest kHealthWindow
    size_t next = 0;
  };
  static constexpr size_t kHealthWindow = 200;
  std::vector<AgentHealth> health_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_NODE_ENVSIM_NODE_H_
