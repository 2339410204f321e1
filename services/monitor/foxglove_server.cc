#include "services/monitor/foxglove_server.h"

#include <spdlog/spdlog.h>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <deque>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace tag::monitor {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using json = nlohmann::json;

std::string ServerInfoJson(const ServerOptions& opts, const std::string& session_id) {
  json j = {{"op", "serverInfo"},
            {"name", opts.name},
            {"capabilities", json::array()},
            {"supportedEncodings", json::array()},
            {"metadata", opts.metadata},
            {"sessionId", session_id}};
  return j.dump();
}

std::string AdvertiseJson(const std::vector<ChannelInfo>& channels) {
  json list = json::array();
  for (size_t i = 0; i < channels.size(); ++i)
    list.push_back({{"id", i + 1},
                    {"topic", channels[i].topic},
                    {"encoding", "json"},
                    {"schemaName", channels[i].schema_name},
                    {"schema", channels[i].schema},
                    {"schemaEncoding", "jsonschema"}});
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string MessageDataFrame(uint32_t subscription_id, uint64_t timestamp_ns,
                             const std::string& payload) {
  std::string f(13 + payload.size(), '\0');
  f[0] = 0x01;
  for (int i = 0; i < 4; ++i) f[1 + i] = static_cast<char>((subscription_id >> (8 * i)) & 0xff);
  for (int i = 0; i < 8; ++i) f[5 + i] = static_cast<char>((timestamp_ns >> (8 * i)) & 0xff);
  std::copy(payload.begin(), payload.end(), f.begin() + 13);
  return f;
}

namespace {

uint64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string StatusJson(int level, const std::string& message) {
  return json{{"op", "status"}, {"level", level}, {"message", message}}.dump();
}

// The subprotocol header is a comma-separated list.
bool OffersFoxglove(const std::string& h) {
  std::stringstream in(h);
  std::string item;
  while (std::getline(in, item, ',')) {
    const size_t a = item.find_first_not_of(" \t"), b = item.find_last_not_of(" \t");
    if (a != std::string::npos && item.substr(a, b - a + 1) == kFoxgloveSubprotocol) return true;
  }
  return false;
}

bool IsUnsigned(const json& j) { return j.is_number_unsigned() || (j.is_number_integer() && j.get<int64_t>() >= 0); }

}  // namespace

class WsSession;

class FoxgloveServer::Impl {
 public:
  Impl(ServerOptions o, ServerCounters* c) : opts(std::move(o)), counters(c), acceptor(ioc) {}
  void DoAccept();
  void Broadcast(uint32_t channel, const std::shared_ptr<const std::string>& payload, uint64_t ts);

  ServerOptions opts;
  ServerCounters* counters;
  asio::io_context ioc;
  tcp::acceptor acceptor;
  std::thread thread;
  std::vector<ChannelInfo> channels;
  std::string session_id;
  // The io thread's own state (only touched there).
  std::map<uint32_t, std::pair<std::shared_ptr<const std::string>, uint64_t>> latest;
  std::set<std::shared_ptr<WsSession>> sessions;
};

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, FoxgloveServer::Impl* srv) : ws_(std::move(socket)), srv_(srv) {}

  void Run(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::sec_websocket_protocol, kFoxgloveSubprotocol);
      res.set(http::field::server, "tag-monitor");
    }));
    ws_.read_message_max(srv_->opts.max_client_message_bytes);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) { self->OnAccept(ec); });
  }

  // A channel's new message for this client's subscriptions to it.
  void SendData(uint32_t channel, const std::shared_ptr<const std::string>& payload, uint64_t ts) {
    for (const auto& [sub_id, ch] : subs_)
      if (ch == channel) Enqueue(Outgoing{false, channel, sub_id, payload, ts});
  }

  void Close() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  struct Outgoing {
    bool text = false;
    uint32_t channel = 0, subscription = 0;  // data frames
    std::shared_ptr<const std::string> payload;
    uint64_t timestamp_ns = 0;
  };

  void OnAccept(beast::error_code ec) {
    if (ec) return;
    srv_->sessions.insert(shared_from_this());
    ++srv_->counters->clients_accepted;
    SendText(ServerInfoJson(srv_->opts, srv_->session_id));
    SendText(AdvertiseJson(srv_->channels));
    DoRead();
  }

  void DoRead() {
    ws_.async_read(buf_, [self = shared_from_this()](beast::error_code ec, size_t) {
      self->OnRead(ec);
    });
  }

  void OnRead(beast::error_code ec) {
    if (ec == websocket::error::message_too_big) {
      // Beast has already failed the connection (close code 1009).
      ++srv_->counters->clients_closed_bad_input;
      spdlog::warn("monitor: closed a client that sent a message over {} bytes",
                   srv_->opts.max_client_message_bytes);
      Forget();
      return;
    }
    if (ec) {
      Forget();
      return;
    }
    if (!ws_.got_text()) {
      CloseBad("binary client messages are not accepted (this server has no clientPublish)");
      return;
    }
    const std::string text = beast::buffers_to_string(buf_.data());
    buf_.consume(buf_.size());
    Handle(text);
    if (!closing_) DoRead();
  }

  void Handle(const std::string& text) {
    const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      CloseBad("not a JSON object with a string \"op\"");
      return;
    }
    const std::string op = j["op"];
    if (op == "subscribe") {
      if (!j.contains("subscriptions") || !j["subscriptions"].is_array()) {
        CloseBad("subscribe needs \"subscriptions\": [{\"id\": n, \"channelId\": n}, ...]");
        return;
      }
      for (const json& s : j["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
            !IsUnsigned(s["id"]) || !IsUnsigned(s["channelId"])) {
          CloseBad("each subscription must be {\"id\": n, \"channelId\": n} with n >= 0");
          return;
        }
        const uint64_t id = s["id"].get<uint64_t>(), ch = s["channelId"].get<uint64_t>();
        if (ch < 1 || ch > srv_->channels.size()) {
          SendText(StatusJson(2, "subscribe: no channel " + std::to_string(ch)));
          continue;
        }
        if (id > UINT32_MAX || subs_.count(static_cast<uint32_t>(id))) {
          SendText(StatusJson(2, "subscribe: subscription id " + std::to_string(id) +
                                     " is in use or out of range"));
          continue;
        }
        subs_[static_cast<uint32_t>(id)] = static_cast<uint32_t>(ch);
        auto it = srv_->latest.find(static_cast<uint32_t>(ch));
        if (it != srv_->latest.end())
          Enqueue(Outgoing{false, static_cast<uint32_t>(ch), static_cast<uint32_t>(id),
                           it->second.first, it->second.second});
      }
      return;
    }
    if (op == "unsubscribe") {
      if (!j.contains("subscriptionIds") || !j["subscriptionIds"].is_array()) {
        CloseBad("unsubscribe needs \"subscriptionIds\": [n, ...]");
        return;
      }
      for (const json& id : j["subscriptionIds"]) {
        if (!IsUnsigned(id)) {
          CloseBad("subscription ids are numbers >= 0");
          return;
        }
        const uint64_t v = id.get<uint64_t>();
        if (v <= UINT32_MAX) subs_.erase(static_cast<uint32_t>(v));
      }
      return;
    }
    SendText(StatusJson(1, "unsupported op '" + op + "' (capabilities: none)"));
  }

  void SendText(std::string text) {
    Enqueue(Outgoing{true, 0, 0, std::make_shared<const std::string>(std::move(text)), 0});
  }

  void Enqueue(Outgoing o) {
    if (closing_) return;
    if (!o.text) {
      // At most one pending frame per subscription: replace an unsent one
      // (the front is being written while writing_).
      for (size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i)
        if (!queue_[i].text && queue_[i].subscription == o.subscription) {
          queue_[i] = std::move(o);
          ++srv_->counters->frames_superseded;
          return;
        }
    }
    queue_.push_back(std::move(o));
    if (!writing_) DoWrite();
  }

  void DoWrite() {
    if (queue_.empty()) {
      if (closing_) DoClose();
      return;
    }
    writing_ = true;
    Outgoing& o = queue_.front();
    ws_.text(o.text);
    if (o.text) {
      current_ = *o.payload;
    } else {
      current_ = MessageDataFrame(o.subscription, o.timestamp_ns, *o.payload);
    }
    ws_.async_write(asio::buffer(current_),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      self->OnWrite(ec);
                    });
  }

  void OnWrite(beast::error_code ec) {
    writing_ = false;
    if (ec) {
      Forget();
      return;
    }
    if (!queue_.front().text) ++srv_->counters->frames_sent;
    queue_.pop_front();
    DoWrite();
  }

  // Tells the client why, then closes with 1008 (policy violation).
  void CloseBad(const std::string& why) {
    ++srv_->counters->clients_closed_bad_input;
    spdlog::warn("monitor: closing a client: {}", why);
    SendText(StatusJson(2, why + "; closing this connection"));
    // Drop pending data frames: only the status goes out before the close.
    std::deque<Outgoing> keep;
    for (size_t i = 0; i < queue_.size(); ++i)
      if ((writing_ && i == 0) || queue_[i].text) keep.push_back(std::move(queue_[i]));
    queue_.swap(keep);
    closing_ = true;
    if (!writing_) DoWrite();
  }

  void DoClose() {
    ws_.async_close(websocket::close_code::policy_error,
                    [self = shared_from_this()](beast::error_code) { self->Forget(); });
  }

  void Forget() { srv_->sessions.erase(shared_from_this()); }

  websocket::stream<beast::tcp_stream> ws_;
  FoxgloveServer::Impl* srv_;
  beast::flat_buffer buf_;
  std::deque<Outgoing> queue_;
  std::string current_;  // the frame being written (lives until the write ends)
  bool writing_ = false, closing_ = false;
  std::map<uint32_t, uint32_t> subs_;  // subscription id -> channel id
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, FoxgloveServer::Impl* srv)
      : stream_(std::move(socket)), srv_(srv) {}
  void Run() { DoRead(); }

 private:
  void DoRead() {
    req_ = {};
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buf_, req_,
                     [self = shared_from_this()](beast::error_code ec, size_t) { self->OnRead(ec); });
  }

  void OnRead(beast::error_code ec) {
    if (ec) {  // end of stream, a timeout, or a request over the parser's limits
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    ++srv_->counters->http_requests;
    if (websocket::is_upgrade(req_)) {
      if (!OffersFoxglove(std::string(req_[http::field::sec_websocket_protocol]))) {
        Respond(http::status::bad_request, "text/plain",
                std::string("this server speaks the WebSocket subprotocol ") +
                    kFoxgloveSubprotocol + " only; ask for it\n");
        return;
      }
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), srv_)->Run(std::move(req_));
      return;
    }
    const std::string target(req_.target());
    if (req_.method() == http::verb::post && target.rfind("/fault/", 0) == 0) {
      HandleFault(target);
      return;
    }
    if (req_.method() != http::verb::get) {
      Respond(http::status::method_not_allowed, "text/plain", "GET only\n");
      return;
    }
    static const std::map<std::string, std::pair<std::string, std::string>> kFiles = {
        {"/", {"index.html", "text/html; charset=utf-8"}},
        {"/index.html", {"index.html", "text/html; charset=utf-8"}},
        {"/monitor.js", {"monitor.js", "text/javascript; charset=utf-8"}},
        {"/monitor.css", {"monitor.css", "text/css; charset=utf-8"}}};
    auto it = kFiles.find(target);
    if (it == kFiles.end() || srv_->opts.web_dir.empty()) {
      Respond(http::status::not_found, "text/plain", "no such page: " + target + "\n");
      return;
    }
    std::ifstream f(srv_->opts.web_dir + "/" + it->second.first, std::ios::binary);
    if (!f) {
      Respond(http::status::not_found, "text/plain",
              "the page's file " + it->second.first + " is missing from " + srv_->opts.web_dir +
                  "\n");
      return;
    }
    std::ostringstream body;
    body << f.rdbuf();
    Respond(http::status::ok, it->second.second, body.str());
  }

  // POST /fault/<kill|restart>/<agent>, from this server's own page only.
  void HandleFault(const std::string& target) {
    if (!srv_->opts.on_fault) {
      Respond(http::status::forbidden, "text/plain",
              "faults are off: start the launcher with --allow-faults\n");
      return;
    }
    const std::string host(req_[http::field::host]), origin(req_[http::field::origin]);
    if (host.empty() || origin != "http://" + host) {
      Respond(http::status::forbidden, "text/plain",
              "a fault request must come from this server's own page (Origin http://" + host +
                  ")\n");
      return;
    }
    const std::string rest = target.substr(7);  // after "/fault/"
    const size_t slash = rest.find('/');
    const std::string action = rest.substr(0, slash);
    const std::string agent_text = slash == std::string::npos ? "" : rest.substr(slash + 1);
    int agent = -1;
    try {
      size_t used = 0;
      agent = std::stoi(agent_text, &used);
      if (used != agent_text.size()) agent = -1;
    } catch (const std::exception&) {
      agent = -1;
    }
    if ((action != "kill" && action != "restart") || agent < 0) {
      Respond(http::status::bad_request, "text/plain",
              "expected POST /fault/kill/<agent> or /fault/restart/<agent>\n");
      return;
    }
    srv_->opts.on_fault(action, agent);
    Respond(http::status::ok, "text/plain", action + " actor " + std::to_string(agent) + "\n");
  }

  void Respond(http::status status, const std::string& type, std::string body) {
    auto res = std::make_shared<http::response<http::string_body>>(status, req_.version());
    res->set(http::field::server, "tag-monitor");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    res->keep_alive(req_.keep_alive());
    res->body() = std::move(body);
    res->prepare_payload();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, size_t) {
      if (!ec && res->keep_alive()) {
        self->DoRead();
        return;
      }
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  beast::tcp_stream stream_;
  FoxgloveServer::Impl* srv_;
  beast::flat_buffer buf_;
  http::request<http::string_body> req_;
};

