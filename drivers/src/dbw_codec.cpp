#include "vcm/drivers/dbw_codec.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace vcm::drivers::dbw {
namespace {

constexpr uint8_t kEnableMagic = 0xE1;
constexpr uint8_t kDisableMagic = 0xD1;
constexpr uint16_t kFullScale = 10000;  // command resolution 1e-4
constexpr uint8_t kReportScale = 200;   // report resolution 1/200

uint8_t gear_code(Gear g) {
  switch (g) {
    case Gear::kNeutral:
      return 0;
    case Gear::kForward:
      return 1;
    case Gear::kReverse:
      return 2;
  }
  return 3;
}

bool gear_from(uint8_t code, Gear* g) {
  switch (code) {
    case 0:
      *g = Gear::kNeutral;
      return true;
    case 1:
      *g = Gear::kForward;
      return true;
    case 2:
      *g = Gear::kReverse;
      return true;
  }
  return false;
}

void check_counter(uint8_t c) {
  if (c > 15) throw std::invalid_argument("dbw::encode: counter must be in [0, 15]");
}

uint16_t scaled(double v, const char* field) {
  if (!(std::isfinite(v) && v >= 0.0 && v <= 1.0)) {
    throw std::invalid_argument(std::string("dbw::encode: ") + field + " must be in [0, 1]");
  }
  return static_cast<uint16_t>(std::lround(v * kFullScale));
}

uint8_t scaled8(double v, const char* field) {
  if (!(std::isfinite(v) && v >= 0.0 && v <= 1.0)) {
    throw std::invalid_argument(std::string("dbw::encode: ") + field + " must be in [0, 1]");
  }
  return static_cast<uint8_t>(std::lround(v * kReportScale));
}

void put16(std::array<uint8_t, 8>& d, int at, uint16_t v) {
  d[static_cast<size_t>(at)] = static_cast<uint8_t>(v & 0xff);
  d[static_cast<size_t>(at) + 1] = static_cast<uint8_t>(v >> 8);
}

uint16_t get16(const std::array<uint8_t, 8>& d, int at) {
  return static_cast<uint16_t>(d[static_cast<size_t>(at)] | (d[static_cast<size_t>(at) + 1] << 8));
}

CanFrame sealed(uint32_t id, std::array<uint8_t, 8> d) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data = d;
  f.data[7] = checksum(id, f.data);
  return f;
}

Decoded refuse(DecodeStatus s, std::string why) {
  Decoded d;
  d.status = s;
  d.reason = std::move(why);
  return d;
}

}  // namespace

const char* to_string(FaultCode f) {
  switch (f) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kCommandTimeout:
      return "command timeout";
    case FaultCode::kActuator:
      return "actuator";
    case FaultCode::kInternal:
      return "internal";
  }
  return "?";
}

const char* to_string(DecodeStatus s) {
  switch (s) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kForeignId:
      return "foreign id";
    case DecodeStatus::kBadLength:
      return "bad length";
    case DecodeStatus::kBadChecksum:
      return "bad checksum";
    case DecodeStatus::kOutOfRange:
      return "out of range";
  }
  return "?";
}

uint8_t checksum(uint32_t id, const std::array<uint8_t, 8>& data) {
  uint8_t crc = 0xFF;
  auto feed = [&crc](uint8_t b) {
    crc ^= b;
    for (int k = 0; k < 8; ++k)
      crc = (crc & 0x80) ? static_cast<uint8_t>((crc << 1) ^ 0x1D) : static_cast<uint8_t>(crc << 1);
  };
  feed(static_cast<uint8_t>((id >> 8) & 0x07));
  feed(static_cast<uint8_t>(id & 0xff));
  for (int i = 0; i < 7; ++i) feed(data[static_cast<size_t>(i)]);
  return static_cast<uint8_t>(crc ^ 0xFF);
}

CanFrame encode(const Message& m) {
  std::array<uint8_t, 8> d{};
  if (const auto* e = std::get_if<Enable>(&m)) {
    check_counter(e->counter);
    d[0] = kEnableMagic;
    d[6] = e->counter;
    return sealed(kEnableId, d);
  }
  if (const auto* x = std::get_if<Disable>(&m)) {
    check_counter(x->counter);
    d[0] = kDisableMagic;
    d[6] = x->counter;
    return sealed(kDisableId, d);
  }
  if (const auto* c = std::get_if<Command>(&m)) {
    check_counter(c->counter);
    put16(d, 0, scaled(c->throttle, "throttle"));
    put16(d, 2, scaled(c->brake_l, "brake_l"));
    put16(d, 4, scaled(c->brake_r, "brake_r"));
    d[6] = static_cast<uint8_t>(c->counter | (gear_code(c->gear) << 4));
    return sealed(kCommandId, d);
  }
  const Report& r = std::get<Report>(m);
  check_counter(r.counter);
  d[0] = static_cast<uint8_t>((r.enabled ? 1 : 0) | (r.override_active ? 2 : 0) |
                              (gear_code(r.gear) << 4));
  d[1] = static_cast<uint8_t>(r.fault);
  d[2] = scaled8(r.throttle, "throttle");
  d[3] = scaled8(r.brake_l, "brake_l");
  d[4] = scaled8(r.brake_r, "brake_r");
  d[6] = r.counter;
  return sealed(kReportId, d);
}

