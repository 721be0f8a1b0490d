#include "vcm/drivers/payload_frames.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace vcm::drivers::payload_frames {
namespace {

constexpr double kAngleScale = 1e4;    // 1e-4 rad per bit
constexpr double kCurrentScale = 100;  // 0.01 A per bit
constexpr double kLimitScale = 2;      // 0.5 A per bit
constexpr long kFull16 = 32767;

[[noreturn]] void bad(const std::string& what) {
  throw std::invalid_argument("payload_frames::encode: " + what);
}

void check_counter(uint8_t c) {
  if (c > 15) bad("counter must be in [0, 15]");
}

int16_t angle_raw(double v, const char* field) {
  if (!std::isfinite(v) || std::abs(v) > kFull16 / kAngleScale + 1e-12) {
    bad(std::string(field) + " must be finite and within +-3.2767 rad");
  }
  return static_cast<int16_t>(std::lround(v * kAngleScale));
}

uint16_t current_raw(double v, const char* field) {
  if (!std::isfinite(v) || v < 0.0) bad(std::string(field) + " must be finite and >= 0");
  return static_cast<uint16_t>(std::min(65535.0, std::round(v * kCurrentScale)));
}

void put16(std::array<uint8_t, 8>& d, size_t at, uint16_t v) {
  d[at] = static_cast<uint8_t>(v & 0xff);
  d[at + 1] = static_cast<uint8_t>(v >> 8);
}

uint16_t get16(const std::array<uint8_t, 8>& d, size_t at) {
  return static_cast<uint16_t>(d[at] | (d[at + 1] << 8));
}

dbw::CanFrame sealed(uint32_t id, std::array<uint8_t, 8> d, uint8_t counter) {
  check_counter(counter);
  d[6] = counter;
  dbw::CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data = d;
  f.data[7] = dbw::checksum(id, f.data);
  return f;
}

PayloadDecoded refuse(dbw::DecodeStatus s, std::string why) {
  PayloadDecoded d;
  d.status = s;
  d.reason = std::move(why);
  return d;
}

struct Encoder {
  dbw::CanFrame operator()(const PanTiltCommand& m) const {
    std::array<uint8_t, 8> d{};
    put16(d, 0, static_cast<uint16_t>(angle_raw(m.pan_rad, "pan_rad")));
    put16(d, 2, static_cast<uint16_t>(angle_raw(m.tilt_rad, "tilt_rad")));
    const double r = std::round(m.rate_rad_s * kAngleScale);
    if (!std::isfinite(r) || r < 1.0 || r > 31416.0) bad("rate_rad_s must be in [1e-4, 3.1416]");
    put16(d, 4, static_cast<uint16_t>(r));
    return sealed(kPanTiltCommandId, d, m.counter);
  }
  dbw::CanFrame operator()(const PanTiltReport& m) const {
    std::array<uint8_t, 8> d{};
    put16(d, 0, static_cast<uint16_t>(angle_raw(m.pan_rad, "pan_rad")));
    put16(d, 2, static_cast<uint16_t>(angle_raw(m.tilt_rad, "tilt_rad")));
    if (m.ack > 15) bad("ack must be in [0, 15]");
    d[4] = static_cast<uint8_t>((m.fitted ? 1 : 0) | (m.moving ? 2 : 0) | (m.refused ? 4 : 0));
    d[5] = static_cast<uint8_t>(m.ack | (m.acked ? 0x10 : 0));
    return sealed(kPanTiltReportId, d, m.counter);
  }
  dbw::CanFrame operator()(const LoadCommand& m) const {
    if (m.channel >= kMaxChannels) bad("channel must be in [0, 7]");
    if (static_cast<uint8_t>(m.action) > 2) bad("action must be off, on or reset");
    std::array<uint8_t, 8> d{};
    d[0] = m.channel;
    d[1] = static_cast<uint8_t>(m.action);
    return sealed(kLoadCommandId, d, m.counter);
  }
  dbw::CanFrame operator()(const LoadReport& m) const {
    if (m.channels < 1 || m.channels > kMaxChannels || m.channel >= m.channels) {
      bad("channels must be in [1, 8] and channel below it");
    }
    if (m.ack > 15) bad("ack must be in [0, 15]");
    std::array<uint8_t, 8> d{};
    d[0] = static_cast<uint8_t>(m.channel | (m.channels << 4));
    d[1] =
        static_cast<uint8_t>((m.on ? 1 : 0) | (m.fault ? 2 : 0) | (m.acked ? 4 : 0) | (m.ack << 4));
    put16(d, 2, current_raw(m.current_a, "current_a"));
    put16(d, 4, current_raw(m.fault_current_a, "fault_current_a"));
    return sealed(kLoadReportId, d, m.counter);
  }
  dbw::CanFrame operator()(const LoadName& m) const {
    if (m.channel >= kMaxChannels || m.part >= kNameParts) {
      bad("channel must be in [0, 7] and part in [0, 4]");
    }
    const double l = std::round(m.limit_a * kLimitScale);
    if (!std::isfinite(l) || l < 0.0 || l > 255.0) bad("limit_a must be in [0, 127.5]");
    std::array<uint8_t, 8> d{};
    d[0] = static_cast<uint8_t>(m.channel | (m.part << 4));
    for (size_t i = 0; i < 4; ++i) d[1 + i] = static_cast<uint8_t>(m.chars[i]);
    d[5] = static_cast<uint8_t>(l);
    return sealed(kLoadNameId, d, m.counter);
  }
};

}  // namespace

