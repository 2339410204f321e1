#include "services/envsim/node/envsim_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <thread>

#include "common/dds/topics.h"
#include "common/quantile.h"
#include "common/rollout/rollout_codec.h"
#include "common/wire_checks.h"
#include "messages.pb.h"
#include "services/envsim/env/capture_state.h"
#include "services/envsim/node/slot_deadline.h"
#include "services/envsim/run/baseline_runner.h"

namespace tag::envsim {

using Clock = std::chrono::steady_clock;
constexpr auto kResendInterval = std::chrono::milliseconds(500);
constexpr auto kMonitorInterval = std::chrono::milliseconds(50);  // the live view: <= 20 frames/s

double EnvSimCounters::RoundTripQuantileUs(double q) const { return Quantile(round_trip_us, q); }

StatusOr<FaultSpec> ParseFaultSpec(const std::string& text) {
  FaultSpec f;
  char c1 = 0, c2 = 0;
  std::istringstream in(text);
  if (!(in >> f.agent >> c1 >> f.episode >> c2 >> f.slot) || c1 != ':' || c2 != ':' ||
      f.agent < 0 || f.episode < 0 || f.slot < 0)
    return Status::Error("fault '" + text +
                         "' is not agent:episode:slot[:back_slot] (non-negative)");
  char c3 = 0;
  if (in >> c3) {
    if (c3 != ':' || !(in >> f.back_slot) || f.back_slot <= f.slot)
      return Status::Error("fault '" + text + "': its back slot must follow its slot " +
                           std::to_string(f.slot));
  }
  if (std::string rest; in >> rest)
    return Status::Error("fault '" + text + "' is not agent:episode:slot[:back_slot]");
  return f;
}

Status EnvSimNode::Configure(const EnvSimOptions& opt) {
  opt_ = opt;
  if (Status s = ValidateSimConfig(opt.sim); !s.ok()) return s;
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  for (const FaultSpec& f : opt.faults) {
    if (f.agent >= opt.sim.uav.count)
      return Status::Error("fault names agent " + std::to_string(f.agent) + " of " +
                           std::to_string(opt.sim.uav.count));
    if (f.slot >= opt.sim.episode.slots || f.back_slot >= opt.sim.episode.slots)
      return Status::Error("fault names a slot past the episode's " +
                           std::to_string(opt.sim.episode.slots));
  }
  venv_ = std::make_unique<VectorEnv>(opt.sim, opt.num_envs, opt.seed);
  present_.assign(opt.sim.uav.count, true);
  unanswered_slots_.assign(opt.sim.uav.count, 0);
  Status s = dds_.Init(opt.domain, opt.profile_file, "tag-envsim-" + std::to_string(opt.envsim_id),
                       opt.liveliness_lease_s);
  if (!s.ok()) return s;
  dds_.WatchForFreezes([this] { Stop(); });
  obs_writers_.clear();
  for (int k = 0; k < opt.sim.uav.count; ++k) {
    obs_writers_.push_back(dds_.Writer(topics::Observations(k)));
    if (!obs_writers_.back()) return Status::Error("cannot create the observation writer of agent " +
                                                   std::to_string(k));
  }
  rollout_writer_ = dds_.Writer(topics::Rollout());
  health_.assign(opt.sim.uav.count, AgentHealth{});
  if (opt.envsim_id == 0) {
    monitor_writer_ = dds_.Writer(topics::Monitor());
    if (!monitor_writer_) return Status::Error("cannot create the envsim's monitor writer");
  }
  action_reader_ = dds_.Reader(topics::Actions());
  control_reader_ = dds_.Reader(topics::Control());
  if (!rollout_writer_ || !action_reader_ || !control_reader_)
    return Status::Error("cannot create the envsim's DDS readers and writers");
  alive_readers_.clear();
  for (int k = 0; k < opt.sim.uav.count; ++k) {
    alive_readers_.push_back(dds_.Reader(topics::ActorAlive(k)));
    if (!alive_readers_.back())
      return Status::Error("cannot create the liveliness reader of agent " + std::to_string(k));
  }
  return Status::Ok();
}

void EnvSimNode::DrainLiveliness(rollout::StepRecord* rec) {
  for (int k = 0; k < static_cast<int>(alive_readers_.size()); ++k) {
    for (const dds::LivelinessEvent& ev : alive_readers_[k]->TakeLiveliness()) {
      if (ev.alive) {  // its first assertion (or the first after a lapse)
        alive_writers_[ev.writer] = {k, ev.participant};
        continue;
      }
      auto it = alive_writers_.find(ev.writer);
      if (it == alive_writers_.end()) continue;  // never alive, or forgotten for a replacement
      alive_writers_.erase(it);
      // The dead process's action writer of this UAV goes with it.
      std::erase_if(writer_agent_, [&](const auto& w) {
        return w.second.agent == k && w.second.participant == ev.participant;
      });
      if (!present_[k]) continue;
      FailAgent(k, rec);
      ++counters_.liveliness_failures;
      spdlog::warn("envsim {}: actor {} lost liveliness: UAV {} failed in all {} environments",
                   opt_.envsim_id, k, k, venv_->size());
    }
  }
}

void EnvSimNode::FailAgent(int k, rollout::StepRecord* rec) {
  present_[k] = false;
  venv_->FailUav(k);  // in every environment at once
  if (!rec) return;
  for (int e = 0; e < rec->num_envs; ++e) {  // it no longer acts in this slot either
    rec->alive[e * rec->num_agents + k] = 0;
    rec->acted[e * rec->num_agents + k] = 0;
  }
}

bool EnvSimNode::HasKnownWriter(int k) const {
  return std::any_of(writer_agent_.begin(), writer_agent_.end(),
                     [k](const auto& w) { return w.second.agent == k; });
}

bool EnvSimNode::DecodeActions(const dds::Sample& sample, msg::Actions* a) {
  if (!action_reader_->Decode(sample, a)) return false;
  if (Status ok = wire::CheckActions(*a, sample.key, venv_->size(), venv_->spec().num_agents,
                                     kNumActions);
      !ok.ok()) {
    ++counters_.bad_actions;
    action_reader_->DropBadContent(ok.message());
    return false;
  }
  writer_agent_[sample.writer] = {static_cast<int>(a->agent()), sample.participant};
  return true;
}

int EnvSimNode::AcceptActions(const dds::Sample& sample, const IterationRequest& req, int t,
                              const std::vector<bool>& waiting, rollout::StepRecord* rec,
                              uint64_t* policy_version) {
  const int E = venv_->size(), K = venv_->spec().num_agents;
  msg::Actions a;
  if (!DecodeActions(sample, &a)) return -1;
  const int k = static_cast<int>(a.agent());
  if (!present_[k]) {
    present_[k] = true;  // a restarted (or reconnected) actor: it serves from the next iteration
    spdlog::info("envsim {}: actor {} is back at slot {} of episodes {}-{}; its UAV serves from "
                 "the next iteration",
                 opt_.envsim_id, k, t, req.base_episode, req.base_episode + E - 1);
  }
  if (a.envsim_id() != static_cast<uint32_t>(opt_.envsim_id) || a.iteration() != req.iteration ||
      a.slot() != static_cast<uint32_t>(t) || a.policy_version() < req.min_policy_version ||
      !waiting[k]) {
    ++counters_.stale_actions;
    return -1;
  }
  for (int e = 0; e < E; ++e) {
    const size_t i = static_cast<size_t>(e) * K + k;
    if (!rec->alive[i]) continue;
    rec->actions[i] = a.actions(e);
    rec->log_probs[i] = a.log_probs(e);
  }
  *policy_version = a.policy_version();
  return k;
}

void EnvSimNode::ResetForIteration(const IterationRequest& req) {
  venv_->Reset(req.base_episode, req.phase);  // common/seeds.h: episode n's seed, wherever it runs
  DrainLiveliness(nullptr);
  for (int k : wanted_next_iteration_) {
    if (present_[k] || !AnnounceRestart(k, req.base_episode, 0)) continue;  // back already, or missed
    ++counters_.restarts_served;
    spdlog::info("envsim {}: actor {} is back; UAV {} serves episode {} from slot 0",
                 opt_.envsim_id, k, k, req.base_episode);
  }
  wanted_next_iteration_.clear();
  for (int k = 0; k < venv_->spec().num_agents; ++k)
    if (!present_[k]) venv_->FailUav(k);  // no live actor: the UAV is down from the start
}

bool EnvSimNode::AnnounceRestart(int k, int64_t episode, int t) {
  std::printf("FAULT restart-actor %d episode %lld slot %d\n", k, static_cast<long long>(episode), t);
  std::fflush(stdout);
  ++counters_.restarts_announced;
  if (!present_[k]) AwaitNewActor(k, t, {}, kRestartHoldS);
  if (present_[k]) return true;
  // The launcher counts this as a fault asked for that did not happen.
  std::printf("FAULT restart-missed %d episode %lld slot %d\n", k, static_cast<long long>(episode), t);
  std::fflush(stdout);
  spdlog::warn("envsim {}: actor {} not back {:.0f} s after its announced restart; its UAV stays "
               "down",
               opt_.envsim_id, k, kRestartHoldS);
  return false;
}

void EnvSimNode::InjectDueFaults(int64_t base_episode, int t) {
  // The iteration that holds the episode (one actor serves all of this
  // envsim's environments: its death fails that UAV in every one of them).
  const auto holds = [&](const FaultSpec& f) {
    return f.episode >= base_episode && f.episode < base_episode + venv_->size();
  };
  for (const FaultSpec& f : opt_.faults) {
    if (!holds(f) || f.slot != t) continue;
    std::printf("FAULT kill-actor %d episode %lld slot %d\n", f.agent,
                static_cast<long long>(f.episode), f.slot);
    std::fflush(stdout);
    ++counters_.faults_announced;
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(kFaultHoldS));
    while (present_[f.agent] && !stop_ && Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      DrainLiveliness(nullptr);
    }
    if (present_[f.agent])
      spdlog::warn("envsim {}: actor {} still alive {:.0f} s after its announced fault; going on",
                   opt_.envsim_id, f.agent, kFaultHoldS);
    if (f.back_slot < 0 && opt_.restart_killed_next_iteration)
      wanted_next_iteration_.push_back(f.agent);
  }
  for (const FaultSpec& f : opt_.faults) {
    if (!holds(f) || f.back_slot != t || !AnnounceRestart(f.agent, f.episode, t)) continue;
    venv_->RecoverUav(f.agent);  // in every environment: it serves this slot
    ++counters_.restarts_served;
    spdlog::info("envsim {}: actor {} is back; UAV {} serves again from slot {}",
                 opt_.envsim_id, f.agent, f.agent, t);
  }
}