Decoded decode(const CanFrame& f) {
  if (f.id != kEnableId && f.id != kDisableId && f.id != kCommandId && f.id != kReportId) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "id 0x%03x is not a drive-by-wire frame", f.id);
    return refuse(DecodeStatus::kForeignId, buf);
  }
  if (f.dlc != 8) {
    return refuse(DecodeStatus::kBadLength,
                  "length " + std::to_string(f.dlc) + " where 8 data bytes are expected");
  }
  if (checksum(f.id, f.data) != f.data[7]) {
    return refuse(DecodeStatus::kBadChecksum, "CRC-8 does not match");
  }
  const std::array<uint8_t, 8>& d = f.data;
  Decoded out;
  switch (f.id) {
    case kEnableId:
    case kDisableId: {
      const uint8_t magic = f.id == kEnableId ? kEnableMagic : kDisableMagic;
      if (d[0] != magic || d[6] > 15 || d[1] || d[2] || d[3] || d[4] || d[5]) {
        return refuse(DecodeStatus::kOutOfRange, "enable/disable frame with unexpected bytes");
      }
      if (f.id == kEnableId) {
        out.message = Enable{d[6]};
      } else {
        out.message = Disable{d[6]};
      }
      return out;
    }
    case kCommandId: {
      Command c;
      const uint16_t t = get16(d, 0), bl = get16(d, 2), br = get16(d, 4);
      if (t > kFullScale || bl > kFullScale || br > kFullScale) {
        return refuse(DecodeStatus::kOutOfRange, "command value above 100 %");
      }
      if (!gear_from(static_cast<uint8_t>(d[6] >> 4), &c.gear)) {
        return refuse(DecodeStatus::kOutOfRange, "command gear code " + std::to_string(d[6] >> 4));
      }
      c.throttle = t / static_cast<double>(kFullScale);
      c.brake_l = bl / static_cast<double>(kFullScale);
      c.brake_r = br / static_cast<double>(kFullScale);
      c.counter = static_cast<uint8_t>(d[6] & 0x0f);
      out.message = c;
      return out;
    }
    default: {
      Report r;
      if ((d[0] & 0xCC) != 0 || d[1] > 3 || d[2] > kReportScale || d[3] > kReportScale ||
          d[4] > kReportScale || d[5] != 0 || d[6] > 15) {
        return refuse(DecodeStatus::kOutOfRange, "report with a value out of range");
      }
      if (!gear_from(static_cast<uint8_t>((d[0] >> 4) & 0x3), &r.gear)) {
        return refuse(DecodeStatus::kOutOfRange, "report gear code 3");
      }
      r.enabled = d[0] & 1;
      r.override_active = d[0] & 2;
      r.fault = static_cast<FaultCode>(d[1]);
      r.throttle = d[2] / static_cast<double>(kReportScale);
      r.brake_l = d[3] / static_cast<double>(kReportScale);
      r.brake_r = d[4] / static_cast<double>(kReportScale);
      r.counter = d[6];
      out.message = r;
      return out;
    }
  }
}

bool counter_advanced(uint8_t last, uint8_t now) {
  const int step = ((now & 0x0f) - (last & 0x0f) + 16) % 16;
  return step >= 1 && step <= 7;
}

std::array<uint8_t, kDatagramSize> to_datagram(const CanFrame& f) {
  std::array<uint8_t, kDatagramSize> b{};
  const uint32_t id = f.id & 0x7FF;
  b[0] = static_cast<uint8_t>(id & 0xff);  // can_id, little-endian (x86 host order)
  b[1] = static_cast<uint8_t>((id >> 8) & 0xff);
  b[4] = f.dlc;
  for (size_t i = 0; i < 8; ++i) b[8 + i] = f.data[i];
  return b;
}

bool from_datagram(const uint8_t* bytes, size_t n, CanFrame* out) {
  if (!bytes || n != kDatagramSize) return false;
  const uint32_t id = static_cast<uint32_t>(bytes[0]) | (static_cast<uint32_t>(bytes[1]) << 8) |
                      (static_cast<uint32_t>(bytes[2]) << 16) |
                      (static_cast<uint32_t>(bytes[3]) << 24);
  if (id > 0x7FF || bytes[4] > 8) return false;  // extended/remote/error flags, or a long dlc
  CanFrame f;
  f.id = id;
  f.dlc = bytes[4];
  for (size_t i = 0; i < 8; ++i) f.data[i] = bytes[8 + i];
  *out = f;
  return true;
}

}  // namespace vcm::drivers::dbw
