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
// Node failure: each actor asserts its UAV's liveliness on a topic of its
// own (tag/v1/actor/alive/<k>, common/dds/topics.h).  When it is lost (the
// actor process died, SIGKILL included, or hung) the agent's UAV fails in
// every environment at once (FailUav: it stops serving and interfering) and
// the episode goes on; an actor seen again rejoins from the next episode.
#ifndef SERVICES_ENVSIM_NODE_ENVSIM_NODE_H_
#define SERVICES_ENVSIM_NODE_ENVSIM_NODE_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/dds/dds.h"
#include "common/phases.h"
#include "common/rollout/step_record.h"
#include "common/status.h"
#include "messages.pb.h"
#include "services/envsim/env/sim_config.h"
#include "services/envsim/env/vector_env.h"
#include "services/envsim/node/fleet_frame.h"
#include "services/envsim/run/run_record.h"

namespace tag::envsim {

// Scripted fault injection: when the iteration holding episode `episode`
// (one of this envsim's environments runs it) is at slot `slot`, print
// "FAULT kill-actor <agent> episode <E> slot <S>" on stdout (the launcher,
// which owns the actor processes, then SIGKILLs that actor), and hold the
// slot until that actor's liveliness is lost (at most kFaultHoldS): the
// failure then lands on that very slot, however fast the remaining slots
// would have run.  One actor serves all of an envsim's environments, so the
// UAV fails in every episode of that iteration.  With `back_slot` (> slot)
// the UAV comes back at that slot of the same iteration, as the simulator's
// failure.recover_after_slots brings it back in-process: envsim prints
// "FAULT restart-actor <agent> episode <E> slot <B>" (the launcher starts
// the actor again), holds slot B until the new actor answers (at most
// kRestartHoldS), and the UAV then serves slot B, where it stopped.
inline constexpr double kFaultHoldS = 5.0;
inline constexpr double kRestartHoldS = 30.0;  // a process start and DDS discovery
struct FaultSpec {
  int agent = 0;
  int64_t episode = 0;
  int slot = 0;
  int back_slot = -1;  // -1: it does not come back in that iteration
};
// Parses "agent:episode:slot" or "agent:episode:slot:back_slot".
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
  // A slot's deadline for the actions of live actors. It bounds the wait
  // for one that stays alive but never answers (a wedged transport); a dead
  // or cut-off actor is caught first, by its liveliness lease (0.5 s). Above
  // the lease and the repair of a lost datagram (p99 0.2 s at 5 % loss), so
  // that a short cut or a lossy network delays a synchronous run but does
  // not change its numbers (it was 0.25 s: a lost datagram's repair missed
  // it one slot in about 300 at 5 % loss).
  double action_timeout_s = 1.0;
  double first_slot_timeout_s = 30.0;  // slot 0: actors may still be loading weights
  std::vector<FaultSpec> faults;
  // An actor whose liveliness is still asserted but that has answered none
  // of this many slots in a row is taken for a wedged transport (Fast DDS
  // 2.9's shared-memory ports after a SIGKILL: its reader receives nothing
  // more).  envsim prints "FAULT replace-actor <agent> slot <t> ..."; the
  // launcher replaces that process (a new participant, new ports) and envsim
  // holds the slot until the new actor answers; the UAV keeps flying.
  // 0: never.
  int wedged_after_slots = 20;
  // A fault without back_slot: the actor is wanted again as the next
  // iteration begins, as in-process a failed UAV is back at the next
  // episode.  envsim prints "FAULT restart-actor <agent> episode <E> slot 0"
  // (E: that iteration's first), holds slot 0 until the new actor answers
  // (at most kRestartHoldS), and the UAV serves the whole episode.  Off: it
  // stays down until an actor comes back by itself.
  bool restart_killed_next_iteration = false;
  EvaluationOptions evaluate;
};

