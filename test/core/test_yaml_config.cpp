// Tests of the YAML edge: strict key maps, typed reads, and error messages that name the file,
// the line, the key path and what would be valid.
#include "vcm/core/yaml_config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace vcm {
namespace {

std::string config_error(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ConfigError, got: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no ConfigError";
  return {};
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

const char* kScenario =
    "name: loop\n"             // 1
    "mission:\n"               // 2
    "  speed_mps: 4.5\n"       // 3
    "  laps: 3\n"              // 4
    "  loop: true\n"           // 5
    "  behavior: waypoints\n"  // 6
    "  sped_kmh: 3\n";         // 7

TEST(YamlMap, TypedGetsReadPresentKeysAndLeaveAbsentOnes) {
  const YAML::Node root = load_yaml_string(kScenario, "scn.yaml");
  YamlMap m(root["mission"], "scn.yaml", "mission");
  double speed = 0.0, tol = 2.0;
  int laps = 0;
  bool loop = false;
  std::string behavior;
  m.get("speed_mps", &speed);
  m.get("laps", &laps);
  m.get("loop", &loop);
  m.get("behavior", &behavior);
  m.get("goal_tolerance_m", &tol);  // absent: unchanged
  EXPECT_EQ(speed, 4.5);
  EXPECT_EQ(laps, 3);
  EXPECT_TRUE(loop);
  EXPECT_EQ(behavior, "waypoints");
  EXPECT_EQ(tol, 2.0);
  EXPECT_TRUE(m.has("laps"));
  EXPECT_FALSE(m.has("goal_tolerance_m"));
  EXPECT_EQ(m.child_path("laps"), "mission.laps");
  EXPECT_TRUE(m.take("sped_kmh").IsDefined());
  EXPECT_FALSE(m.take("nothing").IsDefined());
  EXPECT_NO_THROW(m.finish());  // every key read
}

TEST(YamlMap, UnknownKeyNamesFileLineKeyPathAndValidKeys) {
  const YAML::Node root = load_yaml_string(kScenario, "scn.yaml");
  YamlMap m(root["mission"], "scn.yaml", "mission");
  double speed = 0.0;
  int laps = 0;
  bool loop = false;
  std::string behavior;
  m.get("speed_mps", &speed);
  m.get("laps", &laps);
  m.get("loop", &loop);
  m.get("behavior", &behavior);
  const std::string msg = config_error([&] { m.finish(); });
  EXPECT_TRUE(has(msg, "scn.yaml:7:")) << msg;
  EXPECT_TRUE(has(msg, "mission.sped_kmh")) << msg;
  for (const char* valid : {"speed_mps", "laps", "loop", "behavior"}) {
    EXPECT_TRUE(has(msg, valid)) << "valid key " << valid << " not named: " << msg;
  }
}

TEST(YamlMap, UnknownKeyAtTopLevel) {
  const YAML::Node root = load_yaml_string("seed: 3\nsede: 4\n", "top.yaml");
  YamlMap m(root, "top.yaml", "");
  int seed = 0;
  m.get("seed", &seed);
  const std::string msg = config_error([&] { m.finish(); });
  EXPECT_TRUE(has(msg, "top.yaml:2:")) << msg;
  EXPECT_TRUE(has(msg, "sede")) << msg;
  EXPECT_TRUE(has(msg, "seed")) << msg;
}

TEST(YamlMap, WrongTypeNamesTheKeyAndLine) {
  const YAML::Node root = load_yaml_string(
      "mission:\n  speed_mps: fast\n  laps: 2.5\n  loop: maybe\n"
      "  behavior: [a, b]\n",
      "scn.yaml");
  YamlMap m(root["mission"], "scn.yaml", "mission");
  double d = 1.0;
  int i = 1;
  bool b = false;
  std::string s;
  std::string msg = config_error([&] { m.get("speed_mps", &d); });
  EXPECT_TRUE(has(msg, "scn.yaml:2:")) << msg;
  EXPECT_TRUE(has(msg, "mission.speed_mps")) << msg;
  msg = config_error([&] { m.get("laps", &i); });
  EXPECT_TRUE(has(msg, "scn.yaml:3:")) << msg;
  EXPECT_TRUE(has(msg, "mission.laps")) << msg;
  msg = config_error([&] { m.get("loop", &b); });
  EXPECT_TRUE(has(msg, "scn.yaml:4:")) << msg;
  EXPECT_TRUE(has(msg, "mission.loop")) << msg;
  msg = config_error([&] { m.get("behavior", &s); });
  EXPECT_TRUE(has(msg, "scn.yaml:5:")) << msg;
  EXPECT_TRUE(has(msg, "mission.behavior")) << msg;
  EXPECT_EQ(d, 1.0);  // unchanged on error
  EXPECT_EQ(i, 1);
}

TEST(YamlMap, RequiredKeyAndNonMapNode) {
  const YAML::Node root = load_yaml_string("start:\n  x: 1\n  y: 2\nname: [1]\n", "s.yaml");
  YamlMap start(root["start"], "s.yaml", "start");
  EXPECT_EQ(start.take_required("x").as<double>(), 1.0);
  const std::string msg = config_error([&] { start.take_required("yaw_deg"); });
  EXPECT_TRUE(has(msg, "s.yaml:2:")) << msg;
  EXPECT_TRUE(has(msg, "yaw_deg")) << msg;
  // A scalar or a list where a map is expected.
  const YAML::Node scalar = load_yaml_string("start: 5\n", "s.yaml");
  const std::string m2 = config_error([&] { YamlMap(scalar["start"], "s.yaml", "start"); });
  EXPECT_TRUE(has(m2, "s.yaml:1:")) << m2;
  EXPECT_TRUE(has(m2, "start")) << m2;
  EXPECT_FALSE(config_error([&] { YamlMap(root["name"], "s.yaml", "name"); }).empty());
  // A null node (an empty key) is an empty map.
  const YAML::Node empty = load_yaml_string("start:\n", "s.yaml");
  YamlMap e(empty["start"], "s.yaml", "start");
  double x = 7.0;
  e.get("x", &x);
  EXPECT_EQ(x, 7.0);
  EXPECT_NO_THROW(e.finish());
}

TEST(YamlScalars, ListsAndPoints) {
  const YAML::Node n = load_yaml_string(
      "size_m: [400, 300]\nwps: [[1, 2], [3.5, -4]]\nbad: [[1, 2], [3]]\nbadnum: [1, x]\n",
      "w.yaml");
  EXPECT_EQ(yaml_vec2(n["size_m"], "w.yaml", "size_m"), Vec2(400, 300));
  const std::vector<Vec2> p = yaml_points(n["wps"], "w.yaml", "wps");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[1], Vec2(3.5, -4));
  EXPECT_EQ(yaml_doubles(n["size_m"], "w.yaml", "size_m"), (std::vector<double>{400, 300}));
  std::string msg = config_error([&] { yaml_points(n["bad"], "w.yaml", "bad"); });
  EXPECT_TRUE(has(msg, "w.yaml:3:")) << msg;
  EXPECT_TRUE(has(msg, "bad[1]")) << msg;
  msg = config_error([&] { yaml_doubles(n["badnum"], "w.yaml", "badnum"); });
  EXPECT_TRUE(has(msg, "w.yaml:4:")) << msg;
  EXPECT_TRUE(has(msg, "badnum[1]")) << msg;
  msg = config_error([&] { yaml_doubles(n["size_m"], "w.yaml", "size_m", 3); });
  EXPECT_TRUE(has(msg, "size_m")) << msg;
  msg = config_error([&] { yaml_vec2(n["wps"], "w.yaml", "wps"); });  // a list of lists
  EXPECT_TRUE(has(msg, "wps")) << msg;
  EXPECT_EQ(yaml_double(n["size_m"][0], "w.yaml", "size_m[0]"), 400.0);
  EXPECT_EQ(yaml_int(n["size_m"][1], "w.yaml", "size_m[1]"), 300);
  EXPECT_EQ(yaml_string(n["badnum"][1], "w.yaml", "badnum[1]"), "x");
}

TEST(YamlWhere, FormatsFileLineColumnAndPath) {
  const YAML::Node n = load_yaml_string("a: 1\nb:\n  c: 2\n", "f.yaml");
  EXPECT_EQ(yaml_where(n["b"]["c"], "f.yaml", "b.c"), "f.yaml:3:6: b.c");
}

TEST(LoadYaml, SyntaxErrorNamesFileAndLine) {
  const std::string msg =
      config_error([] { load_yaml_string("a: 1\nb: 2\nc: d: e\n", "broken.yaml"); });
  EXPECT_TRUE(has(msg, "broken.yaml:3:")) << msg;
  const std::string path = ::testing::TempDir() + "/vcm_broken.yaml";
  std::ofstream(path) << "a: 1\nlist: [1, 2\n";
  const std::string m2 = config_error([&] { load_yaml_file(path); });
  EXPECT_TRUE(has(m2, path + ":")) << m2;
}

TEST(LoadYaml, MissingFileNamesIt) {
  const std::string path = ::testing::TempDir() + "/vcm_does_not_exist.yaml";
  const std::string msg = config_error([&] { load_yaml_file(path); });
  EXPECT_TRUE(has(msg, path)) << msg;
}

TEST(LoadYaml, ReadsAFile) {
  const std::string path = ::testing::TempDir() + "/vcm_ok.yaml";
  std::ofstream(path) << "seed: 7\nname: jungle_loop\n";
  const YAML::Node n = load_yaml_file(path);
  EXPECT_EQ(yaml_int(n["seed"], path, "seed"), 7);
  EXPECT_EQ(yaml_string(n["name"], path, "name"), "jungle_loop");
}

}  // namespace
struct Opts {
  double gain = 1.0;
  void validate() const {
    if (!(gain > 0.0))
      throw std::invalid_argument("Opts.gain must be > 0, got " + std::to_string(gain));
  }
};

