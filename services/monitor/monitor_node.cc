#include "services/monitor/monitor_node.h"

#include <spdlog/spdlog.h>

#include <thread>

#include "common/dds/topics.h"
#include "common/run_summary.h"
#include "common/wire_checks.h"
#include "messages.pb.h"
#include "services/monitor/fleet_json.h"

namespace tag::monitor {

Status MonitorNode::Configure(const MonitorOptions& opt) {
  opt_ = opt;
  if (!(opt.max_rate_hz > 0)) return Status::Error("max_rate_hz must be positive");
  server_ = std::make_unique<FoxgloveServer>(opt.server);
  const std::vector<ChannelInfo> channels = MonitorChannels();
  fleet_ = server_->AddChannel(channels[0]);
  users_ = server_->AddChannel(channels[1]);
  metrics_ = server_->AddChannel(channels[2]);
  health_ = server_->AddChannel(channels[3]);
  learner_ = server_->AddChannel(channels[4]);
  if (Status s = server_->Start(); !s.ok()) return s;
  return JoinDds();
}

Status MonitorNode::JoinDds() {
  dds_ = std::make_unique<dds::DdsContext>();
  if (Status s = dds_->Init(opt_.domain, opt_.profile_file, "tag-monitor"); !s.ok()) return s;
  frame_reader_ = dds_->Reader(topics::Monitor(),
                               [this](dds::EnvelopeReader& r, dds::Sample s) { OnFrame(r, s); });
  progress_reader_ =
      dds_->Reader(topics::Progress(),
                   [this](dds::EnvelopeReader& r, dds::Sample s) { OnProgress(r, s); });
  if (!frame_reader_ || !progress_reader_)
    return Status::Error("cannot create the monitor's DDS readers");
  // The watch thread only flags it: the context it runs in is what Run replaces.
  dds_->WatchForFreezes([this] { rejoin_ = true; }, "it rejoins as a new participant");
  return Status::Ok();
}

void MonitorNode::RejoinDds() {
  earlier_drops_ = AllDrops();
  frame_reader_.reset();
  progress_reader_.reset();
  dds_.reset();
  if (Status s = JoinDds(); !s.ok()) {
    spdlog::error("monitor: cannot rejoin DDS ({}); trying again in 1 s", s.message());
    std::this_thread::sleep_for(std::chrono::seconds(1));
    rejoin_ = true;
    return;
  }
  ++counters_.dds_rejoins;
  spdlog::info("monitor: rejoined DDS as a new participant (rejoin {})",
               counters_.dds_rejoins.load());
}

std::map<std::string, dds::DdsContext::TopicDrops> MonitorNode::AllDrops() const {
  std::map<std::string, dds::DdsContext::TopicDrops> all = earlier_drops_;
  if (dds_)
    for (const auto& [topic, d] : dds_->DropCounts()) all[topic] += d;
  return all;
}

std::vector<std::string> MonitorNode::DropReport() const {
  std::vector<std::string> lines;
  for (const auto& [topic, d] : AllDrops()) lines.push_back(dds::DdsContext::DropLine(topic, d));
  return lines;
}

void MonitorNode::AddDropsTo(RunSummary* summary) const {
  dds::DdsContext::AddDropsTo(AllDrops(), summary);
}

void MonitorNode::OnFrame(dds::EnvelopeReader& reader, const dds::Sample& sample) {
  msg::FleetFrame f;
  if (!reader.Decode(sample, &f)) return;
  if (Status ok = wire::CheckFleetFrame(f); !ok.ok()) {
    reader.DropBadContent(ok.message());
    return;
  }
  ++counters_.frames_received;
  // The last slot of an episode always goes out (its metrics end the curve).
  const bool last_slot = f.slot() + 1 == f.episode_slots();
  const auto now = std::chrono::steady_clock::now();
  if (!last_slot && now - last_forward_ < std::chrono::duration<double>(1.0 / opt_.max_rate_hz)) {
    ++counters_.frames_rate_limited;
    return;
  }
  last_forward_ = now;
  server_->Publish(fleet_, FleetJson(f));
  server_->Publish(users_, UsersJson(f));
  server_->Publish(metrics_, MetricsJson(f));
  server_->Publish(health_, HealthJson(f));
  ++counters_.frames_forwarded;
}

void MonitorNode::OnProgress(dds::EnvelopeReader& reader, const dds::Sample& sample) {
  msg::LearnerProgress p;
  if (!reader.Decode(sample, &p)) return;
  server_->Publish(learner_, LearnerJson(p));
  ++counters_.progress_forwarded;
}

void MonitorNode::Run() {
  while (!stop_) {
    if (rejoin_.exchange(false)) RejoinDds();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  server_->Stop();
}

}  // namespace tag::monitor