void EnvSimNode::WriteObservations(int k, const msg::Observations& obs) {
  if (!obs_writers_[k]->Write(k, obs)) ++counters_.unsent_observations;
}

bool EnvSimNode::AwaitNewActor(int k, int t, const std::vector<uint64_t>& old_writers,
                               double hold_s) {
  // The new actor is known by its answer to the probe (an observation of its
  // UAV, dead in every environment), asked again every 50 ms.  Of an
  // iteration no run has: a late answer to it must never pass for the slot's
  // (seen: the hover of a probe's answer taken for slot B's action).
  msg::Observations probe;
  probe.set_envsim_id(opt_.envsim_id);
  probe.set_iteration(UINT64_MAX);
  probe.set_slot(t);
  probe.set_agent(k);
  probe.set_num_envs(venv_->size());
  probe.set_obs_dim(venv_->spec().obs_dim);
  probe.mutable_obs()->Resize(venv_->size() * venv_->spec().obs_dim, 0.0f);
  for (int e = 0; e < venv_->size(); ++e) probe.add_alive(false);
  const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(hold_s));
  while (!stop_ && Clock::now() < until) {
    WriteObservations(k, probe);
    for (const dds::Sample& s : action_reader_->TakeAtLeast(1, std::chrono::milliseconds(50))) {
      msg::Actions a;
      if (!DecodeActions(s, &a)) continue;
      ++counters_.stale_actions;  // an answer, but to no slot being played
      if (a.agent() == static_cast<uint32_t>(k) &&
          std::find(old_writers.begin(), old_writers.end(), s.writer) == old_writers.end()) {
        present_[k] = true;
        unanswered_slots_[k] = 0;
        return true;
      }
    }
    DrainLiveliness(nullptr);
  }
  return false;
}

