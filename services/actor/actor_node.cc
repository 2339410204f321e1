#include "services/actor/actor_node.h"

#include <spdlog/spdlog.h>

#include <fstream>
#include <random>
#include <thread>

#include "common/action_choice.h"
#include "common/agent_interface.h"
#include "common/dds/topics.h"
#include "common/quantile.h"
#include "common/wire_checks.h"
#include "messages.pb.h"

namespace tag::actor {

using Clock = std::chrono::steady_clock;

namespace {
// Marks a handler as running (steady_clock ticks of its start; 0: none).
class BusyMark {
 public:
  explicit BusyMark(std::atomic<int64_t>* since) : since_(since) {
    since_->store(Clock::now().time_since_epoch().count());
  }
  ~BusyMark() { since_->store(0); }

 private:
  std::atomic<int64_t>* since_;
};
}  // namespace

double ActorCounters::AnswerQuantileUs(double q) const { return Quantile(answer_us, q); }

Status ActorNode::Configure(const ActorOptions& opt, dds::DdsContext* dds) {
  opt_ = opt;
  if (opt.agent < 0 || opt.agent >= opt.num_agents)
    return Status::Error("agent " + std::to_string(opt.agent) + " is outside [0, " +
                         std::to_string(opt.num_agents) + ")");
  StatusOr<PolicyArch> arch = PolicyArch::OfKind(
      opt.policy_arch, ObservationLayout::Size(opt.num_agents), kNumActions);
  if (!arch.ok()) return arch.status();
  arch_ = *arch;
  if (!opt.policy_file.empty()) {
    // Deployment without a learner: refused as bad weights on the wire are.
    std::ifstream in(opt.policy_file, std::ios::binary);
    if (!in) return Status::Error("cannot read policy file '" + opt.policy_file + "'");
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    StatusOr<PolicyWeights> w = DecodePolicyBlob(bytes, arch_);
    if (!w.ok()) return Status::Error("policy file '" + opt.policy_file + "': " + w.status().message());
    policy_ = ActorPolicy(std::move(*w));
    spdlog::info("actor {}: runs policy version {} from {}", opt.agent, policy_.version(),
                 opt.policy_file);
  }
  // The writer first: the readers' handlers answer on it from the moment
  // they exist.
  action_writer_ = dds->Writer(topics::Actions());
  alive_writer_ = dds->Writer(topics::ActorAlive(opt.agent));
  if (!action_writer_ || !alive_writer_)
    return Status::Error("cannot create the actor's action and liveliness writers");
  alive_writer_->AssertLiveliness();  // envsim knows the UAV's actor from now on
  last_assert_ = Clock::now().time_since_epoch().count();
  policy_reader_ = dds->Reader(topics::Policy(),
                               [this](dds::EnvelopeReader& r, dds::Sample s) {
                                 std::lock_guard<std::mutex> lk(mu_);
                                 BusyMark busy(&handler_busy_since_);
                                 HandlePolicy(r, s);
                               });
  obs_reader_ = dds->Reader(topics::Observations(opt.agent),
                            [this](dds::EnvelopeReader& r, dds::Sample s) {
                              std::lock_guard<std::mutex> lk(mu_);
                              BusyMark busy(&handler_busy_since_);
                              HandleObservation(r, s);
                            });
  if (!obs_reader_ || !policy_reader_)
    return Status::Error("cannot create the actor's DDS readers");
  return Status::Ok();
}


ActorCounters ActorNode::counters() const {
  std::lock_guard<std::mutex> lk(mu_);
  ActorCounters c = counters_;
  c.max_liveliness_gap_ms =
      std::chrono::duration<double, std::milli>(Clock::duration(max_gap_ticks_.load())).count();
  return c;
}


uint64_t ActorNode::policy_version() const {
  std::lock_guard<std::mutex> lk(mu_);
  return policy_.empty() ? 0 : policy_.version();
}

void ActorNode::HandlePolicy(dds::EnvelopeReader& reader, const dds::Sample& s) {
  msg::Policy p;
  if (!reader.Decode(s, &p)) return;
  const uint64_t running = policy_.empty() ? 0 : policy_.version();
  StatusOr<PolicyWeights> w = DecodePolicyBlob(p.blob(), arch_);
  if (!w.ok()) {
    ++counters_.policies_refused;
    spdlog::warn("actor {}: refused policy version {}: {} (keeping version {})", opt_.agent,
                 p.version(), w.status().message(), running);
    return;
  }
  // A new learner start (resumed, or a standby that took over) may publish
  // an older version than this actor runs: its weights are the run's now.
  const bool new_learner = p.learner_instance() != 0 && p.learner_instance() != learner_instance_;
  if (!policy_.empty() && w->version <= running && !new_learner) {
    if (w->version < running) {
      ++counters_.policies_refused;
      spdlog::warn("actor {}: refused policy version {}: older than version {} it runs",
                   opt_.agent, w->version, running);
    }
    return;
  }
  if (new_learner && !policy_.empty() && w->version < running)
    spdlog::info("actor {}: a new learner start: version {} replaces version {}", opt_.agent,
                 w->version, running);
  if (p.learner_instance() != 0) learner_instance_ = p.learner_instance();
  policy_ = ActorPolicy(std::move(*w));
  // QMIX weights come with an exploration epsilon; NaN or out of [0, 1]: none.
  const double eps = p.exploration_epsilon();
  epsilon_ = (eps > 0.0 && eps <= 1.0) ? eps : 0.0;
  ++counters_.policies_adopted;
  spdlog::info("actor {}: runs policy version {}{}", opt_.agent, policy_.version(),
               epsilon_ > 0 ? fmt::format(" (epsilon-greedy, epsilon {:.3f})", epsilon_) : "");
  // Observations held back for these weights are answerable now.
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (Answerable(it->second)) {
      Answer(it->second, Clock::now());
      it = pending_.erase(it);
    } else {
      ++it;
    }
  }
}

