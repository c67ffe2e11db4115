// SPDX-License-Identifier: MIT
#include "config/config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "temp_path.hpp"

namespace glossy::config {
namespace {

using glossy::testing::TempPath;

LoadResult Load(std::vector<std::string> overrides, std::string file = "") {
  return LoadConfig({std::move(file), std::move(overrides)});
}

// Writes `text` to a fresh file in the test's temporary directory.
std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = TempPath("config_test_" + name);
  std::ofstream(path) << text;
  return path.string();
}

bool HasError(const LoadResult& r, const std::string& path, const std::string& fragment) {
  for (const ConfigError& e : r.errors) {
    if (e.path == path && e.message.find(fragment) != std::string::npos) return true;
  }
  return false;
}

TEST(Config, DefaultHoldsTableIII) {
  const LoadResult r = Load({});
  ASSERT_TRUE(r.ok()) << r.Message();
  const Config& c = *r.config;
  EXPECT_DOUBLE_EQ(c.map.volume_max_m[0] - c.map.volume_min_m[0], 10.0);
  EXPECT_DOUBLE_EQ(c.map.volume_max_m[1] - c.map.volume_min_m[1], 10.0);
  EXPECT_DOUBLE_EQ(c.map.volume_max_m[2] - c.map.volume_min_m[2], 3.75);
  EXPECT_EQ(c.map.initial_free_space_m, (Vec3{3.0, 3.0, 4.0}));
  EXPECT_DOUBLE_EQ(c.map.voxel_resolution_m, 0.15);
  EXPECT_DOUBLE_EQ(c.planner.rrt_extension_m, 1.5);
  EXPECT_EQ(c.saliency.dictionary_size, 50u);
  EXPECT_EQ(c.capacities.scans_per_submap, 100u);
  EXPECT_EQ(c.policy.revisit_candidates, 3u);
  // D(Σ_allow) is calibrated (docs/policy.md); Table III's 10⁻¹ stays selectable.
  EXPECT_DOUBLE_EQ(c.policy.allowed_d_opt, 0.001);
  EXPECT_DOUBLE_EQ(c.policy.alpha, 0.6);
  EXPECT_DOUBLE_EQ(c.planner.virtual_velocity_mps, 0.5);
  EXPECT_EQ(c.slam.odometry_xyh_variance, (Vec3{4.14e-3, 4.14e-3, 0.027e-3}));
  EXPECT_EQ(c.slam.absolute_zpr_variance, (Vec3{1e-5, 0.001e-5, 0.001e-5}));
  EXPECT_EQ(c.web.bind_address, "127.0.0.1");
  EXPECT_EQ(c.policy.method, PolicyMethod::kOurs);
}

TEST(Config, DefaultFileHasEveryFieldAndNothingElse) {
  const nlohmann::json j = nlohmann::json::parse(DefaultConfigJson());
  // Leaves are everything that is not an object (arrays are one field).
  std::size_t leaves = 0;
  std::function<void(const nlohmann::json&)> count = [&](const nlohmann::json& node) {
    for (const auto& item : node.items()) {
      if (item.value().is_object())
        count(item.value());
      else
        ++leaves;
    }
  };
  count(j);
  EXPECT_EQ(leaves, FieldPaths().size());
  for (const std::string& path : FieldPaths()) {
    std::string pointer = "/" + path;
    std::replace(pointer.begin(), pointer.end(), '.', '/');
    EXPECT_TRUE(j.contains(nlohmann::json::json_pointer(pointer))) << path;
  }
}

TEST(Config, SetOverridesTypedValuesAndBareStrings) {
  const LoadResult r =
      Load({"memory.budget_bytes=1000", "policy.method=no_revisit", "map.volume_min_m=[-1,-2,-3]",
            "web.enabled=false", "hal.world_file=my world.json"});
  ASSERT_TRUE(r.ok()) << r.Message();
  EXPECT_EQ(r.config->memory.budget_bytes, 1000u);
  EXPECT_EQ(r.config->policy.method, PolicyMethod::kNoRevisit);
  EXPECT_EQ(r.config->map.volume_min_m, (Vec3{-1, -2, -3}));
  EXPECT_FALSE(r.config->web.enabled);
  EXPECT_EQ(r.config->hal.world_file, "my world.json");
}

TEST(Config, LaterOverridesWin) {
  const LoadResult r = Load({"hal.seed=1", "hal.seed=7"});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.config->hal.seed, 7u);
}

