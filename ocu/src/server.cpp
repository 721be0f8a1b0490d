#include "vcm/ocu/server.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "vcm/core/validate.hpp"
#include "vcm/ocu/protocol.hpp"
#include "web_files.hpp"

namespace vcm::ocu {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using protocol::Channel;

constexpr double kTickS = 0.005;
constexpr size_t kSendBufferBytes = 256 * 1024;
constexpr double kWriteDeadlineS = 5.0;   ///< a write pending this long: the client is gone
constexpr size_t kMaxSubscriptions = 16;  ///< per client
constexpr size_t kMaxClientChannels = 8;  ///< per client
constexpr size_t kMaxInFlight = 512;      ///< messages on the simulated link per client
constexpr size_t kMaxHttpSessions = 32;

// One message to a client: JSON text, or a message-data frame of a channel.
struct Out {
  std::shared_ptr<const std::string> payload;
  uint32_t channel = 0;  ///< 0: a text message
  uint32_t subscription = 0;
  uint64_t stamp_ns = 0;
  double deliver_at = 0.0;  ///< the simulated link's latency
};

// A client's frame, waiting for the simulated link's latency.
struct In {
  enum class Kind { kText, kBinary, kPong } kind = Kind::kText;
  std::string data;
  double deliver_at = 0.0;
};

const char* content_type(const std::string& path) {
  auto ends = [&](const char* s) {
    const size_t n = std::char_traits<char>::length(s);
    return path.size() >= n && path.compare(path.size() - n, n, s) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".png")) return "image/png";
  if (ends(".svg")) return "image/svg+xml";
  if (ends(".json")) return "application/json";
  return "application/octet-stream";
}

// Every client message counts; only misuse is refused.
struct Counters {
  std::atomic<long> clients_total{0}, clients_now{0}, messages_in{0}, refused{0}, sent{0},
      dropped_slow{0}, dropped_link{0}, handover_skipped{0}, http_requests{0};
};

}  // namespace

void ServerOptions::validate() const {
  const check::Fields f("ServerOptions");
  f.require(!host.empty(), "host", "must not be empty");
  f.require(port >= 0 && port <= 65535, "port", "must be in [0, 65535]");
  f.require(check::positive(state_rate_hz), "state_rate_hz", "must be > 0");
  f.require(check::positive(map_rate_hz), "map_rate_hz", "must be > 0");
  f.require(check::positive(path_rate_hz), "path_rate_hz", "must be > 0");
  f.require(check::positive(payload_rate_hz), "payload_rate_hz", "must be > 0");
  f.require(check::positive(ping_period_s), "ping_period_s", "must be > 0");
  f.require(check::positive(link_loss_s), "link_loss_s", "must be > 0");
  f.require(check::positive(map_min_cell_m), "map_min_cell_m", "must be > 0");
  f.require(max_ordered >= 8, "max_ordered", "must be >= 8");
  f.require(max_clients >= 1, "max_clients", "must be >= 1");
  if (link) link->validate();
}

struct Server::Impl {
  class Session;

  ServerOptions opt;
  Clock clock;
  asio::io_context io;
  tcp::acceptor acceptor{io};
  asio::steady_timer timer{io};
  asio::steady_timer accept_timer{io};
  size_t http_live = 0;
  bool stopping = false;
  int port = 0;
  std::thread thread;
  std::optional<LinkModel> link_model;
  std::mt19937_64 rng;
  std::string session_id;
  Counters counts;

  // Hand-over slots, the control thread's side; the server takes them all at once.
  struct Handover {
    std::optional<StateSnapshot> state;
    std::shared_ptr<const GridMap> map;
    double map_t = 0.0;
    std::optional<PathsSnapshot> paths;
    std::optional<PayloadSnapshot> payload;
    std::optional<CompressedImage> camera;
    std::vector<std::pair<int, std::pair<std::string, double>>> logs;
    std::vector<std::pair<uint32_t, std::pair<Level, std::string>>> replies;
  };
  std::mutex slot_m;
  Handover slots;
  std::string unsent_events;  ///< the control thread's: events of a skipped hand-over

  // What the server has checked, the control thread reads.
  mutable std::mutex op_m;
  std::vector<OperatorRequest> requests;
  Teleop teleop;
  OperatorLink link;
  mutable Teleop teleop_cache;
  mutable OperatorLink link_cache;

  // The server thread's own.
  std::map<uint32_t, std::shared_ptr<Session>> sessions;
  uint32_t next_id = 1;
  uint32_t operator_id = 0;
  std::string mode = "MANUAL";  ///< the latest state's
  std::optional<StateSnapshot> state;
  LinkConditions cond;
  uint64_t state_seq = 0;
  double next_state_t = 0.0, next_map_t = 0.0, next_path_t = 0.0, next_payload_t = 0.0;
  std::optional<PayloadSnapshot> payload;
  std::shared_ptr<const GridMap> map_sent;
  double map_sent_t = 0.0;
  std::shared_ptr<const std::string> map_msg, path_msg;
  uint64_t map_stamp = 0, path_stamp = 0;
  std::optional<PathsSnapshot> paths;
  std::vector<Vec2> trail;
  double unix_offset = 0.0;

  Impl(const ServerOptions& o, Clock c) : opt(o), clock(std::move(c)), rng(o.seed) {
    if (opt.link) link_model.emplace(*opt.link);
    session_id = std::to_string(std::chrono::system_clock::now().time_since_epoch().count());
  }