void EnvSimNode::ReplaceWedgedActors(int t) {
  if (opt_.wedged_after_slots <= 0) return;
  for (int k = 0; k < venv_->spec().num_agents; ++k) {
    if (!present_[k] || unanswered_slots_[k] < opt_.wedged_after_slots) continue;
    // Its writers are forgotten first: their liveliness lost when the
    // launcher kills the process is a replacement, not the UAV's failure.
    std::vector<uint64_t> old_writers;
    for (auto it = writer_agent_.begin(); it != writer_agent_.end();) {
      if (it->second.agent == k) {
        old_writers.push_back(it->first);
        it = writer_agent_.erase(it);
      } else {
        ++it;
      }
    }
    std::erase_if(alive_writers_, [k](const auto& w) { return w.second.agent == k; });
    std::printf("FAULT replace-actor %d slot %d (%d slots unanswered, liveliness asserted)\n", k,
                t, unanswered_slots_[k]);
    std::fflush(stdout);
    ++counters_.wedged_actors;
    spdlog::error("envsim {}: actor {} answered none of {} slots while its liveliness was "
                  "asserted (a wedged transport?): asking for its replacement",
                  opt_.envsim_id, k, unanswered_slots_[k]);
    unanswered_slots_[k] = 0;  // asked again only after as many more slots in vain
    if (AwaitNewActor(k, t, old_writers, kRestartHoldS)) {
      ++counters_.wedged_healed;
      spdlog::info("envsim {}: actor {} replaced; it answers again from slot {}", opt_.envsim_id,
                   k, t);
    } else {
      spdlog::warn("envsim {}: no new actor {} answered within {:.0f} s", opt_.envsim_id, k,
                   kRestartHoldS);
    }
  }
}