void FoxgloveServer::Impl::DoAccept() {
  acceptor.async_accept(asio::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) return;  // closed by Stop()
    std::make_shared<HttpSession>(std::move(socket), this)->Run();
    DoAccept();
  });
}

void FoxgloveServer::Impl::Broadcast(uint32_t channel,
                                     const std::shared_ptr<const std::string>& payload,
                                     uint64_t ts) {
  latest[channel] = {payload, ts};
  for (const auto& s : sessions) s->SendData(channel, payload, ts);
}

FoxgloveServer::FoxgloveServer(ServerOptions opts)
    : impl_(std::make_unique<Impl>(std::move(opts), &counters_)) {
  impl_->session_id = std::to_string(NowNs());
}

FoxgloveServer::~FoxgloveServer() { Stop(); }

uint32_t FoxgloveServer::AddChannel(ChannelInfo info) {
  impl_->channels.push_back(std::move(info));
  return static_cast<uint32_t>(impl_->channels.size());
}

Status FoxgloveServer::Start() {
  beast::error_code ec;
  const asio::ip::address addr = asio::ip::make_address(impl_->opts.bind, ec);
  if (ec) return Status::Error("--bind '" + impl_->opts.bind + "' is not an IP address");
  const tcp::endpoint ep(addr, impl_->opts.port);
  const std::string where = impl_->opts.bind + ":" + std::to_string(impl_->opts.port);
  impl_->acceptor.open(ep.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(ep, ec);
  if (!ec) impl_->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return Status::Error("cannot listen on " + where + ": " + ec.message());
  bound_port_ = impl_->acceptor.local_endpoint().port();
  impl_->DoAccept();
  impl_->thread = std::thread([this] { impl_->ioc.run(); });
  return Status::Ok();
}

void FoxgloveServer::Stop() {
  if (!impl_->thread.joinable()) return;
  asio::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ec;
    impl->acceptor.close(ec);
    for (const auto& s : impl->sessions) s->Close();
    impl->sessions.clear();
    impl->ioc.stop();
  });
  impl_->thread.join();
}

void FoxgloveServer::Publish(uint32_t channel, std::string json_payload) {
  auto payload = std::make_shared<const std::string>(std::move(json_payload));
  const uint64_t ts = NowNs();
  asio::post(impl_->ioc, [impl = impl_.get(), channel, payload, ts] {
    impl->Broadcast(channel, payload, ts);
  });
}

}  // namespace tag::monitor