  double now() const { return clock(); }
  uint64_t stamp_ns(double t) const {
    const double u = t + unix_offset;
    return u > 0.0 ? static_cast<uint64_t>(u * 1e9) : 0;
  }
  bool simulated() const { return link_model.has_value(); }
  bool lost() {
    if (!simulated()) return false;
    if (!cond.data) return true;
    return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < cond.loss;
  }

  void start_accept();
  void tick();
  void on_session_closed(uint32_t id, const std::string& why);
  void take_control(Session& s);
  void request(OperatorRequest r) {
    std::lock_guard<std::mutex> l(op_m);
    requests.push_back(std::move(r));
  }
  void broadcast(Channel c, const std::shared_ptr<const std::string>& payload, uint64_t stamp,
                 bool unreliable);
  void log_line(int level, const std::string& message, double t);
};

// ---- a WebSocket client ------------------------------------------------------------------------

class Server::Impl::Session : public std::enable_shared_from_this<Session> {
 public:
  Session(Impl& srv, uint32_t id, tcp::socket&& sock) : srv_(srv), id_(id), ws_(std::move(sock)) {}

  uint32_t id() const { return id_; }
  double heard_t() const { return heard_t_; }
  double rtt_ms() const { return rtt_ms_; }
  bool subscribed(Channel c) const { return sub_of_[static_cast<size_t>(c)] >= 0; }

