#include "vcm/ocu/protocol.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "vcm/ocu/link_model.hpp"

namespace vcm::ocu::protocol {
namespace {

TEST(OcuProtocol, Base64MatchesRfc4648) {
  auto b = [](const std::string& s) {
    return base64(reinterpret_cast<const uint8_t*>(s.data()), s.size());
  };
  EXPECT_EQ(b(""), "");
  EXPECT_EQ(b("f"), "Zg==");
  EXPECT_EQ(b("fo"), "Zm8=");
  EXPECT_EQ(b("foo"), "Zm9v");
  EXPECT_EQ(b("foobar"), "Zm9vYmFy");
}

TEST(OcuProtocol, MessageHeaderIsLittleEndian) {
  uint8_t h[13];
  message_header(0x04030201u, 0x0c0b0a0908070605ull, h);
  EXPECT_EQ(h[0], 1);
  for (int i = 1; i < 13; ++i) EXPECT_EQ(h[i], i) << i;
}

TEST(OcuProtocol, AdvertiseListsTheSixChannelsWithSchemas) {
  const auto j = nlohmann::json::parse(advertise());
  ASSERT_EQ(j["channels"].size(), 6u);
  for (const auto& c : j["channels"]) {
    EXPECT_EQ(c["encoding"], "json");
    EXPECT_EQ(nlohmann::json::parse(c["schema"].get<std::string>())["type"], "object");
  }
  EXPECT_EQ(j["channels"][0]["topic"], "/vcm/state");
  EXPECT_EQ(j["channels"][2]["schemaName"], "foxglove.CompressedImage");
  EXPECT_EQ(j["channels"][5]["topic"], "/vcm/payload");
  EXPECT_EQ(j["channels"][5]["schemaName"], "vcm.Payload");
}

TEST(OcuProtocol, PayloadCommandsAreCheckedForForm) {
  PayloadCommand c;
  std::string err;
  ASSERT_TRUE(parse_payload_command(R"({"pan_deg":30,"tilt_deg":-10,"rate_dps":45})", &c, &err))
      << err;
  EXPECT_EQ(c.kind, "pan_tilt");
  EXPECT_NEAR(c.pan_rad, 30.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(c.tilt_rad, -10.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(c.rate_rad_s, 45.0 * M_PI / 180.0, 1e-12);
  ASSERT_TRUE(parse_payload_command(R"({"load":"mast_light","on":false})", &c, &err));
  EXPECT_EQ(c.kind, "load");
  EXPECT_EQ(c.load, "mast_light");
  EXPECT_FALSE(c.on);
  ASSERT_TRUE(parse_payload_command(R"({"reset_fault":"winch"})", &c, &err));
  EXPECT_EQ(c.kind, "reset_fault");
  EXPECT_EQ(c.load, "winch");
  const std::pair<const char*, const char*> bad[] = {
      {R"({"pan_deg":30,"tilt_deg":0})", "exactly pan_deg, tilt_deg, rate_dps"},
      {R"({"pan_deg":"30","tilt_deg":0,"rate_dps":5})", "'pan_deg' must be a finite number"},
      {R"({"pan_deg":1e999,"tilt_deg":0,"rate_dps":5})", "malformed JSON"},
      {R"({"pan_deg":1,"tilt_deg":0,"rate_dps":5,"x":1})", "exactly pan_deg"},
      {R"({"load":"a"})", "exactly load and on"},
      {R"({"load":7,"on":true})", "'load' must be a load's name"},
      {R"({"load":"a","on":1})", "'on' must be true or false"},
      {R"({"reset_fault":""})", "'reset_fault' must be a load's name"},
      {R"({"reset_fault":"a","on":true})", "reset_fault alone"},
      {R"({"fly":true})", "expected {\"pan_deg\""},
      {R"([1])", "expected {\"pan_deg\""},
      {R"({"pan_deg")", "malformed JSON"},
  };
  for (const auto& [text, want] : bad) {
    err.clear();
    EXPECT_FALSE(parse_payload_command(text, &c, &err)) << text;
    EXPECT_EQ(err.rfind("/vcm/payload_command: ", 0), 0u) << err;
    EXPECT_NE(err.find(want), std::string::npos) << text << " -> " << err;
  }
}

TEST(OcuProtocol, PayloadStateIsInDegrees) {
  PayloadSnapshot p;
  p.t = 2.0;
  p.pan_tilt = true;
  p.pan = M_PI / 6;
  p.tilt = -M_PI / 18;
  p.cmd_pan = M_PI / 3;
  p.cmd_rate = M_PI / 6;
  p.moving = true;
  p.loads.push_back({"mast_light", false, 0.0, 5.0, true, 7.93});
  const auto j = nlohmann::json::parse(encode_payload(p, 1000.0));
  EXPECT_EQ(j["timestamp"]["sec"], 1002);
  EXPECT_TRUE(j["pan_tilt"].get<bool>());
  EXPECT_DOUBLE_EQ(j["pan_deg"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(j["tilt_deg"].get<double>(), -10.0);
  EXPECT_DOUBLE_EQ(j["cmd_pan_deg"].get<double>(), 60.0);
  EXPECT_DOUBLE_EQ(j["cmd_rate_dps"].get<double>(), 30.0);
  EXPECT_TRUE(j["moving"].get<bool>());
  ASSERT_EQ(j["loads"].size(), 1u);
  EXPECT_EQ(j["loads"][0]["name"], "mast_light");
  EXPECT_FALSE(j["loads"][0]["on"].get<bool>());
  EXPECT_TRUE(j["loads"][0]["fault"].get<bool>());
  EXPECT_DOUBLE_EQ(j["loads"][0]["fault_current_a"].get<double>(), 7.93);
  EXPECT_DOUBLE_EQ(j["loads"][0]["limit_a"].get<double>(), 5.0);
}

TEST(OcuProtocol, ClientOpsAreCheckedForForm) {
  ClientOp op;
  std::string err;
  EXPECT_TRUE(
      parse_client_op(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3}]})", &op, &err));
  ASSERT_EQ(op.subscriptions.size(), 1u);
  EXPECT_EQ(op.subscriptions[0].channel, 3u);
  EXPECT_FALSE(parse_client_op("[1,2]", &op, &err));
  EXPECT_FALSE(parse_client_op(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":3}]})",
                               &op, &err));
  EXPECT_NE(err.find("'id'"), std::string::npos) << err;
  EXPECT_FALSE(parse_client_op(R"({"op":"getParameters"})", &op, &err));
  EXPECT_NE(err.find("not served"), std::string::npos);
  EXPECT_FALSE(parse_client_op("\xff\xfe", &op, &err));
  EXPECT_EQ(err, "malformed JSON");
}

TEST(OcuProtocol, TeleopAndCommandsAreCheckedForRange) {
  double d = 9, t = 9;
  std::string err;
  EXPECT_TRUE(parse_teleop(R"({"drive":-1,"turn":0.5})", &d, &t, &err));
  EXPECT_EQ(d, -1.0);
  EXPECT_EQ(t, 0.5);
  EXPECT_FALSE(parse_teleop(R"({"drive":1.01,"turn":0})", &d, &t, &err));
  EXPECT_EQ(d, -1.0) << "a refused message changes nothing";
  EXPECT_FALSE(parse_teleop(R"({"drive":0})", &d, &t, &err));
  EXPECT_FALSE(parse_teleop(R"({"drive":0,"turn":0,"boost":1})", &d, &t, &err));
  Command c;
  EXPECT_TRUE(parse_command(R"({"mode":"TELEOP"})", &c, &err));
  EXPECT_EQ(c.mode, "TELEOP");
  EXPECT_FALSE(parse_command(R"({"mode":"ESTOP"})", &c, &err));
  EXPECT_FALSE(parse_command(R"({"estop":false})", &c, &err));
  EXPECT_FALSE(parse_command(R"({"estop":true,"mode":"AUTO"})", &c, &err));
  // Nested deeper than any message of ours: refused before it is parsed (brackets in strings
  // do not count).
  EXPECT_FALSE(parse_command(R"({"mission":{"a":[[[[[[[[[1]]]]]]]]]}})", &c, &err));
  EXPECT_NE(err.find("nested deeper than 8"), std::string::npos) << err;
  EXPECT_TRUE(parse_command(
      R"({"mission":{"behavior":"point","note":"[[[[[[[[[[","waypoints":[[1,2]]}})", &c, &err))
      << err;
  EXPECT_TRUE(parse_command(R"({"mission":{"behavior":"point","waypoints":[[1,2]]}})", &c, &err));
  EXPECT_EQ(nlohmann::json::parse(c.mission_json)["behavior"], "point");
}

TEST(OcuProtocol, GridIsMaxPooledToTheCellSize) {
  GridMap m(4, 2, 0.5, Vec2(10.0, 20.0), GridMap::kUnknown);
  m.set(0, 0, GridMap::kFree);
  m.set(3, 1, GridMap::kOccupied);
  m.set(2, 0, GridMap::kFree);
  const auto j = nlohmann::json::parse(encode_grid(m, 0.0, 0.0, 1.0));
  EXPECT_EQ(j["column_count"], 2);
  EXPECT_EQ(j["cell_size"]["x"], 1.0);
  EXPECT_EQ(j["pose"]["position"]["x"], 10.0);
  // The first 1 m block holds a free cell and unknown ones: free (0); the second an occupied
  // one: 100. Base64 of {0, 100} is "AGQ=".
  EXPECT_EQ(j["data"], "AGQ=");
}

TEST(OcuLinkModel, LatencyLossAndRangesGrowWithDistance) {
  LinkModelOptions o;
  o.station = Vec2(0.0, 0.0);
  const LinkModel lm(o);
  const LinkConditions near = lm.at(Vec2(10.0, 0.0));
  EXPECT_TRUE(near.data && near.video);
  EXPECT_EQ(near.loss, 0.0);
  const LinkConditions mid = lm.at(Vec2(1500.0, 0.0));
  EXPECT_TRUE(mid.data);
  EXPECT_FALSE(mid.video) << "video reaches 800 m";
  EXPECT_NEAR(mid.loss, 0.1, 1e-9);
  EXPECT_GT(mid.latency_s, near.latency_s);
  EXPECT_LT(mid.bandwidth_Bps, near.bandwidth_Bps);
  const LinkConditions far = lm.at(Vec2(2100.0, 0.0));
  EXPECT_FALSE(far.data) << "data reaches 2 km";
  o.video_range_m = 3000.0;
  EXPECT_THROW(LinkModel{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vcm::ocu::protocol