int EnvSimNode::PublishObservations(const IterationRequest& req, int t, const rollout::StepRecord& rec,
                                    SlotExchange* x) {
  const int E = venv_->size(), K = venv_->spec().num_agents, obs_dim = venv_->spec().obs_dim;
  std::fill(x->waiting.begin(), x->waiting.end(), false);
  int outstanding = 0;
  for (int k = 0; k < K; ++k) {
    bool any = false;
    msg::Observations& obs_msg = x->sent[k];  // built in place, kept for a resend
    obs_msg.Clear();
    obs_msg.set_envsim_id(opt_.envsim_id);
    obs_msg.set_iteration(req.iteration);
    obs_msg.set_slot(t);
    obs_msg.set_agent(k);
    obs_msg.set_num_envs(E);
    obs_msg.set_obs_dim(obs_dim);
    obs_msg.set_min_policy_version(req.min_policy_version);
    obs_msg.set_greedy(req.greedy);
    obs_msg.set_first_episode(req.base_episode);
    obs_msg.set_learner_instance(req.learner_instance);
    for (int e = 0; e < E; ++e) {
      const size_t i = static_cast<size_t>(e) * K + k;
      obs_msg.mutable_obs()->Add(&rec.obs[i * obs_dim], &rec.obs[i * obs_dim] + obs_dim);
      obs_msg.add_alive(rec.alive[i] != 0);
      any |= rec.alive[i] != 0;
    }
    if (!any) {
      // An absent agent is probed every slot (all environments dead): a
      // restarted actor answers, is recognised by its writer, and its UAV
      // serves from the next episode.
      if (!present_[k]) WriteObservations(k, obs_msg);
      continue;
    }
    WriteObservations(k, obs_msg);
    x->waiting[k] = true;
    ++outstanding;
  }
  return outstanding;
}

