// The operator station's live server (docs/OCU.md): the web page over HTTP and the Foxglove
// WebSocket protocol on one port, run by a thread of its own.
//
// The control thread never waits on it: the publish_*() calls put the newest snapshot in a slot
// (try_lock: when the server holds the slot that instant, the snapshot is skipped and counted);
// take(), teleop() and link() read what the server has checked. Each client gets the newest
// message of each channel it can take (a slower one loses the older, counted); status and log
// messages go in order. Who may command, what the server refuses by itself and the simulated
// link: docs/OCU.md.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/sensor_messages.hpp"
#include "vcm/ocu/link_model.hpp"
#include "vcm/ocu/messages.hpp"

namespace vcm::ocu {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0: any free port (port() tells which)
  /// Serve the page from this folder instead of the copy built into the binary ("" : built in).
  std::string web_dir;
  double state_rate_hz = 20.0;
  double map_rate_hz = 1.0;
  double path_rate_hz = 2.0;
  double payload_rate_hz = 10.0;
  double ping_period_s = 0.25;
  /// The operator not heard this long loses control (and AUTO holds: the supervisor's
  /// link_loss_s, the same value).
  double link_loss_s = 2.0;
  double map_min_cell_m = 1.0;  ///< /vcm/map is max-pooled to cells at least this big
  size_t max_ordered = 256;     ///< status and log messages queued per client before closing it
  size_t max_clients = 8;
  std::optional<LinkModelOptions> link;  ///< a simulated radio (scenario key operator_station)
  uint64_t seed = 1;                     ///< the simulated link's losses
  /// Reads an operator's mission (JSON text of the scenario's mission keys) on the server's
  /// thread, so the control thread never parses; throws std::exception with the reason. Without
  /// it missions are refused.
  std::function<Mission(const std::string&)> parse_mission;
  /// Web pages of other origins than the server's own that may open the WebSocket (a browser
  /// sends Origin; clients that send none are taken). Foxglove's web app by default.
  std::vector<std::string> allowed_origins = {"https://app.foxglove.dev",
                                              "https://studio.foxglove.dev"};
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct ServerCounts {
  long clients_total = 0;
  long clients_now = 0;
  long messages_in = 0;
  long refused = 0;           ///< client messages answered with an error status
  long sent = 0;              ///< messages written to clients
  long dropped_slow = 0;      ///< replaced by a newer one before a client could take it
  long dropped_link = 0;      ///< lost on the simulated link
  long handover_skipped = 0;  ///< publish_*() calls that found the slot busy
  long http_requests = 0;
};

class Server {
 public:
  using Clock = std::function<double()>;
  /// Binds and starts the server thread. Throws std::invalid_argument on bad options,
  /// std::runtime_error naming the address when it cannot listen.
  Server(const ServerOptions& options, Clock clock);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The port it listens on.
  int port() const;

  // The control thread's side: none of these waits for the server.
  void publish_state(const StateSnapshot& s);
  void publish_map(std::shared_ptr<const GridMap> map, double t);
  void publish_paths(const PathsSnapshot& p);
  void publish_camera(CompressedImage&& img);
  void publish_payload(const PayloadSnapshot& p);
  /// A line for /vcm/log (level: foxglove.Log's 1 debug .. 5 fatal).
  void log(int level, const std::string& message, double t);

  /// The operator's checked commands since the last call, appended to *out.
  void take(std::vector<OperatorRequest>* out);
  /// The operator's newest teleop message.
  Teleop teleop() const;
  OperatorLink link() const;
  /// A status message to one client (0: every client).
  void reply(uint32_t client, Level level, const std::string& message);

  ServerCounts counts() const;
  const ServerOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vcm::ocu
