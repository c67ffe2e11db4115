// SPDX-License-Identifier: MIT
// The status server's renderers: JSON that a real parser (nlohmann) reads back with the
// published values, Prometheus text that follows the exposition format line by line, fixed
// buffers that are large enough for the largest values and never overrun, and no heap use.
#include "web/render.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::web {
namespace {

using nlohmann::json;

std::string Render(auto&& fn, std::size_t bytes = MaxResponseBytes()) {
  std::vector<char> storage(bytes);
  TextBuffer out(storage);
  fn(out);
  EXPECT_TRUE(out.ok());
  return std::string(out.view());
}

status::Snapshot FilledSnapshot() {
  status::Snapshot s;
  s.version = 7;
  s.mission.method.Set("ours");
  s.mission.hal_backend.Set("sim");
  s.mission.mode = status::Mode::kRevisit;
  s.mission.submaps = 12;
  s.mission.target_submaps = 25;
  s.mission.scans = 1234;
  s.mission.elapsed_s = 123.5;
  s.mission.deadline_s = 10;
  s.uncertainty.u_r = 1.25;
  s.uncertainty.d_sigma_r = 0.005;
  s.uncertainty.d_sigma_allow = 0.004;
  s.uncertainty.sigma_r_xyh[4] = std::numeric_limits<double>::quiet_NaN();
  s.decision.made = true;
  s.decision.at_submap = 12;
  s.decision.count = 2;
  s.decision.candidates[0] = {3, 0.9, 0.5, 0.25, -0.2, 7.5, false};
  s.decision.candidates[1] = {5, 0.8, 0.4, 0.75, 0.06, 4.5, true};
  s.loop_closures.attempted = 4;
  s.loop_closures.accepted = 1;
  s.loop_closures.reason_count = 2;
  s.loop_closures.rejected[0].name.Set("degenerate");
  s.loop_closures.rejected[0].count = 2;
  s.loop_closures.rejected[1].name.Set("rmse");
  s.loop_closures.rejected[1].count = 1;
  s.memory_count = 1;
  s.memory[0].name.Set("slam.graph");
  s.memory[0].stats = {1000, 200, 300, 0};
  s.queue_count = 1;
  s.queues[0].name.Set("sim.pending");
  s.queues[0].stats = {8, 1, 3, 2};
  s.stage_count = 1;
  s.stages[0].name.Set("features");
  s.stages[0].last_ms = 12.5;
  s.stages[0].runs = 12;
  s.stream_count = 1;
  s.streams[0].name.Set("sonar");
  s.streams[0].accepted = 1234;
  s.streams[0].reason_count = 1;
  s.streams[0].rejected[0].name.Set("non_finite");
  s.streams[0].rejected[0].count = 3;
  return s;
}

TEST(JsonWriter, SeparatesEscapesAndWritesNonFiniteAsNull) {
  const std::string text = Render([](TextBuffer& out) {
    JsonWriter w(out);
    w.BeginObject();
    w.Key("a\"b\\c\n\x01");
    w.BeginArray();
    w.Number(1.5);
    w.Number(std::numeric_limits<double>::infinity());
    w.Uint(18446744073709551615ull);
    w.Int(-3);
    w.Bool(true);
    w.Null();
    w.BeginObject();
    w.EndObject();
    w.EndArray();
    w.Key("x");
    w.String("\t");
    w.EndObject();
  });
  const json j = json::parse(text);
  const json& a = j.at("a\"b\\c\n\x01");
  ASSERT_EQ(a.size(), 7u);
  EXPECT_EQ(a[0], 1.5);
  EXPECT_TRUE(a[1].is_null());
  EXPECT_EQ(a[2].get<std::uint64_t>(), 18446744073709551615ull);
  EXPECT_EQ(a[3], -3);
  EXPECT_EQ(a[4], true);
  EXPECT_TRUE(a[5].is_null());
  EXPECT_TRUE(a[6].is_object());
  EXPECT_EQ(j.at("x"), "\t");
}

TEST(JsonWriter, RefusesOverflowAndNestingBeyondItsDepth) {
  std::vector<char> small(8);
  TextBuffer out(small);
  JsonWriter w(out);
  w.BeginArray();
  w.String("longer than eight");
  EXPECT_FALSE(out.ok());
  EXPECT_LE(out.view().size(), small.size());

  std::vector<char> big(1024);
  TextBuffer deep(big);
  JsonWriter d(deep);
  for (int i = 0; i <= JsonWriter::kMaxDepth; ++i) d.BeginArray();
  EXPECT_FALSE(deep.ok());
}

TEST(RenderStatus, ParsesBackWithThePublishedValues) {
  const status::Snapshot s = FilledSnapshot();
  ServerCounters server;
  server.threads = 2;
  server.requests = 9;
  const json j = json::parse(Render([&](TextBuffer& out) {
    JsonWriter w(out);
    RenderStatus(s, server, w);
  }));
  EXPECT_EQ(j.at("version"), 7);
  EXPECT_EQ(j.at("mission").at("mode"), "revisit");
  EXPECT_EQ(j.at("mission").at("submaps"), 12);
  EXPECT_TRUE(j.at("mission").at("end_reason").is_null());
  EXPECT_TRUE(j.at("uncertainty").at("sigma_r_xyh")[4].is_null());
  EXPECT_EQ(j.at("uncertainty").at("u_r"), 1.25);
  const json& d = j.at("decision");
  EXPECT_EQ(d.at("chosen_submap"), 5);
  ASSERT_EQ(d.at("candidates").size(), 2u);
  EXPECT_EQ(d.at("candidates")[0].at("submap"), 3);
  EXPECT_EQ(d.at("candidates")[1].at("p_k"), 0.06);
  EXPECT_EQ(d.at("candidates")[1].at("chosen"), true);
  EXPECT_TRUE(d.at("none_reason").is_null());
  EXPECT_EQ(j.at("loop_closures").at("rejected").at("degenerate"), 2);
  EXPECT_TRUE(j.at("loop_closures").at("last").is_null());
  EXPECT_EQ(j.at("memory").at("lines")[0].at("name"), "slam.graph");
  EXPECT_EQ(j.at("memory").at("lines")[0].at("high_water"), 300);
  EXPECT_EQ(j.at("queues")[0].at("dropped"), 2);
  EXPECT_TRUE(j.at("sensors")[0].at("age_s").is_null());  // no sample yet
  EXPECT_EQ(j.at("sensors")[0].at("rejected").at("non_finite"), 3);
  EXPECT_EQ(j.at("server").at("requests"), 9);
}

TEST(RenderStatus, CountsBeyondTheArraysAreCut) {
  status::Snapshot s = FilledSnapshot();
  s.decision.count = 1000;  // a corrupt count must not read past the array
  s.memory_count = 1000;
  const json j = json::parse(Render([&](TextBuffer& out) {
    JsonWriter w(out);
    RenderStatus(s, {}, w);
  }));
  EXPECT_EQ(j.at("decision").at("candidates").size(), status::RevisitDecision::kMaxCandidates);
  EXPECT_EQ(j.at("memory").at("lines").size(), status::Snapshot::kMaxMemoryLines);
}

TEST(Render, TheLargestValuesFitTheWorkerBufferWithoutHeapUse) {
  // Every array full, every name at its capacity, every number as long as %.9g writes one.
  const double longest = -1.23456789e-300;
  status::Snapshot s;
  std::string name(status::Name::kCapacity, 'n');
  s.mission.method.Set(name);
  s.mission.hal_backend.Set(name);
  s.mission.end_reason.Set(name);
  s.decision.count = status::RevisitDecision::kMaxCandidates;
  s.decision.none_reason.Set(name);
  for (auto& c : s.decision.candidates)
    c = {4000000000u, longest, longest, longest, longest, longest, true};
  s.loop_closures.has_last = true;
  s.loop_closures.reason_count = status::LoopClosures::kMaxReasons;
  for (auto& r : s.loop_closures.rejected) r = {s.mission.method, ~0ull};
  s.memory_count = status::Snapshot::kMaxMemoryLines;
  for (auto& m : s.memory) m = {s.mission.method, true, {~0ull, ~0ull, ~0ull, ~0ull}};
  s.queue_count = status::Snapshot::kMaxQueues;
  for (auto& q : s.queues) q = {s.mission.method, {~0ull, ~0ull, ~0ull, ~0ull}};
  s.stage_count = status::Snapshot::kMaxStages;
  for (auto& t : s.stages) t = {s.mission.method, longest, longest, longest, ~0ull};
  s.stream_count = status::Snapshot::kMaxStreams;
  for (auto& h : s.streams) {
    h.name = s.mission.method;
    h.age_s = 1e300;
    h.reason_count = status::StreamHealth::kMaxReasons;
    for (auto& r : h.rejected) r = {s.mission.method, ~0ull};
  }
  s.uncertainty.sigma_r_xyh.fill(longest);

  status::History h;
  h.stage_count = status::Snapshot::kMaxStages;
  for (auto& n : h.stage_names) n = s.mission.method;
  h.count = status::History::kMaxSubmaps;
  for (auto& p : h.submaps) {
    p.submap = 4000000000u;
    p.elapsed_s = p.u_r = p.d_sigma_r = p.observed_fraction = p.back_end_ms = longest;
    p.loop_closures = 4000000000u;
    p.loop_closures_total = ~0ull;
    p.revisit_target = 2000000000;
    p.stage_ms.fill(longest);
    p.estimated = p.dead_reckoned = {longest, longest, longest, longest};
  }
  status::TopView v;
  v.nx = v.ny = status::TopView::kMaxCells;
  v.occupied.fill(255);
  v.min_x_m = v.min_y_m = v.cell_m = longest;

  std::vector<char> storage(MaxResponseBytes());
  TextBuffer out(storage);
  std::size_t longest_response = 0;
  {
    const glossy::testing::ScopedNoAllocation no_heap("rendering");
    JsonWriter w(out);
    RenderStatus(s, {}, w);
    EXPECT_TRUE(out.ok());
    longest_response = std::max(longest_response, out.view().size());
    out.Clear();
    RenderMetrics(s, {}, out);
    EXPECT_TRUE(out.ok());
    longest_response = std::max(longest_response, out.view().size());
    out.Clear();
    JsonWriter wh(out);
    RenderHistory(h, wh);
    EXPECT_TRUE(out.ok());
    longest_response = std::max(longest_response, out.view().size());
    out.Clear();
    JsonWriter wv(out);
    RenderTopView(v, wv);
    EXPECT_TRUE(out.ok());
  }
  const json top = json::parse(out.view());
  EXPECT_EQ(top.at("occupied").size(), status::TopView::kMaxCells * status::TopView::kMaxCells);
  EXPECT_LT(longest_response, MaxResponseBytes());
}

TEST(RenderHistory, OneEntryPerKeptSubmapWithItsStages) {
  status::History h;
  h.version = 3;
  h.stage_count = 2;
  h.stage_names[0].Set("features");
  h.stage_names[1].Set("map");
  h.count = 2;
  h.not_kept = 0;
  h.submaps[0].submap = 0;
  h.submaps[1].submap = 1;
  h.submaps[1].revisit_target = 0;
  h.submaps[1].mode = status::Mode::kRevisit;
  h.submaps[1].estimated = {1, 2, 3, 0.5};
  const json j = json::parse(Render([&](TextBuffer& out) {
    JsonWriter w(out);
    RenderHistory(h, w);
  }));
  ASSERT_EQ(j.at("submaps").size(), 2u);
  EXPECT_EQ(j.at("stage_names"), json({"features", "map"}));
  EXPECT_EQ(j.at("submaps")[0].at("stage_ms").size(), 2u);
  EXPECT_TRUE(j.at("submaps")[0].at("revisit_target").is_null());
  EXPECT_EQ(j.at("submaps")[1].at("revisit_target"), 0);
  EXPECT_EQ(j.at("submaps")[1].at("mode"), "revisit");
  EXPECT_EQ(j.at("submaps")[1].at("estimated").at("y_m"), 2);
}

// One sample line of the Prometheus text format 0.0.4: `name{label="value",...} value`, label
// values escaping only backslash, quote and newline; the value a float, NaN or ±Inf. Returns
// the metric name, or "" when the line is not one.
std::string SampleName(const std::string& line) {
  auto name_char = [](char c, bool first) {
    return std::isalpha(static_cast<unsigned char>(c)) || c == '_' || c == ':' ||
           (!first && std::isdigit(static_cast<unsigned char>(c)));
  };
  std::size_t i = 0;
  while (i < line.size() && name_char(line[i], i == 0)) ++i;
  const std::string name = line.substr(0, i);
  if (name.empty()) return "";
  if (i < line.size() && line[i] == '{') {
    ++i;
    while (i < line.size() && line[i] != '}') {
      const std::size_t key = i;
      while (i < line.size() && name_char(line[i], i == key) && line[i] != ':') ++i;
      if (i == key || line.compare(i, 2, "=\"") != 0) return "";
      i += 2;
      while (i < line.size() && line[i] != '"') {
        if (line[i] == '\\') {
          if (i + 1 >= line.size() || std::string("\\\"n").find(line[i + 1]) == std::string::npos)
            return "";
          ++i;
        }
        ++i;
      }
      if (i >= line.size()) return "";
      ++i;  // the closing quote
      if (i < line.size() && line[i] == ',') ++i;
    }
    if (i >= line.size()) return "";
    ++i;  // '}'
  }
  if (i >= line.size() || line[i] != ' ') return "";
  const std::string value = line.substr(i + 1);
  if (value == "NaN" || value == "+Inf" || value == "-Inf") return name;
  char* end = nullptr;
  std::strtod(value.c_str(), &end);
  return !value.empty() && end == value.c_str() + value.size() ? name : "";
}

// Every family announced by # HELP and # TYPE before its samples; counters named *_total.
TEST(RenderMetrics, FollowsTheExpositionFormat) {
  status::Snapshot s = FilledSnapshot();
  s.memory[0].name.Set("odd\"name\\x");
  const std::string text = Render([&](TextBuffer& out) { RenderMetrics(s, {}, out); });
  std::map<std::string, std::string> types;
  std::set<std::string> helped, sampled;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string hash, kind, name, rest;
    words >> hash >> kind >> name;
    if (hash == "#" && kind == "HELP") {
      std::getline(words, rest);
      EXPECT_FALSE(rest.empty()) << "HELP without text: " << line;
      EXPECT_FALSE(helped.count(name)) << "HELP twice: " << line;
      helped.insert(name);
    } else if (hash == "#" && kind == "TYPE") {
      words >> rest;
      EXPECT_TRUE(helped.count(name)) << "TYPE before HELP: " << line;
      EXPECT_TRUE(rest == "counter" || rest == "gauge") << line;
      types[name] = rest;
      if (rest == "counter") {
        EXPECT_TRUE(name.ends_with("_total")) << line;
      }
    } else {
      const std::string sample = SampleName(line);
      ASSERT_FALSE(sample.empty()) << "not a sample line: " << line;
      EXPECT_TRUE(types.count(sample)) << "sample before its TYPE: " << line;
      sampled.insert(sample);
    }
  }
  EXPECT_NE(text.find("line=\"odd\\\"name\\\\x\""), std::string::npos);
  EXPECT_NE(text.find("glossy_mission_mode{mode=\"revisit\"} 1\n"), std::string::npos);
  EXPECT_NE(text.find("glossy_loop_closures_rejected_total{reason=\"degenerate\"} 2\n"),
            std::string::npos);
  EXPECT_NE(text.find("glossy_stage_last_seconds{stage=\"features\"} 0.0125\n"), std::string::npos);
  EXPECT_NE(text.find("glossy_sensor_age_seconds{stream=\"sonar\"} NaN\n"), std::string::npos);
  for (const char* family :
       {"glossy_mission_submaps_total", "glossy_uncertainty_ratio", "glossy_memory_used_bytes",
        "glossy_queue_dropped_total", "glossy_sensor_rejected_total", "glossy_web_requests_total"})
    EXPECT_TRUE(sampled.count(family)) << family;
}

TEST(RenderMetrics, SampleParserRefusesMalformedLines) {
  EXPECT_EQ(SampleName("a_b{x=\"1\",y=\"q\\\"\"} 2"), "a_b");
  EXPECT_EQ(SampleName("a 1e-3"), "a");
  EXPECT_EQ(SampleName("a{x=\"1} 2"), "");
  EXPECT_EQ(SampleName("a{x=1} 2"), "");
  EXPECT_EQ(SampleName("a 2 3"), "");
  EXPECT_EQ(SampleName("1a 2"), "");
}

}  // namespace
}  // namespace glossy::web