uint64_t EnvSimNode::CollectActions(const IterationRequest& req, int t, int outstanding,
                                    Clock::time_point published, SlotExchange* x,
                                    rollout::StepRecord* rec) {
  const int K = venv_->spec().num_agents;
  uint64_t oldest_version = UINT64_MAX;
  SlotDeadline deadline(
      Clock::now(), std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                        t == 0 ? opt_.first_slot_timeout_s : opt_.action_timeout_s)));
  auto next_resend = Clock::now() + kResendInterval;
  if (outstanding == 0) {
    // No UAV serves, so no answer is awaited; but an actor that comes back
    // (after a partition, every actor at once) answers its probe, and must
    // be heard: its UAV serves from the next iteration.
    uint64_t version = 0;
    for (const dds::Sample& sample : action_reader_->TakeAtLeast(0, Clock::duration::zero()))
      AcceptActions(sample, req, t, x->waiting, rec, &version);
    return oldest_version;
  }
  while (outstanding > 0 && !stop_) {
    const auto now = Clock::now();
    if (deadline.Passed(now)) break;
    if (req.training && SupersededBy(req)) return oldest_version;
    if (now >= next_resend) {
      // The first exchange after a peer's death was seen to vanish without
      // a trace; asking again is harmless (an actor's answer to a slot is
      // the same every time, and a duplicate is counted stale).
      for (int k = 0; k < K; ++k)
        if (x->waiting[k]) WriteObservations(k, x->sent[k]);
      ++counters_.resent_observations;
      next_resend = now + kResendInterval;
    }
    // Woken once all outstanding answers are in (or at 50 ms, to watch
    // liveliness), not once per answer.
    const std::vector<dds::Sample> batch = action_reader_->TakeAtLeast(
        outstanding, deadline.NextWait(now, std::chrono::milliseconds(50)));
    DrainLiveliness(rec);
    for (int k = 0; k < K; ++k)
      if (x->waiting[k] && !present_[k]) {
        x->waiting[k] = false;
        --outstanding;
      }
    for (const dds::Sample& sample : batch) {
      uint64_t version = 0;
      const int k = AcceptActions(sample, req, t, x->waiting,
                                  rec, &version);
      if (k < 0) continue;
      RecordRoundTrip(k, version, std::chrono::duration<double, std::micro>(
                                      sample.received - published).count());
      oldest_version = std::min(oldest_version, version);
      unanswered_slots_[k] = 0;
      x->waiting[k] = false;
      --outstanding;
    }
  }
  if (outstanding == 0 && t > 0)  // slot 0 also waits for new weights: not a round trip
    counters_.round_trip_us.push_back(
        std::chrono::duration<double, std::micro>(Clock::now() - published).count());
  return oldest_version;
}

void EnvSimNode::RecordRoundTrip(int agent, uint64_t policy_version, double round_trip_us) {
  AgentHealth& h = health_[agent];
  h.policy_version = policy_version;
  if (h.round_trip_us.size() < kHealthWindow) h.round_trip_us.push_back(round_trip_us);
  else h.round_trip_us[h.next] = round_trip_us;
  h.next = (h.next + 1) % kHealthWindow;
}

int EnvSimNode::HoverLateAgents(const IterationRequest& req, int t,
                                const std::vector<bool>& waiting, rollout::StepRecord* rec) {
  const int E = venv_->size(), K = venv_->spec().num_agents;
  int late = 0;
  for (int k = 0; k < K; ++k) {
    if (!waiting[k]) continue;
    if (!HasKnownWriter(k)) {
      FailAgent(k, rec);
      ++counters_.never_heard_failures;
      spdlog::warn("envsim {}: actor {} has not answered this envsim (slot {}, iteration {}): "
                   "no live actor, UAV {} failed in all {} environments",
                   opt_.envsim_id, k, t, req.iteration, k, E);
      continue;
    }
    // Alive but late: hover this slot, and keep the sample out of the
    // losses (its action was not drawn from the policy).  The UAV stays
    // alive in the record: GAE's return chain and the critic's view of
    // the fleet must not see a failure that did not happen.
    ++counters_.missed_actions;
    ++unanswered_slots_[k];
    ++late;
    ++health_[k].missed_slots;
    if (t == 0 || counters_.missed_actions % 100 == 1)
      spdlog::warn("envsim {}: actor {} missed the deadline of slot {} (iteration {})",
                   opt_.envsim_id, k, t, req.iteration);
    for (int e = 0; e < E; ++e) rec->acted[e * K + k] = 0;
  }
  return late;
}

Status EnvSimNode::StepEnvironments(const IterationRequest& req, rollout::StepRecord* rec,
                                    std::vector<EpisodeAccumulator>* acc) {
  const int E = venv_->size(), K = venv_->spec().num_agents;
  actions_.assign(rec->actions.begin(), rec->actions.begin() + E * K);
  venv_->Step(actions_, results_);
  ++counters_.slots;
  if (monitor_writer_) PublishFleetFrame(req.iteration, req.base_episode, req.phase, results_[0]);
  for (int e = 0; e < E; ++e) {
    rec->rewards[e] = static_cast<float>(results_[e].metrics.reward);
    (*acc)[e].Add(results_[e]);
    if (!trace_ || req.base_episode + e >= opt_.evaluate.episodes) continue;
    // Who served in this slot: the state the actions were chosen in.
    const std::vector<uint8_t> alive(rec->alive.begin() + e * K, rec->alive.begin() + (e + 1) * K);
    if (Status s = trace_->AppendTrace(req.base_episode + e, opt_.evaluate.method,
                                       opt_.sim.scenario, opt_.seed, results_[e], venv_->env(e),
                                       alive);
        !s.ok())
      return s;
  }
  return Status::Ok();
}

