// SPDX-License-Identifier: MIT
// Reading inputs as a hostile user gives them: non-regular files, sizes over the limit, JSON
// nested too deep, numbers that overflow, repeated keys.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "io/file.hpp"
#include "io/json.hpp"
#include "temp_path.hpp"

namespace glossy::io {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = testing::TempPath(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

TEST(ReadRegularFile, ReadsARegularFile) {
  const std::string path = Write("small.txt", "hello\nworld");
  Result<std::string> r = ReadRegularFile(path, 100, "test");
  ASSERT_TRUE(r.ok()) << r.status().c_str();
  EXPECT_EQ(*r, "hello\nworld");
}

TEST(ReadRegularFile, RefusesADirectoryByName) {
  const std::string dir = testing::TempPath("a_dir.pcd");
  ASSERT_EQ(::mkdir(dir.c_str(), 0700), 0);
  Result<std::string> r = ReadRegularFile(dir, 100, "point-cloud");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("is a directory, not a point-cloud file"),
            std::string_view::npos)
      << r.status().c_str();
}

TEST(ReadRegularFile, RefusesDevicesAndSymlinksToThemWithoutReading) {
  for (const char* path : {"/dev/zero", "/dev/null"}) {
    Result<std::string> r = ReadRegularFile(path, kMaxJsonFileBytes, "configuration");
    ASSERT_FALSE(r.ok()) << path;
    EXPECT_NE(r.status().message().find("character device"), std::string_view::npos)
        << r.status().c_str();
  }
  const std::string link = testing::TempPath("zero.ply");
  ASSERT_EQ(::symlink("/dev/zero", link.c_str()), 0);
  Result<std::FILE*> f = OpenRegularFile(link, kMaxGeometryFileBytes, "mesh");
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("character device"), std::string_view::npos);
}

TEST(ReadRegularFile, DoesNotBlockOnAFifoWithoutWriter) {
  const std::string fifo = testing::TempPath("pipe.json");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Result<std::string> r = ReadRegularFile(fifo, 100, "world");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("FIFO"), std::string_view::npos) << r.status().c_str();
}

TEST(ReadRegularFile, RefusesAFileOverTheLimitNamingBoth) {
  const std::string path = Write("big.txt", std::string(101, 'x'));
  Result<std::string> r = ReadRegularFile(path, 100, "test");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("101 bytes exceeds the 100-byte limit"),
            std::string_view::npos)
      << r.status().c_str();
  EXPECT_TRUE(ReadRegularFile(path, 101, "test").ok());
}

TEST(ReadRegularFile, NamesAMissingFile) {
  Result<std::string> r = ReadRegularFile("/nonexistent/x.json", 100, "world");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(r.status().message().find("/nonexistent/x.json: cannot open world file"),
            std::string_view::npos);
}

TEST(Abbreviate, CutsLongTextAndSaysHowLong) {
  EXPECT_EQ(Abbreviate("short"), "short");
  const std::string cut = Abbreviate(std::string(50'000'000, 'k'), 10);
  EXPECT_EQ(cut, "kkkkkkkkkk... (50000000 bytes)");
}

std::string ErrorOf(std::string_view text) {
  Result<nlohmann::json> r = ParseJson(text, "in.json");
  return r.ok() ? std::string("(parsed)") : std::string(r.status().message());
}

TEST(ParseJson, ParsesAnOrdinaryDocument) {
  Result<nlohmann::json> r = ParseJson(R"({"a": [1, 2.5, "x", {"b": null}], "c": true})", "x");
  ASSERT_TRUE(r.ok()) << r.status().c_str();
  EXPECT_EQ((*r)["a"][1].get<double>(), 2.5);
  EXPECT_TRUE((*r)["a"][3]["b"].is_null());
  EXPECT_EQ(r->dump(), R"({"a":[1,2.5,"x",{"b":null}],"c":true})");
}

TEST(ParseJson, RefusesDeepNestingWithItsPlace) {
  // 100,000 levels overflowed the stack before; the limit is checked before any parsing.
  EXPECT_EQ(ErrorOf(std::string(100'000, '[')),
            "in.json:1:65: JSON nested deeper than 64 levels (arrays and objects)");
  std::string ok_depth = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_EQ(ErrorOf(ok_depth), "(parsed)");
  // Brackets inside strings do not count.
  EXPECT_EQ(ErrorOf("{\"k\": \"" + std::string(1000, '[') + "\\\"\"}"), "(parsed)");
  EXPECT_EQ(ErrorOf("{\n \"a\": " + std::string(70, '{')),
            "in.json:2:70: JSON nested deeper than "
            "64 levels (arrays and objects)");
}

TEST(ParseJson, RefusesNumbersOutsideADoubleWithTheirPlace) {
  EXPECT_EQ(ErrorOf("{\"x\": 1e999}"),
            "in.json:1:11: invalid JSON: number overflow parsing '1e999'");
  const std::string digits(400, '7');
  const std::string e = ErrorOf("[1,\n" + digits + "]");
  EXPECT_NE(e.find("in.json:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("number overflow"), std::string::npos) << e;
  EXPECT_EQ(ErrorOf("[-1e-999, 1.7e308]"), "(parsed)");  // underflow to 0 is a number
}

TEST(ParseJson, RefusesRepeatedKeysNamingKeyAndObject) {
  EXPECT_EQ(ErrorOf(R"({"a": 1, "a": 2})"),
            "in.json: duplicate key \"a\" in the object at (top level)");
  EXPECT_EQ(ErrorOf(R"({"objects": [{"r": 1}, {"r": 1, "r": 2}]})"),
            "in.json: duplicate key \"r\" in the object at .objects[1]");
  EXPECT_EQ(ErrorOf(R"({"a": {"b": 1}, "c": {"b": 2}})"), "(parsed)");
}

TEST(ParseJson, ReportsSyntaxErrorsByLineAndColumn) {
  EXPECT_EQ(ErrorOf("{\n  \"a\": tru }"),
            "in.json:2:11: invalid JSON: syntax error while parsing value - invalid literal; last "
            "read: '\"a\": tru '");
  EXPECT_NE(ErrorOf("").find("in.json:1:1: invalid JSON"), std::string::npos) << ErrorOf("");
}

}  // namespace
}  // namespace glossy::io
