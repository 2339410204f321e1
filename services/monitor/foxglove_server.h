// FoxgloveServer: a WebSocket server speaking the Foxglove WebSocket protocol
// (subprotocol foxglove.websocket.v1, JSON-encoded channels), so Foxglove and
// the monitor's own page connect to it as to ROS's foxglove_bridge, plus the
// page's static files over plain HTTP on the same port.  No DDS here: the
// monitor's main feeds it.
//
//   FoxgloveServer server(opts);
//   uint32_t fleet = server.AddChannel({"/fleet", "tag.Fleet", schema_json});
//   server.Start();                      // binds, serves on its own thread
//   server.Publish(fleet, json_text);    // any thread; sent to subscribers
//
// Per client: serverInfo and advertise on connect; subscribe/unsubscribe;
// message data frames (opcode 0x01, subscription id, receive time in ns,
// payload).  A client is sent at most one pending frame per channel: a newer
// one replaces an unsent older one, so a slow page costs memory and time of
// nobody else.  A malformed, binary or oversized client message closes that
// client only (after a status message saying why).
#ifndef SERVICES_MONITOR_FOXGLOVE_SERVER_H_
#define SERVICES_MONITOR_FOXGLOVE_SERVER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"

namespace tag::monitor {

inline constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";

struct ChannelInfo {
  std::string topic;        // e.g. "/fleet"
  std::string schema_name;  // e.g. "tag.Fleet"
  std::string schema;       // a JSON Schema (schemaEncoding "jsonschema")
};

struct ServerOptions {
  std::string bind = "127.0.0.1";  // loopback unless asked otherwise
  uint16_t port = 8765;            // 0: any free port (see port())
  std::string name = "tag-monitor";
  std::string web_dir;             // index.html, monitor.js, monitor.css; empty: no page
  size_t max_client_message_bytes = 64 * 1024;
  std::map<std::string, std::string> metadata;  // serverInfo's metadata
  // POST /fault/<kill|restart>/<agent> from the page's own origin calls this
  // (the launcher then acts); unset: every such request is refused (403).
  std::function<void(const std::string& action, int agent)> on_fault;
};

// Counters for tests and the exit log.
struct ServerCounters {
  std::atomic<uint64_t> clients_accepted{0}, clients_closed_bad_input{0}, frames_sent{0},
      frames_superseded{0}, http_requests{0};
};

class FoxgloveServer {
 public:
  explicit FoxgloveServer(ServerOptions opts);
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  // Before Start(): a channel, advertised to every client; returns its id.
  uint32_t AddChannel(ChannelInfo info);
  // Binds and starts serving on a thread of its own.
  Status Start();
  void Stop();
  uint16_t port() const { return bound_port_; }
  // Thread-safe.  The latest message of each channel is also kept and sent
  // to a client as soon as it subscribes.
  void Publish(uint32_t channel, std::string json_payload);
  const ServerCounters& counters() const { return counters_; }

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
  uint16_t bound_port_ = 0;
  ServerCounters counters_;
};

// The advertise message's channel list and serverInfo, as the server sends
// them (exposed for tests).
std::string ServerInfoJson(const ServerOptions& opts, const std::string& session_id);
std::string AdvertiseJson(const std::vector<ChannelInfo>& channels);
// A message data frame: 0x01, subscription id, timestamp (ns), payload.
std::string MessageDataFrame(uint32_t subscription_id, uint64_t timestamp_ns,
                             const std::string& payload);

}  // namespace tag::monitor

#endif  // SERVICES_MONITOR_FOXGLOVE_SERVER_H_