TEST(Config, EveryBadFieldIsReportedWithItsPathInOneResult) {
  const LoadResult r =
      Load({"map.voxel_resolution_m=-1", "capacities.max_submaps=\"many\"",
            "map.volume_max_m=[1,2]", "policy.alpha=1.5", "web.enabled=3", "policy.method=greedy",
            "queues.sonar_depth=0", "hal.seed=-4", "bogus.field=1"});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "map.voxel_resolution_m", "out of range")) << r.Message();
  EXPECT_TRUE(HasError(r, "map.voxel_resolution_m", "from --set")) << r.Message();
  EXPECT_TRUE(HasError(r, "capacities.max_submaps", "expected a non-negative integer, got string"))
      << r.Message();
  EXPECT_TRUE(HasError(r, "map.volume_max_m", "array of 3 numbers")) << r.Message();
  EXPECT_TRUE(HasError(r, "policy.alpha", "out of range [0, 1]")) << r.Message();
  EXPECT_TRUE(HasError(r, "web.enabled", "expected true or false")) << r.Message();
  EXPECT_TRUE(HasError(r, "policy.method", "expected one of ours, no_revisit")) << r.Message();
  EXPECT_TRUE(HasError(r, "queues.sonar_depth", "out of range [1, 65536]")) << r.Message();
  EXPECT_TRUE(HasError(r, "hal.seed", "at least 0")) << r.Message();
  EXPECT_TRUE(HasError(r, "bogus.field", "unknown key")) << r.Message();
  EXPECT_EQ(r.errors.size(), 9u) << r.Message();
  // The message lists them all, one per line, each line starting with its path.
  std::istringstream lines(r.Message());
  std::size_t count = 0;
  for (std::string line; std::getline(lines, line); ++count) {
    ASSERT_LT(count, r.errors.size());
    EXPECT_EQ(line.rfind(r.errors[count].path + ": ", 0), 0u) << line;
  }
  EXPECT_EQ(count, r.errors.size());
}

TEST(Config, FileIsMergedOverDefaultsAndUnknownKeysAreNamed) {
  const std::string good =
      WriteTemp("good.json", R"({"hal": {"seed": 42}, "web": {"port": 9000}})");
  const LoadResult ok = Load({}, good);
  ASSERT_TRUE(ok.ok()) << ok.Message();
  EXPECT_EQ(ok.config->hal.seed, 42u);
  EXPECT_EQ(ok.config->web.port, 9000u);
  EXPECT_EQ(ok.config->map.voxel_resolution_m, 0.15) << "absent keys keep their defaults";

  const std::string bad = WriteTemp(
      "bad.json", R"({"hal": {"sead": 42}, "webb": {}, "map": {"voxel_resolution_m": "fine"},
                      "memory": 5})");
  const LoadResult r = Load({}, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "hal.sead", "unknown key (from " + bad)) << r.Message();
  EXPECT_TRUE(HasError(r, "webb", "unknown key")) << r.Message();
  EXPECT_TRUE(HasError(r, "memory", "expected an object")) << r.Message();
  EXPECT_TRUE(HasError(r, "map.voxel_resolution_m", "expected a number"))
      << r.Message() << "\nkey errors must not hide value errors";
}

TEST(Config, DottedKeysInAFileAreRefused) {
  const std::string bad =
      WriteTemp("dotted.json", R"({"memory.budget_bytes": 1, "hal": {"seed.x": 2}})");
  const LoadResult r = Load({}, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "memory.budget_bytes", "may not contain '.'")) << r.Message();
  EXPECT_TRUE(HasError(r, "hal.seed.x", "may not contain '.'")) << r.Message();
}