  void accept(http::request<http::string_body> req) {
    req_ = std::move(req);
    // A small kernel send buffer: what a slow client cannot take is dropped here, newest wins,
    // instead of queueing seconds of video in the kernel.
    beast::error_code ec;
    auto& sock = beast::get_lowest_layer(ws_).socket();
    sock.set_option(asio::socket_base::send_buffer_size(static_cast<int>(kSendBufferBytes)), ec);
    sock.set_option(tcp::no_delay(true), ec);
    ws_.set_option(websocket::stream_base::timeout{std::chrono::seconds(5),
                                                   websocket::stream_base::none(), false});
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::sec_websocket_protocol, protocol::kSubprotocol);
      res.set(http::field::server, "vcm drive");
    }));
    ws_.read_message_max(1 << 20);
    auto self = shared_from_this();
    ws_.control_callback([this](websocket::frame_type kind, beast::string_view) {
      if (kind == websocket::frame_type::pong) inbound(In::Kind::kPong, std::string());
    });
    ws_.async_accept(req_, [self](beast::error_code ec) {
      if (ec) return self->fail("handshake: " + ec.message());
      self->open_ = true;
      self->heard_t_ = self->srv_.now();
      self->text(protocol::server_info(self->id_, self->srv_.session_id));
      self->text(protocol::advertise());
      self->read();
    });
  }

  // Ordered: delivered in order, after the link's latency.
  void text(const std::string& s) { ordered(0, std::make_shared<const std::string>(s), 0); }
  void ordered(uint32_t channel, std::shared_ptr<const std::string> payload, uint64_t stamp) {
    if (closed_) return;
    if (channel != 0 && sub_of_[channel] < 0) return;
    if (ordered_.size() >= srv_.opt.max_ordered) {
      // Log lines give way (the newest is dropped, or the oldest queued one for a status);
      // a client that cannot take even its statuses is gone.
      ++srv_.counts.dropped_slow;
      if (channel != 0) return;
      const auto it = std::find_if(ordered_.begin(), ordered_.end(),
                                   [](const Out& o) { return o.channel != 0; });
      if (it == ordered_.end()) {
        return fail("fell " + std::to_string(ordered_.size()) + " statuses behind");
      }
      ordered_.erase(it);
    }
    Out o;
    o.payload = std::move(payload);
    o.channel = channel;
    o.subscription = channel ? static_cast<uint32_t>(sub_of_[channel]) : 0;
    o.stamp_ns = stamp;
    o.deliver_at = srv_.now() + (srv_.simulated() ? srv_.cond.latency_s : 0.0);
    ordered_.push_back(std::move(o));
    kick();
  }
  void status(Level l, const std::string& m) {
    if (l == Level::kError) ++srv_.counts.refused;
    text(protocol::status(l, m));
  }
  // Newest wins: a message of the channel not yet written is replaced.
  // On the simulated link a message is first in flight for the latency, in order; newest wins
  // only among the messages that have arrived.
  void latest(Channel c, const std::shared_ptr<const std::string>& payload, uint64_t stamp) {
    if (closed_ || !subscribed(c)) return;
    Out o;
    o.payload = payload;
    o.channel = static_cast<uint32_t>(c);
    o.subscription = static_cast<uint32_t>(sub_of_[o.channel]);
    o.stamp_ns = stamp;
    o.deliver_at = srv_.now() + (srv_.simulated() ? srv_.cond.latency_s : 0.0);
    if (srv_.simulated()) {
      if (in_flight_.size() >= kMaxInFlight) {
        in_flight_.pop_front();
        ++srv_.counts.dropped_link;
      }
      in_flight_.push_back(std::move(o));
    } else {
      to_slot(std::move(o));
    }
    kick();
  }

  // The server's tick: due inbound frames, the ping, the writer.
  void tick(double now) {
    if (!open_ || closed_) return;
    if (writing_ && now - write_t_ > kWriteDeadlineS) {
      return fail("a write pending for " + std::to_string(static_cast<int>(kWriteDeadlineS)) +
                  " s");
    }
    if (now - heard_t_ > 3.0 * srv_.opt.link_loss_s) {
      return fail("not heard for " + std::to_string(static_cast<int>(now - heard_t_)) + " s");
    }
    while (!in_.empty() && in_.front().deliver_at <= now && !closed_) {
      In f = std::move(in_.front());
      in_.pop_front();
      handle(f, now);
    }
    if (closed_) return;
    if (now >= next_ping_ && !pinging_) {
      next_ping_ = now + srv_.opt.ping_period_s;
      pinging_ = true;
      ping_t_ = now;
      auto self = shared_from_this();
      ws_.async_ping({}, [self](beast::error_code ec) {
        self->pinging_ = false;
        if (ec) self->fail("ping: " + ec.message());
      });
    }
    kick();
  }

  void close(const std::string& why) {
    if (closed_) return;
    fail(why);
  }

 private:
  void read() {
    auto self = shared_from_this();
    ws_.async_read(rbuf_, [self](beast::error_code ec, size_t) {
      if (ec)
        return self->fail(ec == websocket::error::closed ? "closed by the client"
                                                         : "read: " + ec.message());
      std::string data = beast::buffers_to_string(self->rbuf_.data());
      self->rbuf_.consume(self->rbuf_.size());
      self->inbound(self->ws_.got_text() ? In::Kind::kText : In::Kind::kBinary, std::move(data));
      self->read();
    });
  }

  void inbound(In::Kind kind, std::string data) {
    const double now = srv_.now();
    if (srv_.simulated()) {
      if (!srv_.cond.data) {
        ++srv_.counts.dropped_link;
        return;
      }
      // A pong's ping went out at once: both legs of the trip here.
      const double lat = srv_.cond.latency_s * (kind == In::Kind::kPong ? 2.0 : 1.0);
      in_.push_back({kind, std::move(data), now + lat});
      return;
    }
    In f{kind, std::move(data), now};
    handle(f, now);
  }

  void handle(In& f, double now) {
    if (closed_) return;
    heard_t_ = now;
    if (srv_.operator_id == id_) {
      std::lock_guard<std::mutex> l(srv_.op_m);
      srv_.link.heard_t = now;
    }
    if (f.kind == In::Kind::kPong) {
      rtt_ms_ = 1e3 * (now - ping_t_);
      return;
    }
    ++srv_.counts.messages_in;
    if (f.kind == In::Kind::kText) return on_text(f.data);
    on_binary(f.data, now);
  }

  void on_text(const std::string& text) {
    protocol::ClientOp op;
    std::string err;
    if (!protocol::parse_client_op(text, &op, &err)) return status(Level::kError, err);
    switch (op.kind) {
      case protocol::ClientOp::Kind::kSubscribe:
        for (const auto& s : op.subscriptions) {
          if (s.channel < 1 || s.channel > protocol::kChannelCount) {
            return status(Level::kError, "subscribe: no channel " + std::to_string(s.channel) +
                                             " (the advertised channels are 1.." +
                                             std::to_string(protocol::kChannelCount) + ")");
          }
          if (subs_.count(s.id)) {
            return status(Level::kError,
                          "subscribe: subscription id " + std::to_string(s.id) + " is in use");
          }
          if (sub_of_[s.channel] >= 0) {
            return status(Level::kError, "subscribe: channel " + std::to_string(s.channel) +
                                             " is already subscribed (subscription " +
                                             std::to_string(sub_of_[s.channel]) + ")");
          }
          if (subs_.size() + op.subscriptions.size() > kMaxSubscriptions) {
            return status(Level::kError, "subscribe: at most " + std::to_string(kMaxSubscriptions) +
                                             " subscriptions");
          }
        }
        for (const auto& s : op.subscriptions) {
          subs_[s.id] = s.channel;
          sub_of_[s.channel] = s.id;
          // The latest map and paths at once, not at their next period.
          if (s.channel == static_cast<uint32_t>(Channel::kMap) && srv_.map_msg) {
            latest(Channel::kMap, srv_.map_msg, srv_.map_stamp);
          }
          if (s.channel == static_cast<uint32_t>(Channel::kPath) && srv_.path_msg) {
            latest(Channel::kPath, srv_.path_msg, srv_.path_stamp);
          }
        }
        return;
      case protocol::ClientOp::Kind::kUnsubscribe:
        for (uint32_t id : op.ids) {
          const auto it = subs_.find(id);
          if (it == subs_.end()) {
            return status(Level::kError, "unsubscribe: no subscription " + std::to_string(id));
          }
          // Nothing more of that channel goes out, queued or in flight.
          const uint32_t ch = it->second;
          sub_of_[ch] = -1;
          latest_[ch].reset();
          auto of_it = [ch](const Out& o) { return o.channel == ch; };
          ordered_.erase(std::remove_if(ordered_.begin(), ordered_.end(), of_it), ordered_.end());
          in_flight_.erase(std::remove_if(in_flight_.begin(), in_flight_.end(), of_it),
                           in_flight_.end());
          subs_.erase(it);
        }
        return;
      case protocol::ClientOp::Kind::kAdvertise:
        for (const auto& c : op.channels) {
          if (c.topic != "/vcm/teleop" && c.topic != "/vcm/command" &&
              c.topic != "/vcm/payload_command") {
            return status(Level::kError, "advertise: topic '" + c.topic +
                                             "' is not accepted (only /vcm/teleop, /vcm/command, "
                                             "/vcm/payload_command)");
          }
          if (c.encoding != "json") {
            return status(Level::kError, "advertise: " + c.topic + ": encoding '" + c.encoding +
                                             "' is not accepted (json)");
          }
        }
        if (channels_.size() + op.channels.size() > kMaxClientChannels) {
          return status(Level::kError, "advertise: at most " + std::to_string(kMaxClientChannels) +
                                           " client channels");
        }
        for (const auto& c : op.channels) channels_[c.id] = c.topic;
        return;
      case protocol::ClientOp::Kind::kUnadvertise:
        for (uint32_t id : op.ids) {
          if (!channels_.erase(id)) {
            return status(Level::kError, "unadvertise: no client channel " + std::to_string(id));
          }
        }
        return;
      case protocol::ClientOp::Kind::kIgnored:
        return;
    }
  }

  void on_binary(const std::string& data, double now) {
    uint32_t ch = 0;
    std::string payload, err;
    if (!protocol::parse_client_message(reinterpret_cast<const uint8_t*>(data.data()), data.size(),
                                        &ch, &payload, &err)) {
      return status(Level::kError, err);
    }
    const auto it = channels_.find(ch);
    if (it == channels_.end()) {
      return status(Level::kError, "message on client channel " + std::to_string(ch) +
                                       ", which this client has not advertised");
    }
    if (it->second == "/vcm/teleop") return on_teleop(payload, now);
    if (it->second == "/vcm/payload_command") return on_payload_command(payload, now);
    on_command(payload, now);
  }

  // Who holds control: true when this client does (taking it when nobody holds it).
  bool control(const char* what, double now) {
    if (srv_.operator_id == 0) srv_.take_control(*this);
    if (srv_.operator_id == id_) return true;
    refuse(now, std::string(what) + " refused: another operator holds control (client " +
                    std::to_string(srv_.operator_id) + ")");
    return false;
  }
  // A refusal that can come 20 times a second (teleop): one status a second, all counted.
  void refuse(double now, const std::string& why) {
    if (now - last_refusal_ >= 1.0 || why != last_refusal_text_) {
      last_refusal_ = now;
      last_refusal_text_ = why;
      status(Level::kError, why);
    } else {
      ++srv_.counts.refused;
    }
  }

  void on_teleop(const std::string& payload, double now) {
    double d = 0.0, t = 0.0;
    std::string err;
    if (srv_.simulated() && srv_.lost()) {
      ++srv_.counts.dropped_link;
      return;
    }
    if (!protocol::parse_teleop(payload, &d, &t, &err)) return status(Level::kError, err);
    if (!control("teleop", now)) return;
    if (srv_.mode != "TELEOP" && (d != 0.0 || t != 0.0)) {
      return refuse(now, "teleop refused: mode is " + srv_.mode + " (TELEOP needed)");
    }
    std::lock_guard<std::mutex> l(srv_.op_m);
    srv_.teleop = Teleop{d, t, now, id_};
  }

  void on_command(const std::string& payload, double now) {
    protocol::Command c;
    std::string err;
    if (!protocol::parse_command(payload, &c, &err)) return status(Level::kError, err);
    OperatorRequest r;
    r.client = id_;
    r.t = now;
    if (c.kind == "estop") {
      // Anybody may stop the vehicle.
      r.kind = OperatorRequest::Kind::kEstop;
      srv_.request(std::move(r));
      return;
    }
    if (c.kind == "release") {
      if (srv_.operator_id != id_) return status(Level::kError, "release: you do not hold control");
      srv_.operator_id = 0;
      {
        std::lock_guard<std::mutex> l(srv_.op_m);
        srv_.link.operator_client = 0;
      }
      status(Level::kInfo, "control released");
      srv_.log_line(2, "client " + std::to_string(id_) + " released control", now);
      return;
    }
    if (!control(c.kind == "mode" ? "mode change" : c.kind.c_str(), now)) return;
    if (c.kind == "clear_estop") {
      r.kind = OperatorRequest::Kind::kClearEstop;
    } else if (c.kind == "mode") {
      r.kind = OperatorRequest::Kind::kMode;
      r.mode = c.mode;
    } else {
      // Read here, on the server's thread: the control thread never parses.
      if (!srv_.opt.parse_mission) return status(Level::kError, "missions are not taken here");
      try {
        r.mission = srv_.opt.parse_mission(c.mission_json);
      } catch (const std::exception& e) {
        return status(Level::kError, std::string("mission refused: ") + e.what());
      }
      r.kind = OperatorRequest::Kind::kMission;
    }
    srv_.request(std::move(r));
  }

  // Checked for form and sender here; the mode and the payloads' limits by the control thread.
  void on_payload_command(const std::string& payload, double now) {
    protocol::PayloadCommand c;
    std::string err;
    if (!protocol::parse_payload_command(payload, &c, &err)) return status(Level::kError, err);
    if (!control("payload command", now)) return;
    OperatorRequest r;
    r.client = id_;
    r.t = now;
    if (c.kind == "pan_tilt") {
      r.kind = OperatorRequest::Kind::kPanTilt;
      r.pan = c.pan_rad;
      r.tilt = c.tilt_rad;
      r.rate = c.rate_rad_s;
    } else {
      r.kind = c.kind == "load" ? OperatorRequest::Kind::kLoad : OperatorRequest::Kind::kResetFault;
      r.load = c.load;
      r.on = c.on;
    }
    srv_.request(std::move(r));
  }

  void to_slot(Out&& o) {
    auto& slot = latest_[o.channel];
    if (slot) ++srv_.counts.dropped_slow;
    slot = std::move(o);
  }

  void kick() {
    if (!open_ || writing_ || closed_) return;
    const double now = srv_.now();
    while (!in_flight_.empty() && in_flight_.front().deliver_at <= now) {
      to_slot(std::move(in_flight_.front()));
      in_flight_.pop_front();
    }
    Out* next = nullptr;
    size_t slot_i = 0;
    const bool from_ordered = !ordered_.empty() && ordered_.front().deliver_at <= now;
    if (from_ordered) {
      next = &ordered_.front();
    } else {
      // Round robin over the channels, so that a big one (the camera) on a slow link does not
      // starve the others.
      for (size_t k = 0; k < latest_.size(); ++k) {
        const size_t i = (rr_ + k) % latest_.size();
        if (latest_[i]) {
          next = &*latest_[i];
          slot_i = i;
          break;
        }
      }
    }
    if (!next) return;
    const size_t bytes = next->payload->size() + (next->channel ? 13 : 0);
    if (srv_.simulated()) {
      if (!srv_.cond.data) return;  // waits for the link
      // The radio's bandwidth: a token bucket of a quarter second that a message may overdraw
      // (the next ones wait until it is paid back).
      const double cap = 0.25 * srv_.cond.bandwidth_Bps;
      tokens_ = std::min(cap, tokens_ + (now - tokens_t_) * srv_.cond.bandwidth_Bps);
      tokens_t_ = now;
      if (tokens_ < 0.0) return;
      tokens_ -= static_cast<double>(bytes);
    }
    inflight_ = std::move(*next);
    if (from_ordered) {
      ordered_.pop_front();
    } else {
      latest_[slot_i].reset();
      rr_ = slot_i + 1;
    }
    write_t_ = now;
    writing_ = true;
    auto self = shared_from_this();
    auto done = [self](beast::error_code ec, size_t) {
      self->writing_ = false;
      self->inflight_.payload.reset();
      if (ec) return self->fail("write: " + ec.message());
      ++self->srv_.counts.sent;
      self->kick();
    };
    if (inflight_.channel) {
      protocol::message_header(inflight_.subscription, inflight_.stamp_ns, hdr_);
      ws_.binary(true);
      const std::array<asio::const_buffer, 2> bufs{
          asio::buffer(hdr_, sizeof hdr_),
          asio::buffer(inflight_.payload->data(), inflight_.payload->size())};
      ws_.async_write(bufs, done);
    } else {
      ws_.text(true);
      ws_.async_write(asio::buffer(inflight_.payload->data(), inflight_.payload->size()), done);
    }
  }

  void fail(const std::string& why) {
    if (closed_) return;
    closed_ = true;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
    // Erased later: the caller may be iterating over the sessions.
    asio::post(srv_.io,
               [self = shared_from_this(), why] { self->srv_.on_session_closed(self->id_, why); });
  }

  Impl& srv_;
  uint32_t id_;
  websocket::stream<beast::tcp_stream> ws_;
  http::request<http::string_body> req_;
  beast::flat_buffer rbuf_;
  std::deque<Out> ordered_;
  std::array<std::optional<Out>, protocol::kChannelCount + 1> latest_;
  std::map<uint32_t, uint32_t> subs_;  ///< subscription -> channel
  /// channel -> subscription (-1: none)
  std::array<int64_t, protocol::kChannelCount + 1> sub_of_{-1, -1, -1, -1, -1, -1, -1};
  std::map<uint32_t, std::string> channels_;  ///< the client's, id -> topic
  std::deque<In> in_;
  std::deque<Out> in_flight_;  ///< on the simulated link, not yet arrived
  size_t rr_ = 0;
  Out inflight_;
  uint8_t hdr_[13] = {};
  bool open_ = false, writing_ = false, pinging_ = false, closed_ = false;
  double write_t_ = 0.0;
  double heard_t_ = 0.0, ping_t_ = 0.0, next_ping_ = 0.0, rtt_ms_ = NAN;
  double tokens_ = 0.0, tokens_t_ = 0.0;
  double last_refusal_ = -1e9;
  std::string last_refusal_text_;
};

