// The MCAP writer and reader of drivers/ (vcm/drivers/mcap.hpp) and the JSON codec of the device
// messages (vcm/drivers/recording.hpp). A reader we did not write checks whole recordings in
// test/app/test_recording.cpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include "vcm/core/error.hpp"
#include "vcm/drivers/mcap.hpp"
#include "vcm/drivers/recording.hpp"

namespace {

namespace fs = std::filesystem;
namespace mcap = vcm::drivers::mcap;

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}
void spit(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}
uint64_t u64_at(const std::string& s, size_t at) {
  uint64_t v = 0;
  for (int k = 0; k < 8; ++k) v |= uint64_t{static_cast<uint8_t>(s[at + k])} << (8 * k);
  return v;
}

class Mcap : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vcm_mcap_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Two channels, 3000 messages over several small chunks, one metadata record.
  std::string write_sample() {
    const std::string p = (dir_ / "s.mcap").string();
    mcap::WriterOptions o;
    o.chunk_size_bytes = 4096;
    mcap::Writer w(p, o);
    w.add_metadata("vcm.recording", {{"a", "1"}, {"b", "two"}});
    const uint16_t s = w.add_schema("vcm.X", "jsonschema", R"({"type":"object"})");
    const uint16_t a = w.add_channel("/a", "json", s);
    const uint16_t b = w.add_channel("/b", "json", s, {{"k", "v"}});
    for (int i = 0; i < 3000; ++i) {
      w.write(i % 3 == 0 ? b : a, 1000u * i, 1000u * i + 1, "{\"i\":" + std::to_string(i) + "}");
    }
    w.close();
    return p;
  }
  fs::path dir_;
};

TEST_F(Mcap, Crc32IsZlibs) {
  EXPECT_EQ(mcap::crc32("123456789", 9), 0xCBF43926u);
  // Continued in two parts, the same.
  EXPECT_EQ(mcap::crc32("6789", 4, mcap::crc32("12345", 5)), 0xCBF43926u);
  // Lengths around the 8-byte blocks, against Python's zlib.crc32 of the same bytes.
  std::string data(1000, '\0');
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>((i * 37 + 11) % 256);
  const std::pair<size_t, uint32_t> want[] = {
      {0, 0x0u},          {1, 0x45d03605u},   {7, 0xef6f3b31u},  {8, 0x648bad8bu},
      {9, 0x17dc5f9eu},   {15, 0x53605ee3u},  {16, 0x24e8a988u}, {17, 0xcdfc844au},
      {999, 0x93beccb5u}, {1000, 0xc3905a1du}};
  for (const auto& [n, crc] : want) EXPECT_EQ(mcap::crc32(data.data(), n), crc) << n;
  // Split at an odd place, the same.
  EXPECT_EQ(mcap::crc32(data.data() + 13, 987, mcap::crc32(data.data(), 13)), 0xc3905a1du);
}

TEST_F(Mcap, Crc32CombineIsTheCrcOfTheJoinedBytes) {
  std::string data(70000, '\0');
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>((i * 2654435761u) >> 13);
  const uint32_t whole = mcap::crc32(data.data(), data.size());
  for (size_t cut :
       {size_t{0}, size_t{1}, size_t{7}, size_t{8}, size_t{4097}, size_t{69999}, data.size()}) {
    const uint32_t a = mcap::crc32(data.data(), cut);
    const uint32_t b = mcap::crc32(data.data() + cut, data.size() - cut);
    EXPECT_EQ(mcap::crc32_combine(a, b, data.size() - cut), whole) << cut;
  }
  EXPECT_EQ(mcap::crc32_combine(0, 0, 0), 0u);
}

TEST_F(Mcap, WhatIsWrittenReadsBackInOrder) {
  const std::string p = write_sample();
  const mcap::File f = mcap::read_file(p);
  EXPECT_EQ(f.library, "vcm");
  ASSERT_EQ(f.schemas.size(), 1u);
  EXPECT_EQ(f.schemas.at(1).name, "vcm.X");
  ASSERT_EQ(f.channels.size(), 2u);
  ASSERT_NE(f.channel("/b"), nullptr);
  EXPECT_EQ(f.channel("/b")->metadata.at("k"), "v");
  ASSERT_EQ(f.metadata.size(), 1u);
  EXPECT_EQ(f.metadata[0].second.at("b"), "two");
  ASSERT_EQ(f.messages.size(), 3000u);
  uint32_t seq_a = 0, seq_b = 0;
  for (int i = 0; i < 3000; ++i) {
    const mcap::Message& m = f.messages[static_cast<size_t>(i)];
    EXPECT_EQ(m.data, "{\"i\":" + std::to_string(i) + "}");
    EXPECT_EQ(m.log_time, 1000u * i);
    EXPECT_EQ(m.publish_time, 1000u * i + 1);
    EXPECT_EQ(m.sequence, i % 3 == 0 ? seq_b++ : seq_a++);
  }
  // The file ends with the footer and the magic; the footer points at the summary.
  const std::string bytes = slurp(p);
  ASSERT_GT(bytes.size(), 37u);
  EXPECT_EQ(bytes.substr(bytes.size() - 8), std::string("\x89MCAP0\r\n", 8));
  const size_t foot = bytes.size() - 8 - 29;
  EXPECT_EQ(bytes[foot], '\x02');
  const uint64_t summary_start = u64_at(bytes, foot + 9);
  ASSERT_LT(summary_start, foot);
  EXPECT_EQ(bytes[summary_start], '\x03');  // the summary begins with the schemas
}