void EnvSimNode::EncodeRolloutStep(const IterationRequest& req, int t, const rollout::StepRecord& rec,
                                   uint64_t policy_version, bool final, msg::RolloutStep* out) {
  out->Clear();
  out->set_envsim_id(opt_.envsim_id);
  out->set_iteration(req.iteration);
  out->set_slot(t);
  out->set_policy_version(policy_version);
  out->set_learner_instance(req.learner_instance);
  out->set_attempt(req.attempt);
  rollout::EncodeStep(rec, final, out);
}

StatusOr<EnvSimNode::IterationResult> EnvSimNode::RunIteration(const IterationRequest& req) {
  const int E = venv_->size(), K = venv_->spec().num_agents, T = venv_->spec().episode_slots;
  ResetForIteration(req);
  IterationResult result;
  std::vector<EpisodeAccumulator> acc(E);
  int64_t missed_this_episode = 0;
  rollout::StepRecord rec;
  SlotExchange x;
  x.sent.resize(K);
  x.waiting.assign(K, false);
  msg::RolloutStep step_msg;
  bool step_pending = false;  // step_msg holds a slot not yet sent
  for (int t = 0; t < T; ++t) {
    if (stop_) return result;
    if (req.training && SupersededBy(req)) {
      result.superseded = true;
      return result;
    }
    // A repeat does not kill or restart an actor again: its faults happened.
    if (req.attempt == 0) InjectDueFaults(req.base_episode, t);
    ReplaceWedgedActors(t);
    DrainLiveliness(nullptr);
    CaptureState(*venv_, rec);
    const auto published = Clock::now();
    const int outstanding = PublishObservations(req, t, rec, &x);
    const uint64_t oldest_version = CollectActions(req, t, outstanding, published, &x, &rec);
    if (req.training && HeldCommandSupersedes(req)) {  // while it waited
      result.superseded = true;
      return result;
    }
    // The previous slot's rollout step goes out only now: the learner decodes
    // it while this process steps, not while the actors compute (two cores).
    if (step_pending) {
      rollout_writer_->Write(opt_.envsim_id, step_msg);
      step_pending = false;
    }
    missed_this_episode += HoverLateAgents(req, t, x.waiting, &rec);
    if (Status s = StepEnvironments(req, &rec, &acc); !s.ok()) return s;
    result.oldest_policy_version = std::min(result.oldest_policy_version, oldest_version);
    EncodeRolloutStep(req, t, rec,
                      oldest_version == UINT64_MAX ? req.min_policy_version : oldest_version,
                      /*final=*/false, &step_msg);
    step_pending = true;
  }
  if (step_pending) rollout_writer_->Write(opt_.envsim_id, step_msg);
  // The bootstrap state, with the episodes' metrics.
  CaptureState(*venv_, rec);
  EncodeRolloutStep(req, T, rec, req.min_policy_version, /*final=*/true, &step_msg);
  for (int e = 0; e < E; ++e) {
    rollout::EpisodeRow row = acc[e].Finish();
    row.episode = req.base_episode + e;
    row.phase = PhaseName(req.phase);
    rollout::EncodeEpisode(row, missed_this_episode, step_msg.add_episodes());
    result.episodes.push_back(row);
  }
  if (req.training) rollout_writer_->Write(opt_.envsim_id, step_msg);
  return result;
}

