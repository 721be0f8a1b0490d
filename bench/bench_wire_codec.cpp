// Cost of the wire codecs: the drive-by-wire and device CAN frames (encode, decode, datagram),
// one NMEA epoch written and read back, and the sensor stream's records encoded and deframed.
// Run: taskset -c 1 build/bench/bench_wire_codec
#include <benchmark/benchmark.h>

#include <cmath>
#include <string_view>
#include <vector>

#include "vcm/drivers/dbw_codec.hpp"
#include "vcm/drivers/device_frames.hpp"
#include "vcm/drivers/nmea.hpp"
#include "vcm/drivers/nmea_writer.hpp"
#include "vcm/drivers/sensor_stream.hpp"

namespace {

namespace dbw = vcm::drivers::dbw;
namespace frames = vcm::drivers::frames;
namespace stream = vcm::drivers::stream;

void BM_DbwCommandEncodeDecode(benchmark::State& state) {
  dbw::Command c{0.25, 0.5, 0.75, vcm::Gear::kForward, 0};
  for (auto _ : state) {
    c.counter = static_cast<uint8_t>((c.counter + 1) & 15);
    const dbw::Decoded d = dbw::decode(dbw::encode(c));
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_DbwCommandEncodeDecode);

void BM_DbwReportEncodeDecode(benchmark::State& state) {
  dbw::Report r;
  r.enabled = true;
  r.throttle = 0.3;
  r.gear = vcm::Gear::kForward;
  for (auto _ : state) {
    r.counter = static_cast<uint8_t>((r.counter + 1) & 15);
    const dbw::Decoded d = dbw::decode(dbw::encode(r));
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_DbwReportEncodeDecode);

void BM_EncoderFrameEncodeDecode(benchmark::State& state) {
  int64_t left = 123456789, right = -987654;
  uint8_t counter = 0;
  for (auto _ : state) {
    left += 37;
    right += 41;
    counter = static_cast<uint8_t>((counter + 1) & 15);
    const frames::DeviceDecoded d =
        frames::decode_device(frames::encode(frames::encoder_counts(left, right, counter)));
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_EncoderFrameEncodeDecode);

void BM_ImuFrameEncodeDecode(benchmark::State& state) {
  frames::ImuSample m{0.05, -0.02, 0.01, 0};
  for (auto _ : state) {
    m.counter = static_cast<uint8_t>((m.counter + 1) & 15);
    m.yaw_rate += 1e-6;
    const frames::DeviceDecoded d = frames::decode_device(frames::encode(m));
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_ImuFrameEncodeDecode);

void BM_FrameToFromDatagram(benchmark::State& state) {
  const dbw::CanFrame f = dbw::encode(dbw::Command{0.25, 0.5, 0.75, vcm::Gear::kForward, 3});
  dbw::CanFrame back;
  for (auto _ : state) {
    const auto b = dbw::to_datagram(f);
    benchmark::DoNotOptimize(dbw::from_datagram(b.data(), b.size(), &back));
    benchmark::DoNotOptimize(back);
  }
}
BENCHMARK(BM_FrameToFromDatagram);

// GGA + RMC + GST written, framed and assembled back to a fix.
void BM_NmeaEpochWriteRead(benchmark::State& state) {
  const vcm::drivers::NmeaWriter writer;
  vcm::drivers::NmeaGnssOptions o;
  o.datum_lat_deg = writer.options().datum_lat_deg;
  o.datum_lon_deg = writer.options().datum_lon_deg;
  vcm::drivers::NmeaReader reader;
  vcm::drivers::NmeaGnss gnss(o);
  std::vector<vcm::drivers::NmeaSentence> sentences;
  std::vector<vcm::GnssFix> fixes;
  vcm::GnssFix f;
  f.kind = vcm::FixKind::kRtkFixed;
  f.sigma_m = 0.02;
  f.hdop = 0.8;
  f.has_velocity = true;
  f.speed_mps = 3.5;
  f.course = 0.7;
  int k = 0;
  for (auto _ : state) {
    f.t = 0.1 * (k++ % 100000);  // within a day
    f.x = 100.0 + f.t;
    f.y = -50.0 + 0.5 * f.t;
    sentences.clear();
    fixes.clear();
    reader.push(writer.epoch(f), &sentences);
    for (const auto& s : sentences) gnss.add(s, &fixes);
    benchmark::DoNotOptimize(fixes);
    if (k % 100000 == 0) gnss = vcm::drivers::NmeaGnss(o);  // the day's times start again
  }
}
BENCHMARK(BM_NmeaEpochWriteRead);

std::string_view view(const std::vector<uint8_t>& b) {
  return std::string_view(reinterpret_cast<const char*>(b.data()), b.size());
}

void run_record(benchmark::State& state, const stream::Record& r) {
  stream::StreamDeframer d(64u << 20);
  std::vector<uint8_t> bytes;
  std::vector<stream::Record> out;
  size_t size = 0;
  for (auto _ : state) {
    bytes.clear();
    out.clear();
    stream::encode_record(r, &bytes);
    d.push(view(bytes), &out);
    size = bytes.size();
    benchmark::DoNotOptimize(out);
  }
  if (d.counts().records != static_cast<size_t>(state.iterations())) {
    state.SkipWithError("records lost");
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(size));
  state.counters["record_bytes"] = static_cast<double>(size);
}

void BM_LaserScanRecord(benchmark::State& state) {
  vcm::LaserScan s;
  s.t = 12.5;
  s.seq = 42;
  s.max_range_m = 120.0f;
  s.mount_z_m = 2.4;
  for (int beam = 0; beam < 16; ++beam) {
    for (int col = 0; col < 1800; ++col) {
      s.returns.push_back({20.0f + 0.01f * static_cast<float>(col),
                           static_cast<float>(col) * 0.0034906585f,
                           static_cast<float>(beam - 8) * 0.0349f});
    }
  }
  run_record(state, s);
}
BENCHMARK(BM_LaserScanRecord)->Unit(benchmark::kMicrosecond);

void BM_StereoPairRecord(benchmark::State& state) {
  vcm::StereoFrame s;
  s.width = 640;
  s.height = 480;
  s.channels = 1;
  s.intrinsics = {500.0, 500.0, 319.5, 239.5};
  s.baseline_m = 0.3;
  s.left.resize(640 * 480);
  s.right.resize(640 * 480);
  for (size_t i = 0; i < s.left.size(); ++i) {
    s.left[i] = static_cast<uint8_t>(i * 7);
    s.right[i] = static_cast<uint8_t>(i * 11);
  }
  run_record(state, s);
}
BENCHMARK(BM_StereoPairRecord)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