// ---- HTTP: the page, or the upgrade -------------------------------------------------------------

namespace {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  using Upgrade = std::function<void(tcp::socket&&, http::request<http::string_body>&&)>;
  HttpSession(tcp::socket&& s, const ServerOptions& opt, Counters& counts, size_t& live, Upgrade up)
      : stream_(std::move(s)), opt_(opt), counts_(counts), live_(live), upgrade_(std::move(up)) {
    ++live_;
  }
  ~HttpSession() { --live_; }

  void run() { read(); }

 private:
  void read() {
    req_ = {};
    parser_.emplace();
    parser_->body_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    auto self = shared_from_this();
    http::async_read(stream_, buf_, *parser_, [self](beast::error_code ec, size_t) {
      if (ec) return self->close();
      self->req_ = self->parser_->release();
      self->on_request();
    });
  }

  // A browser says which page opens the socket: the server's own, or one of allowed_origins
  // (any other web page the operator has open must not reach the vehicle).
  bool origin_allowed() const {
    const std::string origin(req_[http::field::origin]);
    if (origin.empty()) return true;
    const std::string host(req_[http::field::host]);
    if (origin == "http://" + host || origin == "https://" + host) return true;
    return std::find(opt_.allowed_origins.begin(), opt_.allowed_origins.end(), origin) !=
           opt_.allowed_origins.end();
  }

