// The CAN frame codec of the drive-by-wire unit and the vehicle's devices, and the unit's frame
// handling. The input is a run of 16-byte datagrams (Linux struct can_frame layout); the padding
// byte 5, which the codec ignores, gives the unit's clock step in ms. Checks: a datagram that is
// refused leaves the frame untouched; at most one codec accepts a frame, and an accepted frame
// encodes back to the same bytes; the datagram of a frame reads back to it; a unit fed every
// frame and a twin fed only the decodable ones agree at every step (a bad frame changes nothing
// but the rejection counts); a faulted unit holds throttle 0 and full brakes; every report frame
// decodes. Nothing may throw.
#include <cmath>
#include <exception>
#include <variant>

#include "fuzz_common.hpp"
#include "vcm/drivers/dbw_codec.hpp"
#include "vcm/drivers/dbw_unit.hpp"
#include "vcm/drivers/device_frames.hpp"

namespace {

using namespace vcm::drivers;
using vcm::fuzz::require;

bool same_frame(const dbw::CanFrame& a, const dbw::CanFrame& b) {
  return a.id == b.id && a.dlc == b.dlc && a.data == b.data;
}

bool same_command(const vcm::DbwCommand& a, const vcm::DbwCommand& b) {
  return a.throttle == b.throttle && a.brake_l == b.brake_l && a.brake_r == b.brake_r &&
         a.gear == b.gear;
}

// Every count but those of frames the twin never saw.
bool same_counters(const dbw::UnitCounters& a, const dbw::UnitCounters& b) {
  return a.applied == b.applied && a.ignored == b.ignored && a.refused == b.refused &&
         a.rejected_counter == b.rejected_counter && a.rejected_foreign == b.rejected_foreign &&
         a.watchdog_trips == b.watchdog_trips && a.faults == b.faults &&
         a.overrides == b.overrides && a.enables == b.enables && a.resyncs == b.resyncs;
}

void check_codecs(const dbw::CanFrame& f, bool* dbw_ok) {
  const dbw::Decoded d = dbw::decode(f);
  const frames::DeviceDecoded dev = frames::decode_device(f);
  *dbw_ok = d.status == dbw::DecodeStatus::kOk;
  const bool dev_ok = dev.status == dbw::DecodeStatus::kOk;
  require(!(*dbw_ok && dev_ok), "at most one codec accepts a frame");
  require(*dbw_ok == d.reason.empty() && dev_ok == dev.reason.empty(),
          "a refusal, and only a refusal, has a reason");
  if (*dbw_ok) require(same_frame(dbw::encode(d.message), f), "encode(decode(f)) == f (dbw)");
  if (dev_ok) {
    const dbw::CanFrame back =
        std::visit([](const auto& m) { return frames::encode(m); }, dev.message);
    require(same_frame(back, f), "encode(decode(f)) == f (devices)");
  }
  const auto dg = dbw::to_datagram(f);
  dbw::CanFrame again;
  require(dbw::from_datagram(dg.data(), dg.size(), &again) && same_frame(again, f),
          "a frame's datagram reads back to it");
}

void check_unit(dbw::Unit& u) {
  const vcm::DbwCommand a = u.applied();
  require(a.valid(), "the applied command is valid");
  if (u.state() == dbw::UnitState::kFault) {
    require(a.throttle == 0.0 && a.brake_l == 1.0 && a.brake_r == 1.0, "a fault brakes fully");
  }
  const dbw::Decoded r = dbw::decode(u.report_frame(vcm::Gear::kNeutral));
  require(r.status == dbw::DecodeStatus::kOk && std::holds_alternative<dbw::Report>(r.message),
          "the unit's report decodes");
  const auto& rep = std::get<dbw::Report>(r.message);
  require(rep.enabled == (u.state() == dbw::UnitState::kEnabled), "the report's enabled bit");
  require((rep.fault != dbw::FaultCode::kNone) == (u.fault() != dbw::FaultCode::kNone),
          "the report's fault code");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    dbw::Unit all, twin;
    double t = 0.0;
    for (size_t at = 0; at < size; at += dbw::kDatagramSize) {
      const size_t n = std::min(dbw::kDatagramSize, size - at);
      dbw::CanFrame f;
      f.id = 0x5A5;
      f.data.fill(0xA5);
      const dbw::CanFrame before = f;
      if (!dbw::from_datagram(data + at, n, &f)) {
        require(same_frame(f, before), "a refused datagram leaves the frame unchanged");
        all.note_bad_datagram();
        continue;
      }
      if (n == dbw::kDatagramSize) t += data[at + 5] * 1e-3;
      bool ok = false;
      check_codecs(f, &ok);
      all.tick(t);
      twin.tick(t);
      const dbw::FrameResult r = all.receive(f, t);
      if (ok) {
        require(twin.receive(f, t) == r, "the twin takes a decodable frame alike");
      } else {
        require(r == dbw::FrameResult::kRejected, "an undecodable frame is rejected");
      }
      require(all.state() == twin.state() && all.fault() == twin.fault() &&
                  same_command(all.applied(), twin.applied()) &&
                  same_counters(all.counters(), twin.counters()),
              "a rejected frame changes nothing but the rejection counts");
      const auto& c = all.counters();
      require(c.rejected ==
                  c.rejected_decode + c.rejected_counter + c.rejected_foreign + c.rejected_datagram,
              "frames_rejected is the sum of its reasons");
      check_unit(all);
      check_unit(twin);
    }
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
