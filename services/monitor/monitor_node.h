// MonitorNode: the live view as a DDS service.  A participant that only
// reads (its DDS Security role grants no writer): envsim 0's fleet frames
// (tag/v1/env/monitor) and the learner's progress (tag/v1/learner/progress),
// served over the Foxglove WebSocket protocol and as a page of its own
// (FoxgloveServer).  Frames are forwarded at most `max_rate_hz` times a
// second (5 by default): a page needs no more, and the rest are dropped here (counted),
// never queued.  Frozen past its participant's lease (SIGSTOP, starved), it
// rejoins DDS as a new participant instead of exiting as the other services
// do: the others have dropped the old one, and Fast DDS 2.9 may not mend
// that (envsim's frames stopped reaching a monitor paused 1.5 s while the
// learner's still came); its pages stay connected.
#ifndef SERVICES_MONITOR_MONITOR_NODE_H_
#define SERVICES_MONITOR_MONITOR_NODE_H_

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <string>

#include "common/dds/dds.h"
#include "common/status.h"
#include "services/monitor/foxglove_server.h"

namespace tag::monitor {

struct MonitorOptions {
  int domain = 0;
  std::string profile_file;
  ServerOptions server;
  double max_rate_hz = 5;  // a live view needs no more; a page's drawing costs the run's cores
};

struct MonitorCounters {
  std::atomic<uint64_t> frames_received{0}, frames_forwarded{0}, frames_rate_limited{0},
      progress_forwarded{0}, dds_rejoins{0};
};

class MonitorNode {
 public:
  Status Configure(const MonitorOptions& opt);
  // Serves until Stop().
  void Run();
  void Stop() { stop_ = true; }
  uint16_t port() const { return server_->port(); }
  const MonitorCounters& counters() const { return counters_; }
  // Over every participant this process had (its rejoins), per topic.
  std::vector<std::string> DropReport() const;
  void AddDropsTo(RunSummary* summary) const;
  const ServerCounters& server_counters() const { return server_->counters(); }

 private:
  void OnFrame(dds::EnvelopeReader& reader, const dds::Sample& sample);
  void OnProgress(dds::EnvelopeReader& reader, const dds::Sample& sample);
  // A participant, its two readers and its freeze watch.
  Status JoinDds();
  // After a freeze: the drops so far kept, the old participant deleted, a new one made.
  void RejoinDds();
  std::map<std::string, dds::DdsContext::TopicDrops> AllDrops() const;

  MonitorOptions opt_;
  std::unique_ptr<FoxgloveServer> server_;
  uint32_t fleet_ = 0, users_ = 0, metrics_ = 0, health_ = 0, learner_ = 0;
  std::unique_ptr<dds::DdsContext> dds_;
  std::unique_ptr<dds::EnvelopeReader> frame_reader_, progress_reader_;
  std::map<std::string, dds::DdsContext::TopicDrops> earlier_drops_;  // of the participants before
  std::atomic<bool> rejoin_{false};  // set by the freeze watch, done by Run
  std::chrono::steady_clock::time_point last_forward_{};
  std::atomic<bool> stop_{false};
  MonitorCounters counters_;
};

}  // namespace tag::monitor

#endif  // SERVICES_MONITOR_MONITOR_NODE_H_