void EnvSimNode::PublishFleetFrame(uint64_t iteration, int64_t episode, MobilityPhase phase,
                                   const StepResult& result) {
  // At most kMonitorInterval apart, and the episode's last slot always: a
  // live view needs no more, and a frame per slot (about 2000 a second)
  // cost envsim and the monitor a third of a training run's time.
  const auto now = Clock::now();
  const bool last_slot = result.slot + 1 == venv_->spec().episode_slots;
  if (!last_slot && now - last_frame_ < kMonitorInterval) return;
  if (monitor_writer_->Matched() == 0) return;  // nobody watches: build nothing
  last_frame_ = now;
  std::vector<ActorHealthView> actors(health_.size());
  for (size_t k = 0; k < health_.size(); ++k) {
    actors[k].present = present_[k];
    actors[k].policy_version = health_[k].policy_version;
    actors[k].missed_slots = health_[k].missed_slots;
    actors[k].round_trip_p50_us = Quantile(health_[k].round_trip_us, 0.5);
    actors[k].round_trip_p99_us = Quantile(health_[k].round_trip_us, 0.99);
  }
  msg::FleetFrame frame;
  EncodeFleetFrame(venv_->env(0), result,
                   FleetFrameHeader{opt_.envsim_id, iteration, episode, PhaseName(phase)}, actors,
                   &frame);
  monitor_writer_->Write(opt_.envsim_id, frame);
}

Status EnvSimNode::Evaluate() {
  const EvaluationOptions& ev = opt_.evaluate;
  StatusOr<MobilityPhase> phase = ParsePhase(ev.phase);
  if (!phase.ok()) return phase.status();
  StatusOr<RunFolder> folder = RunFolder::Open(ev.run_dir);
  if (!folder.ok()) return folder.status();
  if (Status s = folder->WriteConfig(SimConfigToYaml(opt_.sim) + "evaluation:\n  method: " +
                                     ev.method + "\n  episodes: " + std::to_string(ev.episodes) +
                                     "\n  phase: " + ev.phase + "\n  greedy: " +
                                     (ev.greedy ? "true" : "false") + "\n  seed: " +
                                     std::to_string(opt_.seed) + "\n");
      !s.ok())
    return s;
  const auto start = Clock::now();
  int64_t done = 0;
  for (uint64_t iteration = 0; done < ev.episodes && !stop_; ++iteration) {
    IterationRequest req;
    req.iteration = iteration;
    req.base_episode = done + static_cast<int64_t>(opt_.envsim_id) * venv_->size();
    req.phase = *phase;
    req.greedy = ev.greedy;
    trace_ = &*folder;
    StatusOr<IterationResult> it = RunIteration(req);
    trace_ = nullptr;
    if (!it.ok()) return it.status();
    if (stop_) break;  // a cut-off iteration is not recorded
    const uint64_t oldest = it->oldest_policy_version;
    for (rollout::EpisodeRow& row : it->episodes) {
      if (done >= ev.episodes) break;  // the last iteration may run past N
      row.method = ev.method;
      row.scenario = opt_.sim.scenario;
      row.seed = opt_.seed;
      row.policy_version = oldest == UINT64_MAX ? 0 : static_cast<int64_t>(oldest);
      row.wall_time_s = std::chrono::duration<double>(Clock::now() - start).count();
      if (Status s = folder->AppendEpisode(row); !s.ok()) return s;
      ++done;
      spdlog::info("evaluation: episode {}/{} coverage {:.3f} reward {:.1f} alive at the end {}",
                   done, ev.episodes, row.coverage, row.reward, row.alive_uavs_end);
    }
  }
  return Status::Ok();
}

std::optional<msg::Control> EnvSimNode::TakeCommand(std::chrono::milliseconds wait) {
  std::optional<dds::Sample> s =
      wait.count() == 0 ? control_reader_->TryTake() : control_reader_->Take(wait);
  if (!s) return std::nullopt;
  msg::Control c;
  if (!control_reader_->Decode(*s, &c)) return std::nullopt;
  return c;
}

std::optional<msg::Control> EnvSimNode::NextCommand(std::chrono::milliseconds wait) {
  if (!next_command_) return TakeCommand(wait);
  std::optional<msg::Control> held = std::move(next_command_);
  next_command_.reset();
  return held;
}

bool EnvSimNode::SupersededBy(const IterationRequest& req) {
  // A command of this learner start mid-iteration is the same command again
  // (the next iteration's comes after this one's rollout), which Run skips
  // as already run, or a repeat of this iteration: a newer one replaces it.
  // A shutdown, or another start's command, is kept.
  const bool replaceable =
      !next_command_ || (next_command_->learner_instance() == req.learner_instance &&
                         next_command_->command() != msg::Control::SHUTDOWN &&
                         !HeldCommandSupersedes(req));
  if (replaceable)
    if (std::optional<msg::Control> c = TakeCommand(std::chrono::milliseconds(0))) next_command_ = c;
  return HeldCommandSupersedes(req);
}