  void on_request() {
    ++counts_.http_requests;
    if (websocket::is_upgrade(req_)) {
      const std::string proto(req_[http::field::sec_websocket_protocol]);
      if (proto.find(protocol::kSubprotocol) == std::string::npos) {
        return respond(
            http::status::bad_request, "text/plain",
            std::string("a WebSocket here speaks the subprotocol ") + protocol::kSubprotocol + "\n",
            false);
      }
      if (!origin_allowed()) {
        return respond(
            http::status::forbidden, "text/plain",
            "origin " + std::string(req_[http::field::origin]) + " may not open this socket\n",
            false);
      }
      stream_.expires_never();
      upgrade_(stream_.release_socket(), std::move(req_));
      return;
    }
    if (req_.method() != http::verb::get && req_.method() != http::verb::head) {
      return respond(http::status::method_not_allowed, "text/plain", "GET only\n", true);
    }
    std::string path(req_.target());
    path = path.substr(0, path.find('?'));
    if (path == "/" || path.empty()) path = "/index.html";
    std::string body;
    if (!find(path, &body)) {
      return respond(http::status::not_found, "text/plain", path + ": not found\n", true);
    }
    respond(http::status::ok, content_type(path), std::move(body), true);
  }

  bool find(const std::string& path, std::string* body) const {
    if (path.find("..") != std::string::npos) return false;
    if (!opt_.web_dir.empty()) {
      std::ifstream f(opt_.web_dir + path, std::ios::binary);
      if (!f) return false;
      std::ostringstream s;
      s << f.rdbuf();
      *body = s.str();
      return true;
    }
    for (size_t i = 0; i < web::kFileCount; ++i) {
      if (path == web::kFiles[i].path) {
        body->assign(reinterpret_cast<const char*>(web::kFiles[i].data), web::kFiles[i].size);
        return true;
      }
    }
    return false;
  }

