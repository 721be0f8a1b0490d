// The payloads on the wire (frames 0x080-0x084, payload_frames.hpp): the vehicle's side, which
// applies the module's commands to its device and reports, and the `wire` Payloads backend of
// the module. Both are I/O-free: frames in through receive(), out through the caller's sender.
//
// Counters: each end checks each frame type's 4-bit counter with dbw::counter_advanced (a
// replayed, stale or reordered frame is refused); after resync_after_s without a frame of a type
// its next one is taken with any counter (a restarted peer). The reports carry the counter of the
// last command the vehicle took (0x081 for the head, 0x083 per load): the module sends a command
// again, with the next counter, when a report retry_s after it does not acknowledge it, at most
// max_tries times in all (the commands are absolute, so one taken twice does no harm). Names come
// from the vehicle's name frames; a load is listed once its name has arrived (within name_period_s
// of the first report). Nothing throws after construction; bad frames are counted with the last
// one's reason.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vcm/drivers/payload_frames.hpp"
#include "vcm/drivers/payloads.hpp"

namespace vcm::drivers {

struct PayloadWireOptions {
  double pan_tilt_report_hz = 20.0;
  double load_report_hz = 10.0;   ///< each channel
  double name_period_s = 1.0;     ///< every channel's name frames
  double report_timeout_s = 0.5;  ///< the module: no pan-tilt report this long, not available
  double resync_after_s = 1.0;
  double retry_s = 0.15;  ///< the module: unacknowledged this long, a command is sent again
  int max_tries = 5;      ///< the module: sends of one command in all
  /// The module: the head's travel and speed, checked before a command goes out (the vehicle's
  /// head checks its own and reports a refusal).
  PanTiltLimits limits;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct PayloadWireCounts {
  long frames_in = 0;
  long applied = 0;   ///< the vehicle: commands applied to the device
  long rejected = 0;  ///< frames that did not decode, counters that did not advance
  long refused = 0;   ///< the vehicle: well-formed commands its device refused
  long resent = 0;    ///< the module: commands sent again for want of an acknowledgement
  std::string last_reject;
};

/// Counter bookkeeping for one frame type.
struct CounterCheck {
  bool have = false;
  uint8_t last = 0;
  double t = -1e9;
  /// True (and remembered) when `c` advanced, or the last frame is older than resync_s.
  bool accept(uint8_t c, double now, double resync_s);
};

/// The vehicle's end: the module's commands to `device`, its state as reports.
class PayloadWireServer {
 public:
  /// The device must outlive the server. Throws std::invalid_argument on bad options.
  PayloadWireServer(Payloads& device, const PayloadWireOptions& options);
  /// Takes a frame of 0x080-0x08F at time t [s] (commands applied, the rest rejected); false
  /// (and nothing done) for any other identifier.
  bool receive(const dbw::CanFrame& f, double t);
  /// The reports due at time t [s], appended to *out.
  void tick(double t, std::vector<dbw::CanFrame>* out);
  const PayloadWireCounts& counts() const { return counts_; }
  /// What the device refused since the last call ("pan 175.0 deg outside ..."), appended.
  void take_refusals(std::vector<std::string>* out);

 private:
  Payloads& dev_;
  PayloadWireOptions opt_;
  PayloadWireCounts counts_;
  CounterCheck pan_tilt_in_, load_in_;
  uint8_t pan_tilt_out_ = 0, load_out_ = 0, name_out_ = 0;
  double next_pan_tilt_ = -1e9, next_load_ = -1e9, next_name_ = -1e9;
  bool last_refused_ = false;
  bool pan_tilt_acked_ = false;
  uint8_t pan_tilt_ack_ = 0;
  std::array<bool, payload_frames::kMaxChannels> load_acked_{};
  std::array<uint8_t, payload_frames::kMaxChannels> load_ack_{};
  std::vector<std::string> refusals_;
};

/// The module's end: the `wire` Payloads backend.
class WirePayloads final : public Payloads {
 public:
  using Send = std::function<bool(const dbw::CanFrame&)>;
  using Clock = std::function<double()>;
  /// Throws std::invalid_argument on bad options or a missing sender or clock.
  WirePayloads(const PayloadWireOptions& options, Send send, Clock clock);
  /// Takes a report frame (0x081, 0x083, 0x084) received at t [s]; false for an identifier
  /// outside 0x080-0x08F (not ours). A command frame coming back is rejected.
  bool receive(const dbw::CanFrame& f, double t);

  PayloadResult command_pan_tilt(const PanTiltCommand& c) override;
  PayloadResult command_load(const std::string& name, bool on) override;
  PayloadResult reset_fault(const std::string& name) override;
  PayloadState state() const override;
  const PanTiltLimits& limits() const override { return opt_.limits; }
  void take_events(std::vector<std::string>* out) override;
  const PayloadWireCounts& counts() const { return counts_; }

 private:
  /// A command sent and not yet acknowledged.
  template <class Frame>
  struct Pending {
    bool active = false;
    Frame frame;
    double sent_t = 0.0;
    int tries = 0;
  };
  struct Channel {
    bool reported = false;
    Pending<payload_frames::LoadCommand> pending;
    LoadState state;
    std::array<std::array<char, 4>, payload_frames::kNameParts> parts{};
    unsigned parts_seen = 0;  ///< bit per part
  };
  int find(const std::string& name) const;
  PayloadResult send_load(const std::string& name, payload_frames::LoadAction a);
  /// Clears `p` when acknowledged, else sends it again when retry_s has passed (or gives up).
  template <class Frame>
  void follow_up(Pending<Frame>* p, bool acked, uint8_t ack, double t, uint8_t* counter,
                 const std::string& what);

  PayloadWireOptions opt_;
  Send send_;
  Clock clock_;
  PayloadWireCounts counts_;
  CounterCheck pan_tilt_in_, load_in_, name_in_;
  uint8_t pan_tilt_out_ = 0, load_out_ = 0;
  bool have_report_ = false;
  double report_t_ = -1e9;
  payload_frames::PanTiltReport report_;
  PanTiltCommand command_;
  bool commanded_ = false;
  Pending<payload_frames::PanTiltCommand> pending_pan_tilt_;
  std::vector<Channel> channels_;
  std::vector<std::string> events_;
};

}  // namespace vcm::drivers