bool EnvSimNode::HeldCommandSupersedes(const IterationRequest& req) const {
  if (!next_command_) return false;
  return next_command_->learner_instance() != req.learner_instance ||
         IsRepeatForMe(*next_command_, req.learner_instance, req.iteration, req.attempt);
}

bool EnvSimNode::IsRepeatForMe(const msg::Control& c, uint64_t instance, uint64_t iteration,
                               uint32_t attempt) const {
  const auto& listed = c.repeat_envsims();
  return c.command() == msg::Control::RUN_ITERATION && c.learner_instance() == instance &&
         c.iteration() == iteration && c.attempt() > attempt &&
         std::find(listed.begin(), listed.end(), static_cast<uint32_t>(opt_.envsim_id)) !=
             listed.end();
}

Status EnvSimNode::Run() {
  if (opt_.evaluate.episodes > 0) return Evaluate();
  spdlog::info("envsim {}: {} environments, waiting for the learner", opt_.envsim_id,
               venv_->size());
  int64_t last_iteration = -1;
  uint32_t last_attempt = 0;  // of last_iteration's latest run here
  uint64_t last_instance = 0;
  while (!stop_) {
    std::optional<msg::Control> next = NextCommand(std::chrono::milliseconds(50));
    DrainLiveliness(nullptr);
    if (!next) continue;
    const msg::Control& c = *next;
    if (c.command() == msg::Control::SHUTDOWN) {
      spdlog::info("envsim {}: shutdown by the learner", opt_.envsim_id);
      break;
    }
    // Content first: a bad command is counted, and does not reset the
    // iteration bookkeeping below.
    StatusOr<MobilityPhase> phase = ParsePhase(c.phase());
    if (!phase.ok()) {
      control_reader_->DropBadContent("unknown phase");
      continue;
    }
    if (c.learner_instance() != last_instance) {  // a (re)started learner
      last_instance = c.learner_instance();
      last_iteration = -1;
    }
    // Already ran (the same command again), unless the learner asks this
    // envsim to repeat it. An envsim that has not run it yet runs a repeat
    // meant for another, as the iteration's command.
    const bool repeat = last_iteration >= 0 &&
                        IsRepeatForMe(c, last_instance, static_cast<uint64_t>(last_iteration),
                                      last_attempt);
    if (static_cast<int64_t>(c.iteration()) <= last_iteration && !repeat) continue;
    if (repeat)
      spdlog::warn("envsim {}: the learner asks for iteration {} again (attempt {}): it lost part "
                   "of this envsim's rollout",
                   opt_.envsim_id, c.iteration(), c.attempt());
    const auto t_start = Clock::now();
    const uint64_t missed_before = counters_.missed_actions;
    IterationRequest req;
    req.iteration = c.iteration();
    req.min_policy_version = c.policy_version();
    // This envsim's environments run the iteration's episodes from here on.
    req.base_episode = static_cast<int64_t>(c.first_episode()) +
                       static_cast<int64_t>(opt_.envsim_id) * venv_->size();
    req.phase = *phase;
    req.greedy = c.greedy();
    req.learner_instance = c.learner_instance();
    req.attempt = c.attempt();
    req.training = true;
    StatusOr<IterationResult> it = RunIteration(req);
    if (!it.ok()) return it.status();
    if (it->superseded && next_command_ &&
        next_command_->learner_instance() == c.learner_instance()) {
      spdlog::warn("envsim {}: iteration {} cut off: the learner asks for it again", opt_.envsim_id,
                   c.iteration());
      continue;  // the repeat runs next
    }
    if (it->superseded) {
      spdlog::warn("envsim {}: iteration {} of learner start {:x} cut off: start {:x} commands "
                   "now (the actors follow its weights)",
                   opt_.envsim_id, c.iteration(), c.learner_instance(),
                   next_command_ ? next_command_->learner_instance() : 0);
      continue;  // its rollout is not this learner's; the new command runs next
    }
    spdlog::info("envsim {}: iteration {} done in {:.2f} s ({} missed actions)", opt_.envsim_id,
                 c.iteration(), std::chrono::duration<double>(Clock::now() - t_start).count(),
                 counters_.missed_actions - missed_before);
    last_iteration = static_cast<int64_t>(c.iteration());
    last_attempt = c.attempt();
  }
  return Status::Ok();
}

}  // namespace tag::envsim