TEST_F(Mcap, TruncatedFilesAreRefusedWithTheFileAndOffset) {
  const std::string bytes = slurp(write_sample());
  for (size_t cut : {size_t{4}, size_t{20}, bytes.size() / 3, bytes.size() / 2, bytes.size() - 40,
                     bytes.size() - 1}) {
    const fs::path p = dir_ / ("cut" + std::to_string(cut) + ".mcap");
    spit(p, bytes.substr(0, cut));
    try {
      mcap::read_file(p.string());
      ADD_FAILURE() << "a file cut at " << cut << " of " << bytes.size() << " was read";
    } catch (const vcm::ConfigError& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find(p.string()), std::string::npos) << w;
      EXPECT_NE(w.find("offset"), std::string::npos) << w;
    }
  }
}

TEST_F(Mcap, CorruptedBytesAreCaughtByTheCrcs) {
  const std::string bytes = slurp(write_sample());
  // A byte inside a message's JSON, in the middle of the data section.
  const size_t at = bytes.find("{\"i\":1500}");
  ASSERT_NE(at, std::string::npos);
  std::string bad = bytes;
  bad[at + 6] = '7';
  spit(dir_ / "bad.mcap", bad);
  try {
    mcap::read_file((dir_ / "bad.mcap").string());
    ADD_FAILURE() << "a corrupted chunk was read";
  } catch (const vcm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("CRC"), std::string::npos) << e.what();
  }
  EXPECT_THROW(mcap::read_file((dir_ / "missing.mcap").string()), vcm::ConfigError);
  spit(dir_ / "text.mcap", "not an mcap file at all, but long enough to have a magic");
  EXPECT_THROW(mcap::read_file((dir_ / "text.mcap").string()), vcm::ConfigError);
}

// The same messages recorded by the recorder's thread and in the caller's thread, and with a
// queue so short that the caller waits: the same messages, in the same order, with the same
// times and bytes, and the same metadata (the records of a channel may sit elsewhere).
TEST_F(Mcap, TheRecordersThreadWritesWhatTheCallersThreadWrites) {
  auto record = [&](const std::string& name, bool thread, size_t queue) {
    vcm::drivers::RecorderOptions o;
    o.foxglove_schema_dir = VCM_SOURCE_DIR "/config/mcap";
    o.chunk_size_bytes = 4096;
    o.thread = thread;
    o.queue_messages = queue;
    const std::string p = (dir_ / name).string();
    vcm::drivers::Recorder r(p, o);
    r.metadata("vcm.recording", {{"k", "v"}});
    const uint16_t ch = r.channel("/vcm/log", "foxglove.Log");
    for (int i = 0; i < 5000; ++i) {
      r.set_step_time(0.01 * i);
      vcm::ImuReading m;
      m.t = 0.01 * i - 0.002;
      m.yaw_rate = std::sin(0.001 * i);
      r.record(m);
      r.record(vcm::EncoderReading{0.01 * i, i, -i});
      if (i % 100 == 0) r.write(ch, 0.01 * i, 0.01 * i, R"({"message":"step"})");
    }
    r.close();
    EXPECT_EQ(r.message_count(), 10050u);
    if (queue == 1) {
      EXPECT_GT(r.waits(), 0u);
    }
    return mcap::read_file(p);
  };
  auto messages = [](const mcap::File& f) {
    std::vector<std::string> out;
    for (const mcap::Message& m : f.messages) {
      out.push_back(f.channels.at(m.channel_id).topic + " " + std::to_string(m.sequence) + " " +
                    std::to_string(m.log_time) + " " + std::to_string(m.publish_time) + " " +
                    m.data);
    }
    return out;
  };
  const mcap::File sync = record("sync.mcap", false, 1 << 16);
  ASSERT_EQ(sync.messages.size(), 10050u);
  for (const auto& [name, queue] : {std::pair<const char*, size_t>{"thread.mcap", 1 << 16},
                                    std::pair<const char*, size_t>{"short_queue.mcap", 1}}) {
    const mcap::File f = record(name, true, queue);
    EXPECT_TRUE(messages(f) == messages(sync)) << name;
    EXPECT_TRUE(f.metadata == sync.metadata) << name;
  }
}