TEST(Config, InvalidUtf8IsAnErrorNotACrash) {
  const LoadResult r = Load({"hal.world_file=\xff\xfe", "hal.seed=\xff"});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "hal.world_file", "not valid UTF-8")) << r.Message();
  EXPECT_TRUE(HasError(r, "hal.seed", "not valid UTF-8")) << r.Message();
  const std::string file = WriteTemp("utf8.json", "{\"hal\": {\"world_file\": \"\xff\"}}");
  const LoadResult f = Load({}, file);
  EXPECT_FALSE(f.ok()) << "nlohmann rejects invalid UTF-8 while parsing";
}

TEST(Config, ADirectoryIsNotAConfigFile) {
  const LoadResult r = Load({}, std::filesystem::temp_directory_path().string());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("is a directory, not a configuration file"), std::string::npos)
      << r.Message();
}

// Issue 17: inputs that crashed the loader or were silently taken.
TEST(Config, HostileJsonIsALocatedError) {
  // 100,000 levels of '[' overflowed the stack while the error message was built.
  LoadResult r = Load({}, WriteTemp("deep.json", std::string(100000, '[')));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("deep.json:1:65"), std::string::npos) << r.Message();
  EXPECT_NE(r.Message().find("nested deeper than 64 levels"), std::string::npos) << r.Message();
  // Numbers beyond a double aborted with nlohmann's out_of_range.
  r = Load({}, WriteTemp("overflow.json", "{\"memory\": {\"budget_bytes\": 1e999}}"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("overflow.json:1:"), std::string::npos) << r.Message();
  EXPECT_NE(r.Message().find("number overflow parsing '1e999'"), std::string::npos);
  r = Load({}, WriteTemp("digits.json", "{\"hal\": {\"seed\": " + std::string(400, '9') + "}}"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("number overflow"), std::string::npos) << r.Message();
  // A repeated key took the last value silently.
  r = Load({}, WriteTemp("dup.json", R"({"hal": {"seed": 1, "seed": 2}})"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("duplicate key \"seed\" in the object at .hal"), std::string::npos)
      << r.Message();
  // --set values go through the same checks.
  r = Load({"map.volume_min_m=" + std::string(100, '[') + std::string(100, ']')});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("nested deeper"), std::string::npos) << r.Message();
  // A --set number beyond a double is that error, not a bare word.
  r = Load({"memory.budget_bytes=1e999"});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "memory.budget_bytes", "number overflow parsing '1e999' (from --set)"))
      << r.Message();
  // A bare word is still a string (an address is not a malformed number).
  EXPECT_TRUE(Load({"web.bind_address=127.0.0.1"}).ok());
  // An unknown key is quoted cut, not in full.
  r = Load({}, WriteTemp("longkey.json", "{\"" + std::string(1'000'000, 'k') + "\": 1}"));
  ASSERT_FALSE(r.ok());
  EXPECT_LT(r.Message().size(), 300U);
  EXPECT_NE(r.Message().find("... (1000000 bytes)"), std::string::npos) << r.Message();
  // Non-regular files are refused without being read.
  r = Load({}, "/dev/zero");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("is a character device"), std::string::npos) << r.Message();
}

TEST(Config, AVolumeBeyondOctomapKeysIsRefused) {
  // +-327.68 m is what 16-bit keys reach at 1 cm.
  LoadResult r = Load({"map.voxel_resolution_m=0.01", "map.volume_min_m=[-400, -5, -1]",
                       "map.volume_max_m=[5, 5, 3]"});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "map.volume_min_m[0]", "exceeds what OctoMap's 16-bit keys reach"))
      << r.Message();
  r = Load({"map.voxel_resolution_m=0.01", "map.volume_min_m=[-300, -5, -1]",
            "map.volume_max_m=[300, 5, 3]"});
  EXPECT_TRUE(r.ok()) << r.Message();
}