struct EnvSimCounters {
  uint64_t slots = 0, missed_actions = 0, stale_actions = 0, bad_actions = 0;
  uint64_t liveliness_failures = 0, resent_observations = 0;
  uint64_t never_heard_failures = 0;  // agents failed for a missed deadline with no actor known
  uint64_t unsent_observations = 0;  // writes DDS refused (a full history: a reader not acking)
  uint64_t faults_announced = 0;  // "FAULT kill-actor" lines printed (scripted faults)
  uint64_t restarts_announced = 0;  // "FAULT restart-actor" lines printed
  uint64_t restarts_served = 0;     // of those, the UAVs that came back (their actor answered)
  uint64_t wedged_actors = 0;       // "FAULT replace-actor" lines printed
  uint64_t wedged_healed = 0;       // of those, replaced by an actor that answered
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
  // Stopped because this process was frozen past its DDS lease: it must
  // exit with dds::kExitFrozen (DdsContext::WatchForFreezes).
  bool frozen() const { return dds_.frozen(); }
  const EnvSimCounters& counters() const { return counters_; }
  std::vector<std::string> DropReport() const { return dds_.DropReport(); }
  void AddDropsTo(RunSummary* summary) const { dds_.AddDropsTo(summary); }

 private:
  using Clock = std::chrono::steady_clock;
  // One iteration, as the learner's command (or the evaluation) asks for it.
  struct IterationRequest {
    uint64_t iteration = 0;
    uint64_t min_policy_version = 0;  // actors answer with at least these weights
    int64_t base_episode = 0;         // the episode of this envsim's environment 0
    MobilityPhase phase = MobilityPhase::kStandard;
    bool greedy = false;              // actors choose the argmax (evaluation)
    uint64_t learner_instance = 0;    // echoed in every rollout step
    uint32_t attempt = 0;             // of the command (a repeat: > 0), echoed too
    bool training = false;            // the final step (bootstrap + metrics) goes to the learner
  };
  struct IterationResult {
    std::vector<rollout::EpisodeRow> episodes;              // one per environment
    uint64_t oldest_policy_version = UINT64_MAX;   // the oldest weights that acted (none: max)
    bool superseded = false;  // cut off: another learner start commands now (next_command_)
  };
  // A slot's exchange with the actors: each agent's observations (kept for
  // a resend) and whether its answer is still awaited.
  struct SlotExchange {
    std::vector<msg::Observations> sent;
    std::vector<bool> waiting;
  };