  void respond(http::status st, const char* type, std::string body, bool keep) {
    auto res = std::make_shared<http::response<http::string_body>>(st, req_.version());
    res->set(http::field::server, "vcm drive");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-cache");
    res->keep_alive(keep && req_.keep_alive());
    if (req_.method() == http::verb::head) {
      res->content_length(body.size());
    } else {
      res->body() = std::move(body);
      res->prepare_payload();
    }
    auto self = shared_from_this();
    http::async_write(stream_, *res, [self, res](beast::error_code ec, size_t) {
      if (ec || !res->keep_alive()) return self->close();
      self->read();
    });
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buf_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::request<http::string_body> req_;
  const ServerOptions& opt_;
  Counters& counts_;
  size_t& live_;
  Upgrade upgrade_;
};

}  // namespace

void Server::Impl::start_accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket sock) {
    if (ec) {
      if (ec == asio::error::operation_aborted || stopping) return;
      // Out of descriptors, say: try again a little later, not in a busy loop.
      accept_timer.expires_after(std::chrono::milliseconds(100));
      accept_timer.async_wait([this](beast::error_code e) {
        if (!e) start_accept();
      });
      return;
    }
    if (http_live >= kMaxHttpSessions) {
      beast::error_code e;
      sock.close(e);
      return start_accept();
    }
    auto up = [this](tcp::socket&& s, http::request<http::string_body>&& req) {
      if (sessions.size() >= opt.max_clients) {
        beast::error_code e;
        s.close(e);
        log_line(3, "a client refused: " + std::to_string(opt.max_clients) + " are connected",
                 now());
        return;
      }
      const uint32_t id = next_id++;
      auto sess = std::make_shared<Session>(*this, id, std::move(s));
      sessions[id] = sess;
      ++counts.clients_total;
      ++counts.clients_now;
      sess->accept(std::move(req));
      log_line(2, "client " + std::to_string(id) + " connected", now());
    };
    std::make_shared<HttpSession>(std::move(sock), opt, counts, http_live, up)->run();
    start_accept();
  });
}

void Server::Impl::on_session_closed(uint32_t id, const std::string& why) {
  if (!sessions.erase(id)) return;
  --counts.clients_now;
  std::string line = "client " + std::to_string(id) + " gone (" + why + ")";
  int level = 2;
  if (operator_id == id) {
    operator_id = 0;
    {
      std::lock_guard<std::mutex> l(op_m);
      link.operator_client = 0;
    }
    line += ": control released";
    level = 3;
  }
  log_line(level, line, now());
}

void Server::Impl::take_control(Session& s) {
  operator_id = s.id();
  {
    std::lock_guard<std::mutex> l(op_m);
    link.operator_client = s.id();
    link.ever = true;
    link.heard_t = s.heard_t();
  }
  s.status(Level::kInfo, "control: you are the operator (client " + std::to_string(s.id()) + ")");
  log_line(2, "client " + std::to_string(s.id()) + " holds control", now());
}

void Server::Impl::log_line(int level, const std::string& message, double t) {
  const auto msg =
      std::make_shared<const std::string>(protocol::encode_log(level, message, t, unix_offset));
  for (auto& [id, s] : sessions) {
    if (!s->subscribed(Channel::kLog)) continue;
    s->ordered(static_cast<uint32_t>(Channel::kLog), msg, stamp_ns(t));
  }
}

void Server::Impl::broadcast(Channel c, const std::shared_ptr<const std::string>& payload,
                             uint64_t stamp, bool unreliable) {
  for (auto& [id, s] : sessions) {
    if (!s->subscribed(c)) continue;
    if (unreliable && lost()) {
      ++counts.dropped_link;
      continue;
    }
    s->latest(c, payload, stamp);
  }
}