bool is_payload_id(uint32_t id) {
  return id >= 0x080 && id <= 0x08F;
}

dbw::CanFrame encode(const PayloadMessage& m) {
  return std::visit(Encoder{}, m);
}

PayloadDecoded decode_payload(const dbw::CanFrame& f) {
  if (f.id < kPanTiltCommandId || f.id > kLoadNameId) {
    char buf[80];
    std::snprintf(buf, sizeof buf, "id 0x%03x is not a payload frame", f.id);
    return refuse(dbw::DecodeStatus::kForeignId, buf);
  }
  if (f.dlc != 8) {
    return refuse(dbw::DecodeStatus::kBadLength,
                  "length " + std::to_string(f.dlc) + " where 8 data bytes are expected");
  }
  if (dbw::checksum(f.id, f.data) != f.data[7]) {
    return refuse(dbw::DecodeStatus::kBadChecksum, "CRC-8 does not match");
  }
  const std::array<uint8_t, 8>& d = f.data;
  if (d[6] > 15) {
    return refuse(dbw::DecodeStatus::kOutOfRange, "unused bits 4-7 of byte 6 are not zero");
  }
  const uint8_t counter = d[6];
  auto angle = [&](size_t at) { return static_cast<int16_t>(get16(d, at)) / kAngleScale; };
  auto angle_ok = [&](size_t at) { return static_cast<int16_t>(get16(d, at)) != -32768; };
  PayloadDecoded out;
  switch (f.id) {
    case kPanTiltCommandId: {
      if (!angle_ok(0) || !angle_ok(2)) {
        return refuse(dbw::DecodeStatus::kOutOfRange, "pan-tilt command: angle -32768");
      }
      const uint16_t r = get16(d, 4);
      if (r < 1 || r > 31416) {
        return refuse(dbw::DecodeStatus::kOutOfRange,
                      "pan-tilt command: rate " + std::to_string(r) + " outside [1, 31416]");
      }
      out.message = PanTiltCommand{angle(0), angle(2), r / kAngleScale, counter};
      return out;
    }
    case kPanTiltReportId: {
      if (!angle_ok(0) || !angle_ok(2)) {
        return refuse(dbw::DecodeStatus::kOutOfRange, "pan-tilt report: angle -32768");
      }
      if ((d[4] & 0xF8) != 0 || (d[5] & 0xE0) != 0) {
        return refuse(dbw::DecodeStatus::kOutOfRange, "pan-tilt report: unused bits set");
      }
      PanTiltReport m;
      m.pan_rad = angle(0);
      m.tilt_rad = angle(2);
      m.fitted = d[4] & 1;
      m.moving = d[4] & 2;
      m.refused = d[4] & 4;
      m.acked = d[5] & 0x10;
      m.ack = d[5] & 0x0F;
      m.counter = counter;
      out.message = m;
      return out;
    }
    case kLoadCommandId: {
      if (d[0] >= kMaxChannels) {
        return refuse(dbw::DecodeStatus::kOutOfRange,
                      "load command: channel " + std::to_string(d[0]) + " outside [0, 7]");
      }
      if (d[1] > 2) {
        return refuse(dbw::DecodeStatus::kOutOfRange,
                      "load command: action " + std::to_string(d[1]) + " (0 off, 1 on, 2 reset)");
      }
      if (d[2] || d[3] || d[4] || d[5]) {
        return refuse(dbw::DecodeStatus::kOutOfRange, "load command: bytes 2-5 are not zero");
      }
      out.message = LoadCommand{d[0], static_cast<LoadAction>(d[1]), counter};
      return out;
    }
    case kLoadReportId: {
      LoadReport m;
      m.channel = d[0] & 0x0F;
      m.channels = d[0] >> 4;
      if (m.channels < 1 || m.channels > kMaxChannels || m.channel >= m.channels) {
        return refuse(dbw::DecodeStatus::kOutOfRange,
                      "load report: channel " + std::to_string(m.channel) + " of " +
                          std::to_string(m.channels) + " (1..8 channels)");
      }
      if ((d[1] & 0x08) != 0) {
        return refuse(dbw::DecodeStatus::kOutOfRange, "load report: unused bits of byte 1 set");
      }
      m.on = d[1] & 1;
      m.fault = d[1] & 2;
      m.acked = d[1] & 4;
      m.ack = d[1] >> 4;
      m.current_a = get16(d, 2) / kCurrentScale;
      m.fault_current_a = get16(d, 4) / kCurrentScale;
      m.counter = counter;
      out.message = m;
      return out;
    }
    default: {  // kLoadNameId
      LoadName m;
      m.channel = d[0] & 0x0F;
      m.part = d[0] >> 4;
      if (m.channel >= kMaxChannels || m.part >= kNameParts) {
        return refuse(dbw::DecodeStatus::kOutOfRange,
                      "load name: channel " + std::to_string(m.channel) + " part " +
                          std::to_string(m.part) + " (channels 0..7, parts 0..4)");
      }
      for (size_t i = 0; i < 4; ++i) {
        const uint8_t c = d[1 + i];
        const bool ok = c == 0 || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
        if (!ok) {
          return refuse(dbw::DecodeStatus::kOutOfRange,
                        "load name: character " + std::to_string(c) + " not in [a-z0-9_]");
        }
        m.chars[i] = static_cast<char>(c);
      }
      m.limit_a = d[5] / kLimitScale;
      m.counter = counter;
      out.message = m;
      return out;
    }
  }
}

}  // namespace vcm::drivers::payload_frames