  // An iteration, slot by slot: reset, then per slot the due faults, the
  // observations out, the actions in (late agents hover), one step of every
  // environment, the rollout step out; then the bootstrap state and the
  // episodes' metrics.  In evaluation (trace_ set) every slot is traced.
  StatusOr<IterationResult> RunIteration(const IterationRequest& req);
  void ResetForIteration(const IterationRequest& req);
  // Announces each scripted fault due at this slot and holds the slot until
  // the actor's liveliness is lost (at most kFaultHoldS).
  void InjectDueFaults(int64_t base_episode, int t);
  // Prints "FAULT restart-actor k episode E slot t" and holds until actor k
  // answers (at most kRestartHoldS); false, after "FAULT restart-missed",
  // if it does not.
  bool AnnounceRestart(int k, int64_t episode, int t);
  // Asks for every actor that is wedged (see wedged_after_slots) to be
  // replaced and holds slot t until the new one answers.
  void ReplaceWedgedActors(int t);
  // Probes agent k every 50 ms until an actor answers from a writer not in
  // `old_writers` (at most `hold_s`); true if one did (it is then present).
  // Writes agent k's observations; a refused write is counted, not fatal
  // (the slot's resend or deadline handles it).
  void WriteObservations(int k, const msg::Observations& obs);
  bool AwaitNewActor(int k, int t, const std::vector<uint64_t>& old_writers, double hold_s);
  // Returns how many agents' answers are awaited.
  int PublishObservations(const IterationRequest& req, int t, const rollout::StepRecord& rec,
                          SlotExchange* x);
  // Waits for the answers until the slot's deadline (re-sending now and then);
  // returns the oldest policy version that acted (UINT64_MAX: none).
  uint64_t CollectActions(const IterationRequest& req, int t, int outstanding,
                          Clock::time_point published, SlotExchange* x, rollout::StepRecord* rec);
  void RecordRoundTrip(int agent, uint64_t policy_version, double round_trip_us);
  // Agents still awaited hover and give no sample; returns how many. One
  // whose actor this process has no writer of (never heard since it started,
  // or forgotten for a replacement that never came) fails instead: there is
  // no live actor to be late (a restarted envsim does not know the UAVs that
  // failed before it).
  int HoverLateAgents(const IterationRequest& req, int t, const std::vector<bool>& waiting,
                      rollout::StepRecord* rec);
  Status StepEnvironments(const IterationRequest& req, rollout::StepRecord* rec,
                          std::vector<EpisodeAccumulator>* acc);
  void EncodeRolloutStep(const IterationRequest& req, int t, const rollout::StepRecord& rec,
                         uint64_t policy_version, bool final, msg::RolloutStep* out);
  Status Evaluate();
  // Fails every present agent whose actor lost its liveliness (an alive
  // writer seen asserting, not forgotten for a replacement), also in `rec`.
  void DrainLiveliness(rollout::StepRecord* rec);
  // The next learner command: the one held back by a superseded iteration,
  // else one taken from the control topic within `wait`.
  std::optional<msg::Control> NextCommand(std::chrono::milliseconds wait);
  std::optional<msg::Control> TakeCommand(std::chrono::milliseconds wait);  // decoded, or none
  // During the training iteration `req`: has a command of another learner
  // start (restarted, resumed, a standby's) arrived? The actors follow that
  // learner's weights and refuse the old one's observations, so the
  // iteration cannot finish. Or this learner's repeat of the iteration for
  // this envsim (it lost part of the rollout)? The command is held for Run.
  bool SupersededBy(const IterationRequest& req);
  bool HeldCommandSupersedes(const IterationRequest& req) const;  // without taking anything
  // `c` asks this envsim to run `iteration` of `instance` again (a repeat
  // later than `attempt`, this envsim listed).
  bool IsRepeatForMe(const msg::Control& c, uint64_t instance, uint64_t iteration,
                     uint32_t attempt) const;
  // Agent k has no live actor: its UAV fails in every environment, and in
  // this slot's record (`rec`, if given) too.
  void FailAgent(int k, rollout::StepRecord* rec);
  bool HasKnownWriter(int k) const;
  // Decodes and checks one actions sample (a malformed one is counted bad and
  // dropped) and maps its writer to its agent; false if it is not valid.
  bool DecodeActions(const dds::Sample& sample, msg::Actions* a);
  // Checks one actions sample against slot t: a valid answer that this slot
  // still waits for fills `rec` and returns its agent (and policy version);
  // a malformed one is counted bad, another slot's or agent's stale: -1.
  // Any valid sample marks its agent present (a restarted actor).
  int AcceptActions(const dds::Sample& sample, const IterationRequest& req, int t,
                    const std::vector<bool>& waiting, rollout::StepRecord* rec, uint64_t* policy_version);

  EnvSimOptions opt_;
  std::unique_ptr<VectorEnv> venv_;
  std::atomic<bool> stop_{false};  // before dds_: its freeze watch may set it until dds_ is gone
  dds::DdsContext dds_;
  std::vector<std::unique_ptr<dds::EnvelopeWriter>> obs_writers_;  // per agent
  std::unique_ptr<dds::EnvelopeWriter> rollout_writer_;
  std::unique_ptr<dds::EnvelopeReader> action_reader_, control_reader_;
  std::optional<msg::Control> next_command_;  // taken during an iteration, run next
  // A remote writer's agent and participant (the process it lives in).
  struct WriterOf {
    int agent = 0;
    uint64_t participant = 0;
  };
  std::map<uint64_t, WriterOf> writer_agent_;   // action writer -> its agent
  std::vector<std::unique_ptr<dds::EnvelopeReader>> alive_readers_;  // per agent
  std::map<uint64_t, WriterOf> alive_writers_;  // alive writer seen asserting -> its agent
  RunFolder* trace_ = nullptr;            // evaluation: where every slot is traced
  std::vector<int> actions_;              // a slot's actions, reused
  std::vector<StepResult> results_;
  std::vector<bool> present_;             // agent has a live actor
  std::vector<int> unanswered_slots_;     // per agent: slots in a row it was awaited in vain
  std::vector<int> wanted_next_iteration_;  // killed without a back slot (restart_killed_next_iteration)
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