bool ActorNode::Answerable(const msg::Observations& o) const {
  return !policy_.empty() && policy_.version() >= o.min_policy_version() &&
         (o.learner_instance() == 0 || o.learner_instance() == learner_instance_);
}

void ActorNode::HandleObservation(dds::EnvelopeReader& reader, const dds::Sample& s) {
  if (opt_.deaf_after_answers >= 0 &&
      counters_.answered >= static_cast<uint64_t>(opt_.deaf_after_answers))
    return;  // injected: as if the port no longer delivered
  msg::Observations o;
  if (!reader.Decode(s, &o)) return;
  // This agent's own topic: any other key or agent is a bad message.
  if (Status ok = wire::CheckObservations(o, s.key, opt_.agent, arch_.obs_dim()); !ok.ok()) {
    ++counters_.bad_observations;
    reader.DropBadContent(ok.message());
    return;
  }
  if (!Answerable(o)) {
    pending_[o.envsim_id()] = std::move(o);  // answered once the weights arrive
    return;
  }
  if (!stalled_ && opt_.stall_after_answers >= 0 &&
      counters_.answered == static_cast<uint64_t>(opt_.stall_after_answers)) {
    stalled_ = true;  // injected: the answer path hangs, the process lives on
    spdlog::warn("actor {}: stalling this answer 2 s (--stall-after)", opt_.agent);
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
  Answer(o, s.received);
}

void ActorNode::Answer(const msg::Observations& obs, Clock::time_point received) {
  const int e_count = static_cast<int>(obs.num_envs());
  const int n_actions = policy_.num_actions();
  log_probs_.resize(static_cast<size_t>(e_count) * n_actions);
  policy_.LogProbsBatch(obs.obs().data(), e_count, log_probs_.data());
  msg::Actions out;
  out.set_envsim_id(obs.envsim_id());
  out.set_iteration(obs.iteration());
  out.set_slot(obs.slot());
  out.set_agent(opt_.agent);
  out.set_policy_version(policy_.version());
  // The in-process trainer and `envsim run --policy` choose by the same rule
  // (common/action_choice.h): a synchronous run is the algorithm's, bit for bit.
  const ChoiceMode mode = ChoiceModeFor(obs.greedy(), epsilon_);
  for (int e = 0; e < e_count; ++e) {
    ActionChoice c{kHoverAction, 0.0f};
    if (obs.alive(e))
      c = ChooseAction(policy_, &log_probs_[static_cast<size_t>(e) * n_actions], mode, epsilon_,
                       {opt_.seed, obs.first_episode() + e, obs.slot(),
                        static_cast<uint32_t>(opt_.agent)});
    out.add_actions(c.action);
    out.add_log_probs(c.log_prob);
  }
  action_writer_->Write(opt_.agent, out);
  ++counters_.answered;
  if (counters_.answer_us.size() < kMaxLatencySamples)
    counters_.answer_us.push_back(
        std::chrono::duration<float, std::micro>(Clock::now() - received).count());
}


void ActorNode::Tick() {
  // The readers' handlers do the work; this keeps the UAV's liveliness
  // asserted on its alive topic, every kAssertEvery.  A handler stuck for
  // kHungAfter stops the assertions: a hung answer path is a node failure,
  // as a dead process is.
  // Ten assertions a 0.5 s lease: at 20 % loss on every link, with five,
  // all of a lease's were lost about once in 32 episodes (a live UAV failed).
  constexpr auto kAssertEvery = std::chrono::milliseconds(50);
  constexpr auto kHungAfter = std::chrono::milliseconds(200);
  const auto now = Clock::now();
  if (now < next_assert_) return;
  const int64_t busy = handler_busy_since_.load();
  const bool hung = busy != 0 && now - Clock::time_point(Clock::duration(busy)) > kHungAfter;
  if (hung && !hung_logged_)
    spdlog::error("actor {}: answering has been stuck for over {} ms; no longer asserting "
                  "liveliness",
                  opt_.agent, kHungAfter.count());
  hung_logged_ = hung;
  // Under CPU starvation this loop runs late; the gap since the last
  // assertion is how close the actor came to its lease.
  const auto last = Clock::time_point(Clock::duration(last_assert_));
  max_gap_ticks_.store(std::max<int64_t>(max_gap_ticks_.load(), (now - last).count()));
  if (!hung) {
    alive_writer_->AssertLiveliness();
    last_assert_ = now.time_since_epoch().count();
  }
  next_assert_ = now + kAssertEvery;
}

}  // namespace tag::actor