// A write error on the recorder's thread is not lost: close() throws it, naming the file, and
// so does the sync recorder at the write.
TEST_F(Mcap, AWriteErrorOnTheRecordersThreadIsThrownByClose) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  for (bool thread : {true, false}) {
    vcm::drivers::RecorderOptions o;
    o.foxglove_schema_dir = VCM_SOURCE_DIR "/config/mcap";
    o.chunk_size_bytes = 1024;
    o.thread = thread;
    bool thrown = false;
    try {
      vcm::drivers::Recorder r("/dev/full", o);
      for (int i = 0; i < 20000; ++i) r.record(vcm::EncoderReading{0.01 * i, i, i});
      r.close();
    } catch (const std::runtime_error& e) {
      thrown = true;
      EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(thrown) << "thread " << thread;
  }
}

TEST(RecordingCodec, DeviceMessagesRoundTripExactly) {
  vcm::ImuReading m;
  m.t = 0.1 + 0.2;  // not 0.3
  m.yaw_rate = 1.0 / 3.0;
  m.roll = -std::numeric_limits<double>::denorm_min();
  m.pitch = 1e-300;
  m.six_axis = true;
  m.roll_rate = std::nextafter(1.0, 2.0);
  m.pitch_rate = -0.0;
  m.accel_x = 9.80665;
  m.accel_y = std::numeric_limits<double>::quiet_NaN();
  m.accel_z = 123456789.123456789;
  const vcm::ImuReading r = vcm::drivers::imu_reading_from_json(vcm::drivers::to_json(m));
  EXPECT_EQ(std::memcmp(&r.t, &m.t, sizeof m.t), 0);
  EXPECT_EQ(r.yaw_rate, m.yaw_rate);
  EXPECT_EQ(r.roll, m.roll);
  EXPECT_EQ(r.pitch, m.pitch);
  EXPECT_TRUE(r.six_axis);
  EXPECT_EQ(r.roll_rate, m.roll_rate);
  EXPECT_TRUE(std::signbit(r.pitch_rate));
  EXPECT_EQ(r.accel_x, m.accel_x);
  EXPECT_TRUE(std::isnan(r.accel_y));  // written as null
  EXPECT_EQ(r.accel_z, m.accel_z);

  vcm::EncoderReading e{12.345, -(int64_t{1} << 40), 7};
  const vcm::EncoderReading re = vcm::drivers::encoder_reading_from_json(vcm::drivers::to_json(e));
  EXPECT_EQ(re.t, e.t);
  EXPECT_EQ(re.left_counts, e.left_counts);
  EXPECT_EQ(re.right_counts, e.right_counts);

  vcm::GnssFix g;
  g.t = 3.7;
  g.kind = vcm::FixKind::kRtkFloat;
  g.x = 101.25;
  g.y = -3.0e-17;
  g.sigma_m = 0.3;
  g.has_velocity = true;
  g.speed_mps = 4.9;
  g.course = -3.14159;
  const vcm::GnssFix rg = vcm::drivers::gnss_fix_from_json(vcm::drivers::to_json(g));
  EXPECT_EQ(rg.kind, g.kind);
  EXPECT_EQ(rg.y, g.y);
  EXPECT_EQ(rg.course, g.course);
  EXPECT_TRUE(rg.has_velocity);

  vcm::drivers::DbwFeedback f;
  f.t = 1.5;
  f.gear = vcm::Gear::kReverse;
  f.ok = false;
  f.fault = "command timeout";
  const vcm::drivers::DbwFeedback rf =
      vcm::drivers::dbw_feedback_from_json(vcm::drivers::to_json(f));
  EXPECT_EQ(rf.gear, vcm::Gear::kReverse);
  EXPECT_FALSE(rf.ok);
  EXPECT_EQ(rf.fault, "command timeout");

  EXPECT_THROW(vcm::drivers::imu_reading_from_json(R"({"t": 1})"), std::invalid_argument);
  EXPECT_THROW(vcm::drivers::gnss_fix_from_json("[1,2]"), std::invalid_argument);
}

}  // namespace
