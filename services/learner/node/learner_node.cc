#include "services/learner/node/learner_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <random>
#include <set>
#include <thread>

#include "common/dds/topics.h"
#include "common/phases.h"
#include "common/rollout/rollout_codec.h"
#include "common/wire_checks.h"
#include "messages.pb.h"

namespace tag::learn {

using Clock = std::chrono::steady_clock;

Status LearnerNode::Configure(const LearnerOptions& opt) {
  opt_ = opt;
  if (opt.num_envsims < 1 || opt.envs_per_envsim < 1)
    return Status::Error("need at least one envsim with one environment");
  if (Status s = envsim::ValidateSimConfig(opt.sim); !s.ok()) return s;
  spec_ = rollout::MakeEnvSpec(opt.sim.uav.count, opt.sim.users.count, opt.sim.episode.slots);
  opt_.session.num_envs = opt.num_envsims * opt.envs_per_envsim;
  Status d = dds_.Init(opt.domain, opt.profile_file,
                       opt.standby ? "tag-learner-standby" : "tag-learner");
  if (!d.ok()) return d;
  dds_.WatchForFreezes([this] { Stop(); });
  instance_ = std::random_device{}() * 4294967296ULL + std::random_device{}() + 1;
  if (opt.standby) {
    standby_control_reader_ = dds_.Reader(topics::Control());
    if (!standby_control_reader_) return Status::Error("cannot create the standby's DDS reader");
    return Status::Ok();
  }
  return Activate();
}

Status LearnerNode::Activate() {
  StatusOr<std::unique_ptr<LearnerSession>> s =
      OpenSession(opt_.session, spec_, opt_.ppo, opt_.qmix);
  if (!s.ok()) return s.status();
  session_ = std::move(*s);
  const uint32_t strength = opt_.ownership_strength;
  policy_writer_ = dds_.Writer(topics::Policy(), strength);
  control_writer_ = dds_.Writer(topics::Control(), strength);
  progress_writer_ = dds_.Writer(topics::Progress(), strength);
  rollout_reader_ = dds_.Reader(topics::Rollout());
  rollout_reader_->WatchMatches();  // a rollout writer matched again: steps lost (Run)
  if (!policy_writer_ || !control_writer_ || !progress_writer_ || !rollout_reader_)
    return Status::Error("cannot create the learner's DDS readers and writers");
  if (session_->resumed()) {
    resumed_at_episode_ = session_->episodes_done();
    spdlog::info("learner: resumed at episode {} (policy version {})",
                 session_->episodes_done(), session_->policy_version());
  }
  return Status::Ok();
}

Status LearnerNode::WaitAsStandby(bool* took_over) {
  *took_over = false;
  if (!opt_.standby) return Status::Error("not a standby learner");
  bool seen_active = false;
  while (!stop_) {
    // The active learner's commands come first: a SHUTDOWN (the run done)
    // is read before its writer's unmatching when it leaves.
    while (auto sample = standby_control_reader_->Take(std::chrono::milliseconds(50))) {
      msg::Control c;
      if (!standby_control_reader_->Decode(*sample, &c)) continue;
      if (c.command() == msg::Control::SHUTDOWN) {
        spdlog::info("learner: standby: the run is finished; leaving");
        return Status::Ok();
      }
    }
    const int active = standby_control_reader_->Matched();
    if (active > 0 && !seen_active) spdlog::info("learner: standby: following the active learner");
    seen_active |= active > 0;
    if (!seen_active || active > 0) continue;
    const auto lost = Clock::now();
    spdlog::warn("learner: standby: the active learner is gone (its liveliness lost); taking over");
    standby_control_reader_.reset();
    if (Status s = Activate(); !s.ok()) return s;
    spdlog::info("learner: standby took over in {:.3f} s: episode {}, policy version {}",
                 std::chrono::duration<double>(Clock::now() - lost).count(),
                 session_->episodes_done(), session_->policy_version());
    *took_over = true;
    return Status::Ok();
  }
  return Status::Ok();
}
int64_t LearnerNode::episodes_done() const { return session_ ? session_->episodes_done() : 0; }


void LearnerNode::PublishPolicy() {
  msg::Policy p;
  const PolicyWeights w = session_->Policy();
  p.set_version(w.version);
  p.set_blob(EncodePolicyBlob(w));
  p.set_exploration_epsilon(session_->exploration_epsilon());
  p.set_learner_instance(instance_);
  policy_writer_->Write(0, p);
}

void LearnerNode::PublishProgress(const TrainReport& rep) {
  msg::LearnerProgress p;
  p.set_method(opt_.session.method);
  p.set_update(rep.update);
  p.set_policy_version(rep.policy_version);
  p.set_episodes_done(rep.episodes_done);
  p.set_episodes_total(rep.episodes_total);
  p.set_mean_reward(rep.reward);
  p.set_mean_coverage(rep.coverage);
  p.set_policy_loss(rep.policy_loss);
  p.set_value_loss(rep.value_loss);
  p.set_entropy(rep.entropy);
  p.set_epsilon(rep.qmix.epsilon);
  p.set_td_loss(rep.qmix.td_loss);
  p.set_rollout_s(rep.rollout_s);
  p.set_update_s(rep.update_s);
  p.set_seconds_per_episode(rep.seconds_per_episode);
  progress_writer_->Write(0, p);
}

void LearnerNode::SendIteration(uint64_t iteration, int64_t first) {
  command_.Clear();
  command_.set_command(msg::Control::RUN_ITERATION);
  command_.set_iteration(iteration);
  command_.set_policy_version(opt_.async ? 0 : session_->policy_version());
  command_.set_first_episode(first);
  command_.set_phase(PhaseName(PhaseForEpisode(first, opt_.sim.phase)));
  command_.set_learner_instance(instance_);
  control_writer_->Write(0, command_);
}

// One iteration's rollout as it arrives, envsim by envsim.
struct LearnerNode::Collection {
  Collection(int n, uint64_t iteration_, uint64_t version_)
      : iteration(iteration_), version(version_), oldest_version(version_), rows_seen(n, 0),
        rows(n), attempt_of(n, 0), repeat_asked(n, false), final_seen(n, false) {}
  uint64_t iteration, version;
  uint64_t oldest_version;  // async: the oldest weights that acted
  std::vector<int> rows_seen;
  std::vector<std::vector<rollout::EpisodeRow>> rows;
  int finals = 0;
  Clock::time_point last_step = Clock::now(), last_sent = Clock::now();
  bool any_step = false;
  // A partition longer than the DDS lease drops the rollout steps an envsim
  // writes meanwhile (the topic is volatile): seen as a gap in its slots,
  // or as its writer matching again before its final step came. It is
  // then asked to run the iteration again from slot 0 (the same seeds, the
  // same weights, the actors' same answers: the same rollout), and its
  // steps of the run given up are ignored.
  std::vector<uint32_t> attempt_of;  // the run of each envsim's rollout taken
  std::vector<bool> repeat_asked;    // asked; its slot 0 not seen yet
  std::vector<bool> final_seen;
  uint32_t attempts = 0;
  rollout::StepRecord rec;
};

void LearnerNode::AskRepeat(Collection* c, int id, const char* why) {
  if (c->repeat_asked[id] || c->final_seen[id]) return;
  c->repeat_asked[id] = true;
  c->attempt_of[id] = ++c->attempts;
  c->rows_seen[id] = 0;
  command_.set_attempt(c->attempts);
  command_.clear_repeat_envsims();
  for (int j = 0; j < opt_.num_envsims; ++j)
    if (c->repeat_asked[j]) command_.add_repeat_envsims(static_cast<uint32_t>(j));
  control_writer_->Write(0, command_);
  ++repeated_iterations_;
  spdlog::warn("learner: {} of envsim {} in iteration {}: asking it to run the iteration again "
               "(attempt {})",
               why, id, c->iteration, c->attempts);
}

void LearnerNode::WatchRolloutWriters(Collection* c) {
  for (const dds::LivelinessEvent& ev : rollout_reader_->TakeMatches()) {
    const auto w = writer_envsim_.find(ev.writer);
    if (w == writer_envsim_.end()) continue;  // never heard: nothing of it to lose
    if (!ev.alive)
      lost_writers_.insert(ev.writer);
    else if (lost_writers_.erase(ev.writer))
      AskRepeat(c, w->second, "the rollout writer matched again (after a partition?)");
  }
}

void LearnerNode::TakeStep(const dds::Sample& s, Collection* c) {
  const int N = opt_.num_envsims, Ee = opt_.envs_per_envsim;
  const int K = spec_.num_agents, T = spec_.episode_slots;
  msg::RolloutStep step;
  if (!rollout_reader_->Decode(s, &step)) {
    ++dropped_steps_;
    return;
  }
  // Content first, whatever the step's iteration: every malformed step
  // is counted, not only those of the current iteration.
  const int id = static_cast<int>(step.envsim_id());
  const bool final = step.final();
  auto validate = [&]() -> Status {
    if (id < 0 || id >= N || s.key != step.envsim_id())
      return Status::Error("rollout step of an unknown envsim");
    if (final && step.episodes_size() != Ee)
      return Status::Error("final rollout step without its episodes");
    return wire::CheckRolloutStep(step, Ee, K, spec_.obs_dim, spec_.state_dim,
                                  rollout::CriticGraphLayout::kNeighbourDim);
  };
  if (Status valid = validate(); !valid.ok()) {
    ++dropped_steps_;
    rollout_reader_->DropBadContent(valid.message());
    return;
  }
  // A late step of an old iteration, or one made for a learner before a restart.
  if (step.iteration() != c->iteration || step.learner_instance() != instance_) return;
  writer_envsim_[s.writer] = id;
  // Of a run given up, or a duplicate.
  if (step.attempt() < c->attempt_of[id] || c->final_seen[id]) return;
  if (step.attempt() > c->attempt_of[id]) {
    // A run of a repeat meant for another envsim (this one had not run the
    // iteration yet: restarted, or its command came late).
    c->attempt_of[id] = step.attempt();
    c->rows_seen[id] = 0;
  }
  if (!final && step.slot() == 0 && c->rows_seen[id] > 0) {
    // The envsim restarted and runs this iteration again from its start:
    // its rows so far are replaced as they come.
    spdlog::warn("learner: envsim {} restarted iteration {}; taking its rollout anew", id,
                 c->iteration);
    c->rows_seen[id] = 0;
  }
  const uint32_t expected = final ? T : c->rows_seen[id];
  if (step.slot() > expected || (final && c->rows_seen[id] < T)) {
    ++rollout_gaps_;
    AskRepeat(c, id, "a gap in the rollout steps");
    return;
  }
  if (step.slot() != expected) {
    ++dropped_steps_;
    rollout_reader_->DropBadContent("rollout step out of order");
    return;
  }
  c->repeat_asked[id] = false;
  rollout::FillStep(step, &c->rec);
  c->last_step = Clock::now();
  c->any_step = true;
  if (!final) c->oldest_version = std::min<uint64_t>(c->oldest_version, step.policy_version());
  if (opt_.async && !final &&
      step.policy_version() + static_cast<uint64_t>(opt_.max_policy_lag) < c->version) {
    // Acted with weights too old: keep the slot out of the losses (the UAVs
    // did not fail: GAE's chain and the critic's view stay whole).
    std::fill(c->rec.acted.begin(), c->rec.acted.end(), 0);
    ++stale_slots_;
  }
  session_->AddRow(static_cast<int>(step.slot()), id * Ee, c->rec);
  ++c->rows_seen[id];
  if (final) {
    for (const auto& m : step.episodes()) c->rows[id].push_back(rollout::DecodeEpisode(m));
    c->final_seen[id] = true;
    ++c->finals;
  }
}

// A session's write refused because the run folder is another learner's
// now is a takeover, not a fault of this run.
Status LearnerNode::Failed(Status s) {
  if (!s.ok()) (void)CheckFence(true);
  return s;
}

Status LearnerNode::CheckFence(bool now) {
  if (!now && Clock::now() - fence_checked_ < kFenceEvery) return Status::Ok();
  fence_checked_ = Clock::now();
  Status held = session_->StillHoldsRunFolder();
  superseded_ |= !held.ok();
  return held;
}

Status LearnerNode::CollectRollout(Collection* c) {
  while (c->finals < opt_.num_envsims && !stop_) {
    std::optional<dds::Sample> s = rollout_reader_->Take(std::chrono::milliseconds(100));
    if (Status f = CheckFence(false); !f.ok()) return f;
    WatchRolloutWriters(c);
    if (!s && !c->any_step && Clock::now() - c->last_sent > kResendAfter) {
      // Nothing of this iteration yet: the weights and the command again.
      // A restarted learner's first ones may have been dropped by the
      // readers while the dead learner, not yet unmatched, still owned the
      // topics (exclusive ownership, equal strength); the readers take a
      // repeat once (same version, same iteration).
      PublishPolicy();
      control_writer_->Write(0, command_);
      c->last_sent = Clock::now();
      ++resent_commands_;
    }
    if (s) {
      TakeStep(*s, c);
    } else if (Clock::now() - c->last_step >
               std::chrono::duration<double>(opt_.iteration_timeout_s)) {
      return Status::Error("no rollout step for " + std::to_string(opt_.iteration_timeout_s) +
                           " s");
    }
  }
  return Status::Ok();
}

Status LearnerNode::Run(const std::function<void(const TrainReport&)>& on_update) {
  const int E = opt_.num_envsims * opt_.envs_per_envsim;
  PublishPolicy();
  // Iteration commands: synchronous runs send each one once the update's
  // policy is out (minimum version = the new weights), the critic still
  // learning; asynchronous runs send the next one as soon as a rollout is
  // complete, before updating on it.
  const int64_t episodes = opt_.session.episodes;
  bool next_sent = false;
  while (session_->episodes_done() < episodes && !stop_) {
    const auto t0 = Clock::now();
    const uint64_t iteration = static_cast<uint64_t>(session_->update());
    const uint64_t version = session_->policy_version();
    if (!next_sent) SendIteration(iteration, session_->episodes_done());
    next_sent = false;

    session_->BeginRollout();
    Collection c(opt_.num_envsims, iteration, version);
    if (Status s = CollectRollout(&c); !s.ok()) return s;
    if (stop_) break;
    const int64_t next_first = session_->episodes_done() + E;
    if (opt_.async && next_first < episodes) {  // collect the next rollout meanwhile
      SendIteration(iteration + 1, next_first);
      next_sent = true;
    }
    std::vector<rollout::EpisodeRow> all;
    for (auto& r : c.rows) all.insert(all.end(), r.begin(), r.end());
    const double rollout_s = std::chrono::duration<double>(Clock::now() - t0).count();
    StatusOr<TrainReport> rep =
        session_->BeginUpdate(std::move(all), opt_.async ? c.oldest_version : version, rollout_s);
    if (!rep.ok()) return Failed(rep.status());
    PublishPolicy();
    // Synchronous: the next rollout starts on the new policy while the
    // critic's epochs finish here (they read only this rollout; the next
    // one's steps wait in the reader until FinishUpdate returns).
    if (!opt_.async && !next_sent && session_->episodes_done() < episodes && !stop_) {
      SendIteration(session_->update(), session_->episodes_done());
      next_sent = true;
    }
    if (Status s = session_->FinishUpdate(&*rep); !s.ok()) return Failed(s);
    PublishProgress(*rep);
    if (on_update) on_update(*rep);
  }
  if (stop_) {
    spdlog::info("learner: stopping; writing a final checkpoint at episode {}",
                 session_->episodes_done());
    return Failed(session_->Checkpoint());
  }
  SendShutdown(opt_.num_envsims);
  return Status::Ok();
}

// The latched SHUTDOWN lives only as long as this writer: an envsim that
// has not matched yet (it joins late: a resumed run that had already ended,
// a slow start, a partition) would never hear it if the learner left at
// once. So the learner stays, bounded by --shutdown-wait (30 s), until
// `envsims` envsims have left after it was written (an envsim leaves on
// SHUTDOWN: its rollout writer unmatches), and says once what it did not see.
// It counts departures, not the control writer's matches: an envsim that
// hears the command and leaves before the learner first looks (a quiet,
// fast machine) was never seen matched at all, and the learner waited out
// the whole bound for it.
void LearnerNode::SendShutdown(int envsims) {
  const auto wait = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(opt_.shutdown_wait_s));
  rollout_reader_->TakeMatches();  // the run's: only departures from now on count
  msg::Control c;
  c.set_command(msg::Control::SHUTDOWN);
  c.set_iteration(session_->update());
  control_writer_->Write(0, c);
  const auto until = Clock::now() + wait;
  std::set<uint64_t> left;
  while (static_cast<int>(left.size()) < envsims && Clock::now() < until) {
    for (const dds::LivelinessEvent& ev : rollout_reader_->TakeMatches())
      if (!ev.alive) left.insert(ev.writer);
    if (static_cast<int>(left.size()) < envsims)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (static_cast<int>(left.size()) < envsims)
    spdlog::warn("learner: after {} s, {} of {} envsims had left on the shutdown ({} matched to the "
                 "command now); leaving anyway",
                 opt_.shutdown_wait_s, left.size(), envsims, control_writer_->Matched());
}

}  // namespace tag::learn
