// MonitorNode: the live view as a DDS service.  A participant that only
// reads (its DDS Security role grants no writer): envsim 0's fleet frames
// (tag/v1/env/monitor) and the learner's progress (tag/v1/learner/progress),
// served over the Foxglove WebSocket protocol and as a page of its own
// (FoxgloveServer).  Frames are forwarded at most `max_rate_hz` times a
// second (5 by default): a page needs no more, and the rest are dropped here (counted),
// never queued.
#ifndef SERVICES_MONITOR_MONITOR_NODE_H_
#define SERVICES_MONITOR_MONITOR_NODE_H_

#include <atomic>
#include <chrono>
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
      progress_forwarded{0};
};

class MonitorNode {
 public:
  Status Configure(const MonitorOptions& opt);
  // Serves until Stop().
  void Run();
  void Stop() { stop_ = true; }
  uint16_t port() const { return server_->port(); }
  const MonitorCounters& counters() const { return counters_; }
  std::vector<std::string> DropReport() const { return dds_.DropReport(); }
  void AddDropsTo(RunSummary* summary) const { dds_.AddDropsTo(summary); }
  const ServerCounters& server_counters() const { return server_->counters(); }

 private:
  void OnFrame(dds::EnvelopeReader& reader, const dds::Sample& sample);
  void OnProgress(dds::EnvelopeReader& reader, const dds::Sample& sample);

  MonitorOptions opt_;
  std::unique_ptr<FoxgloveServer> server_;
  uint32_t fleet_ = 0, users_ = 0, metrics_ = 0, health_ = 0, learner_ = 0;
  dds::DdsContext dds_;
  std::unique_ptr<dds::EnvelopeReader> frame_reader_, progress_reader_;
  std::chrono::steady_clock::time_point last_forward_{};
  std::atomic<bool> stop_{false};
  MonitorCounters counters_;
};

}  // namespace tag::monitor

#endif  // SERVICES_MONITOR_MONITOR_NODE_H_