void Server::Impl::tick() {
  const double t = now();
  unix_offset =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() -
      t;
  // 1. What the control thread handed over.
  Handover h;
  {
    std::lock_guard<std::mutex> l(slot_m);
    std::swap(h, slots);
  }
  std::optional<StateSnapshot>& st = h.state;
  std::shared_ptr<const GridMap>& map = h.map;
  const double map_t = h.map_t;
  std::optional<PathsSnapshot>& ps = h.paths;
  std::optional<PayloadSnapshot>& pl = h.payload;
  std::optional<CompressedImage>& cam = h.camera;
  auto& logs = h.logs;
  auto& replies = h.replies;
  if (st) {
    // Events of a snapshot not yet sent go out with the next one.
    if (state && !state->event.empty()) {
      st->event = st->event.empty() ? state->event : state->event + "; " + st->event;
    }
    mode = st->mode;
    if (trail.empty() || (Vec2(st->x, st->y) - trail.back()).norm() >= 1.0) {
      if (st->est_valid && std::isfinite(st->x) && std::isfinite(st->y)) {
        trail.emplace_back(st->x, st->y);
        if (trail.size() > 2000) trail.erase(trail.begin(), trail.begin() + 500);
      }
    }
    state = std::move(st);
  }
  if (link_model && state) cond = link_model->at(Vec2(state->x, state->y));

  // 2. The operator's link, for the control thread.
  {
    std::lock_guard<std::mutex> l(op_m);
    LinkState& ls = link.state;
    ls.simulated = simulated();
    ls.data = !simulated() || cond.data;
    ls.video = !simulated() || cond.video;
    ls.loss = simulated() ? cond.loss : 0.0;
    ls.latency_ms = simulated() ? 1e3 * cond.latency_s : 0.0;
    ls.distance_m = simulated() ? cond.distance_m : NAN;
    const auto it = sessions.find(operator_id);
    ls.rtt_ms = it != sessions.end() ? it->second->rtt_ms() : NAN;
    ls.heard_age_s = t - link.heard_t;
  }
  // The operator not heard for link_loss_s loses control (a new station may take it).
  if (operator_id != 0) {
    const auto it = sessions.find(operator_id);
    if (it != sessions.end() && t - it->second->heard_t() > opt.link_loss_s) {
      const uint32_t id = operator_id;
      operator_id = 0;
      {
        std::lock_guard<std::mutex> l(op_m);
        link.operator_client = 0;
      }
      log_line(3,
               "client " + std::to_string(id) + " not heard for " +
                   std::to_string(opt.link_loss_s).substr(0, 4) + " s: control released",
               t);
    }
  }

  // 3. Out to the clients, each at its own rate.
  for (auto& [lvl, m] : logs) log_line(lvl, m.first, m.second);
  for (auto& [client, r] : replies) {
    for (auto& [id, s] : sessions) {
      if (client == 0 || client == id) s->status(r.first, r.second);
    }
  }
  if (state && t >= next_state_t) {
    next_state_t = std::max(next_state_t + 1.0 / opt.state_rate_hz, t);
    OperatorLink lk;
    {
      std::lock_guard<std::mutex> l(op_m);
      lk = link;
    }
    auto msg = std::make_shared<const std::string>(
        protocol::encode_state(*state, lk, unix_offset, ++state_seq));
    broadcast(Channel::kState, msg, stamp_ns(state->t), true);
    state->event.clear();  // an event goes out once
  }
  if (map) {
    map_sent = std::move(map);
    map_sent_t = map_t;
  }
  if (map_sent && t >= next_map_t) {
    next_map_t = t + 1.0 / opt.map_rate_hz;
    map_msg = std::make_shared<const std::string>(
        protocol::encode_grid(*map_sent, map_sent_t, unix_offset, opt.map_min_cell_m));
    map_stamp = stamp_ns(t);
    broadcast(Channel::kMap, map_msg, map_stamp, true);
  }
  if (ps) {
    paths = std::move(ps);
  }
  if (paths && t >= next_path_t) {
    next_path_t = t + 1.0 / opt.path_rate_hz;
    path_msg =
        std::make_shared<const std::string>(protocol::encode_paths(*paths, trail, unix_offset));
    path_stamp = stamp_ns(t);
    broadcast(Channel::kPath, path_msg, path_stamp, true);
  }
  if (pl) payload = std::move(pl);
  if (payload && t >= next_payload_t) {
    next_payload_t = std::max(next_payload_t + 1.0 / opt.payload_rate_hz, t);
    auto msg = std::make_shared<const std::string>(protocol::encode_payload(*payload, unix_offset));
    broadcast(Channel::kPayload, msg, stamp_ns(payload->t), true);
  }
  if (cam && (!simulated() || cond.video)) {
    bool any = false;
    for (auto& [id, s] : sessions) any = any || s->subscribed(Channel::kCamera);
    if (any) {
      auto msg = std::make_shared<const std::string>(protocol::encode_camera(*cam, unix_offset));
      broadcast(Channel::kCamera, msg, stamp_ns(cam->t), true);
    }
  }
  // 4. Each client's inbound frames, ping and writer. (A client may close in it.)
  std::vector<std::shared_ptr<Session>> all;
  all.reserve(sessions.size());
  for (auto& [id, s] : sessions) all.push_back(s);
  for (auto& s : all) s->tick(t);

  if (stopping) return;
  timer.expires_after(std::chrono::microseconds(static_cast<int>(kTickS * 1e6)));
  timer.async_wait([this](beast::error_code ec) {
    if (!ec && !stopping) tick();
  });
}

// ---- the public face ---------------------------------------------------------------------------