TEST(ValidationError, PointsAtTheKeyTheMessageNames) {
  const YAML::Node root = load_yaml_string("a: 1\nsection:\n  other: 2\n  gain: -1\n", "o.yaml");
  Opts o;
  o.gain = -1.0;
  try {
    validate_from_yaml(o, root["section"], "o.yaml", "section");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("o.yaml:4:", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("section.gain: Opts.gain must be > 0"), std::string::npos)
        << e.what();
  }
}

TEST(ValidationError, NamesTheFileWhenTheFieldIsNotAKeyThere) {
  const YAML::Node root = load_yaml_string("other: 2\n", "o.yaml");  // gain from elsewhere
  const ConfigError e =
      validation_error(std::invalid_argument("Opts.gain must be > 0"), root, "o.yaml");
  EXPECT_EQ(std::string(e.what()), "o.yaml: Opts.gain must be > 0");
}

TEST(ValidationError, PointsAtTheKeyOfACheckFieldsMessage) {
  // check::Fields writes "Type.field: what": the colon is not part of the key.
  const YAML::Node root = load_yaml_string("a: 1\ngain: -1\n", "o.yaml");
  const ConfigError e =
      validation_error(std::invalid_argument("Opts.gain: must be > 0"), root, "o.yaml");
  EXPECT_EQ(std::string(e.what()).rfind("o.yaml:2:", 0), 0u) << e.what();
  EXPECT_NE(std::string(e.what()).find("gain: Opts.gain: must be > 0"), std::string::npos)
      << e.what();
}

TEST(ValidationError, ValidOptionsPass) {
  EXPECT_NO_THROW(validate_from_yaml(Opts{}, load_yaml_string("gain: 1\n", "o.yaml"), "o.yaml"));
}

}  // namespace vcm