TEST(Config, ArrayElementErrorsNameTheirSource) {
  const LoadResult r = Load({"map.volume_min_m=[0, 1e9, 0]"});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "map.volume_min_m[1]", "(from --set)")) << r.Message();
}

TEST(Config, WrongTypeInAFileNamesFileAndPath) {
  const std::string bad = WriteTemp("type.json", R"({"map": {"voxel_resolution_m": "fine"}})");
  const LoadResult r = Load({}, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(
      HasError(r, "map.voxel_resolution_m", "expected a number, got string \"fine\" (from " + bad))
      << r.Message();
}

TEST(Config, InvalidJsonGivesLineAndColumn) {
  const std::string bad = WriteTemp("syntax.json", "{\n  \"hal\": {\n    \"seed\": 4,,\n  }\n}\n");
  const LoadResult r = Load({}, bad);
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].path, bad + ":3:15") << r.Message();
  EXPECT_NE(r.errors[0].message.find("invalid JSON"), std::string::npos);
}

TEST(Config, MissingFileIsNamed) {
  const LoadResult r = Load({}, "/nonexistent/glossy.json");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "/nonexistent/glossy.json", "cannot open"));
}

TEST(Config, NonObjectTopLevelIsRefused) {
  const LoadResult r = Load({}, WriteTemp("array.json", "[1, 2]"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.Message().find("top level must be a JSON object"), std::string::npos);
}

TEST(Config, CrossFieldChecks) {
  const LoadResult r = Load({"map.volume_min_m=[0,0,0]", "map.volume_max_m=[1,-1,1]",
                             "capacities.max_factors=10", "web.bind_address=localhost:80"});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(HasError(r, "map.volume_max_m[1]", "must exceed map.volume_min_m[1]")) << r.Message();
  EXPECT_TRUE(HasError(r, "capacities.max_factors", "fewer than the 401")) << r.Message();
  EXPECT_TRUE(HasError(r, "web.bind_address", "not an IPv4 or IPv6")) << r.Message();
  const LoadResult replay = Load({"hal.backend=replay"});
  EXPECT_TRUE(HasError(replay, "hal.replay_file", "must name a log")) << replay.Message();
}

TEST(Config, SetSyntaxErrors) {
  const LoadResult r = Load({"memory.budget_bytes", "=3"});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.errors.size(), 2u);
  EXPECT_TRUE(HasError(r, "memory.budget_bytes", "expects path=value"));
}

TEST(Config, JsonRoundTripAndHash) {
  const LoadResult a = Load({});
  ASSERT_TRUE(a.ok());
  const std::string file = WriteTemp("roundtrip.json", ToJsonString(*a.config));
  const LoadResult b = Load({}, file);
  ASSERT_TRUE(b.ok()) << b.Message();
  EXPECT_EQ(ToJsonString(*b.config), ToJsonString(*a.config));
  EXPECT_EQ(ConfigHash(*a.config), ConfigHash(*b.config));
  const LoadResult c = Load({"hal.seed=2"});
  EXPECT_NE(ConfigHash(*c.config), ConfigHash(*a.config));
}

TEST(Config, IntegralFloatsAreAcceptedForIntegers) {
  const LoadResult r = Load({"memory.budget_bytes=1e9"});
  ASSERT_TRUE(r.ok()) << r.Message();
  EXPECT_EQ(r.config->memory.budget_bytes, 1000000000u);
  EXPECT_FALSE(Load({"memory.budget_bytes=1.5"}).ok());
}

}  // namespace
}  // namespace glossy::config

namespace glossy::config {
namespace {

TEST(Config, SchemaListsEveryFieldWithItsRange) {
  const std::vector<FieldInfo> schema = Schema();
  ASSERT_EQ(schema.size(), FieldPaths().size());
  bool found = false;
  for (const FieldInfo& f : schema) {
    if (f.path == "queues.sonar_depth") {
      found = true;
      EXPECT_EQ(f.type, "integer");
      EXPECT_EQ(f.allowed, "[1, 65536]");
    }
  }
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace glossy::config