Server::Server(const ServerOptions& options, Clock clock) {
  options.validate();
  if (!clock) throw std::invalid_argument("ocu::Server: a clock is needed");
  impl_ = std::make_unique<Impl>(options, std::move(clock));
  Impl& s = *impl_;
  beast::error_code ec;
  const auto addr = asio::ip::make_address(options.host, ec);
  if (ec) {
    throw std::runtime_error("--ocu " + options.host + ":" + std::to_string(options.port) +
                             ": not an IP address (" + ec.message() + ")");
  }
  const tcp::endpoint ep(addr, static_cast<unsigned short>(options.port));
  s.acceptor.open(ep.protocol(), ec);
  if (!ec) s.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(ep, ec);
  if (!ec) s.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    throw std::runtime_error("--ocu " + options.host + ":" + std::to_string(options.port) +
                             ": cannot listen: " + ec.message());
  }
  s.port = s.acceptor.local_endpoint().port();
  s.start_accept();
  s.tick();
  s.thread = std::thread([&s] { s.io.run(); });
}

Server::~Server() {
  Impl& s = *impl_;
  asio::post(s.io, [&s] {
    beast::error_code ec;
    s.stopping = true;
    s.acceptor.close(ec);
    s.timer.cancel();
    s.accept_timer.cancel();
    auto all = s.sessions;
    for (auto& [id, sess] : all) sess->close("server stopping");
  });
  // The sessions end as their operations are cancelled; a bound on the wait all the same.
  std::thread stopper([&s] {
    for (int i = 0; i < 100 && !s.io.stopped(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    s.io.stop();
  });
  s.thread.join();
  stopper.join();
}

int Server::port() const {
  return impl_->port;
}

void Server::publish_state(const StateSnapshot& st) {
  std::unique_lock<std::mutex> l(impl_->slot_m, std::try_to_lock);
  if (!l) {
    // Skipped; its events go with the next one (unsent_events: the control thread's own).
    ++impl_->counts.handover_skipped;
    if (!st.event.empty()) {
      std::string& u = impl_->unsent_events;
      if (u.size() < 4096) u += (u.empty() ? "" : "; ") + st.event;
    }
    return;
  }
  if (!impl_->unsent_events.empty()) {
    StateSnapshot with = st;
    with.event = impl_->unsent_events + (st.event.empty() ? "" : "; " + st.event);
    impl_->unsent_events.clear();
    l.unlock();
    return publish_state(with);
  }
  // Events are never skipped: a snapshot not yet taken passes its events on.
  if (impl_->slots.state && !impl_->slots.state->event.empty()) {
    std::string ev = std::move(impl_->slots.state->event);
    impl_->slots.state = st;
    if (!st.event.empty()) ev += "; " + st.event;
    impl_->slots.state->event = std::move(ev);
    return;
  }
  impl_->slots.state = st;
}

void Server::publish_map(std::shared_ptr<const GridMap> map, double t) {
  std::unique_lock<std::mutex> l(impl_->slot_m, std::try_to_lock);
  if (!l) {
    ++impl_->counts.handover_skipped;
    return;
  }
  impl_->slots.map = std::move(map);
  impl_->slots.map_t = t;
}

void Server::publish_paths(const PathsSnapshot& p) {
  std::unique_lock<std::mutex> l(impl_->slot_m, std::try_to_lock);
  if (!l) {
    ++impl_->counts.handover_skipped;
    return;
  }
  impl_->slots.paths = p;
}

void Server::publish_payload(const PayloadSnapshot& p) {
  std::unique_lock<std::mutex> l(impl_->slot_m, std::try_to_lock);
  if (!l) {
    ++impl_->counts.handover_skipped;
    return;
  }
  impl_->slots.payload = p;
}

void Server::publish_camera(CompressedImage&& img) {
  std::unique_lock<std::mutex> l(impl_->slot_m, std::try_to_lock);
  if (!l) {
    ++impl_->counts.handover_skipped;
    return;
  }
  impl_->slots.camera = std::move(img);
}

void Server::log(int level, const std::string& message, double t) {
  std::lock_guard<std::mutex> l(impl_->slot_m);  // ordered: never skipped
  if (impl_->slots.logs.size() < 1024) impl_->slots.logs.push_back({level, {message, t}});
}

void Server::reply(uint32_t client, Level level, const std::string& message) {
  std::lock_guard<std::mutex> l(impl_->slot_m);
  if (impl_->slots.replies.size() < 1024)
    impl_->slots.replies.push_back({client, {level, message}});
}

void Server::take(std::vector<OperatorRequest>* out) {
  std::unique_lock<std::mutex> l(impl_->op_m, std::try_to_lock);
  if (!l) return;  // the next step takes them
  for (auto& r : impl_->requests) out->push_back(std::move(r));
  impl_->requests.clear();
}

Teleop Server::teleop() const {
  std::unique_lock<std::mutex> l(impl_->op_m, std::try_to_lock);
  if (l) impl_->teleop_cache = impl_->teleop;
  return impl_->teleop_cache;
}

OperatorLink Server::link() const {
  std::unique_lock<std::mutex> l(impl_->op_m, std::try_to_lock);
  if (l) impl_->link_cache = impl_->link;
  return impl_->link_cache;
}

ServerCounts Server::counts() const {
  const Counters& c = impl_->counts;
  ServerCounts r;
  r.clients_total = c.clients_total;
  r.clients_now = c.clients_now;
  r.messages_in = c.messages_in;
  r.refused = c.refused;
  r.sent = c.sent;
  r.dropped_slow = c.dropped_slow;
  r.dropped_link = c.dropped_link;
  r.handover_skipped = c.handover_skipped;
  r.http_requests = c.http_requests;
  return r;
}

const ServerOptions& Server::options() const {
  return impl_->opt;
}

}  // namespace vcm::ocu
