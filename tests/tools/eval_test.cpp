// SPDX-License-Identifier: MIT
#include "tools/eval.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace glossy::tools::eval {
namespace {

TEST(EvalStats, MeanAndSampleSd) {
  const std::vector<double> x = {2, 4, 4, 4, 5, 5, 7, 9};
  EXPECT_DOUBLE_EQ(Mean(x), 5.0);
  // Σ(x − 5)² = 32 over n − 1 = 7.
  EXPECT_NEAR(SampleSd(x), std::sqrt(32.0 / 7.0), 1e-12);
  EXPECT_TRUE(std::isnan(Mean(std::vector<double>{})));
  EXPECT_TRUE(std::isnan(SampleSd(std::vector<double>{3.0})));
  EXPECT_DOUBLE_EQ(SampleSd(std::vector<double>{1.0, 1.0}), 0.0);
}

TEST(EvalStats, StudentTQuantileMatchesTables) {
  struct Known {
    double p, dof, t;
  };
  // Two-sided 95 % (p = 0.975) and 99 % (p = 0.995) critical values of the usual tables.
  const Known known[] = {{0.975, 1, 12.706}, {0.975, 2, 4.303},  {0.975, 3, 3.182},
                         {0.975, 4, 2.776},  {0.975, 5, 2.571},  {0.975, 9, 2.262},
                         {0.975, 19, 2.093}, {0.975, 30, 2.042}, {0.975, 120, 1.980},
                         {0.995, 5, 4.032},  {0.95, 10, 1.812},  {0.9, 1, 3.078}};
  for (const Known& k : known) {
    EXPECT_NEAR(StudentTQuantile(k.p, k.dof), k.t, 5e-4) << "p " << k.p << " dof " << k.dof;
  }
  // More digits: t(0.975, 3) = 3.182446305, t(0.975, 9) = 2.262157163.
  EXPECT_NEAR(StudentTQuantile(0.975, 3), 3.182446305, 1e-8);
  EXPECT_NEAR(StudentTQuantile(0.975, 9), 2.262157163, 1e-8);
  // Towards the normal quantile 1.959964 for many degrees of freedom.
  EXPECT_NEAR(StudentTQuantile(0.975, 1e6), 1.959966, 1e-5);
  // Symmetric, 0 at the median; no value outside the domain.
  EXPECT_NEAR(StudentTQuantile(0.025, 4), -2.776445, 1e-5);
  EXPECT_EQ(StudentTQuantile(0.5, 7), 0.0);
  EXPECT_TRUE(std::isnan(StudentTQuantile(1.0, 3)));
  EXPECT_TRUE(std::isnan(StudentTQuantile(0.975, 0)));
}

TEST(EvalStats, PairedDifferenceByHand) {
  // d = a − b = {0.5, −0.5, 1, 1}: mean 0.5, Σ(d − 0.5)² = 1.5, sd = √(1.5 / 3) = √0.5;
  // half-width t(0.975, 3) · sd / √4 = 3.182446305 × 0.707106781 / 2 = 1.1251647.
  const std::vector<double> a = {1, 2, 3, 4}, b = {0.5, 2.5, 2, 3};
  const PairedCi ci = PairedDifference(a, b);
  EXPECT_EQ(ci.n, 4u);
  EXPECT_DOUBLE_EQ(ci.mean, 0.5);
  EXPECT_NEAR(ci.sd, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(ci.lo, 0.5 - 1.1251647, 1e-6);
  EXPECT_NEAR(ci.hi, 0.5 + 1.1251647, 1e-6);
  const PairedCi one = PairedDifference(std::vector<double>{2.0}, std::vector<double>{1.0});
  EXPECT_EQ(one.n, 1u);
  EXPECT_DOUBLE_EQ(one.mean, 1.0);
  EXPECT_TRUE(std::isnan(one.lo));
}

TEST(EvalOptions, SeedRanges) {
  Result<std::vector<std::uint64_t>> r = ParseSeeds("1-10");
  ASSERT_TRUE(r.ok()) << r.status().c_str();
  EXPECT_EQ(*r, (std::vector<std::uint64_t>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10}));
  r = ParseSeeds("1,3,5");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, (std::vector<std::uint64_t>{1, 3, 5}));
  r = ParseSeeds("7,1-3");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, (std::vector<std::uint64_t>{1, 2, 3, 7}));
  r = ParseSeeds("4-4");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, (std::vector<std::uint64_t>{4}));
  r = ParseSeeds("0");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, (std::vector<std::uint64_t>{0}));
}

TEST(EvalOptions, BadSeeds) {
  struct Bad {
    const char* text;
    const char* message;
  };
  const Bad bad[] = {
      {"", "--seeds: empty item"},
      {"1,,3", "--seeds: empty item"},
      {"5-1", "the range '5-1' runs backwards"},
      {"a", "--seeds needs a seed (non-negative integer) in [0, 9223372036854775807], not 'a'"},
      {"1.5", "not '1.5'"},
      {"-3", "not '-3'"},
      {"1-", "not ''"},
      {"1-2-3", "not '2-3'"},
      {"1-3,2", "seed 2 is given twice"},
      {"1,1", "seed 1 is given twice"},
      {"0-100000", "'0-100000' is more than 10000 seeds"},
      {"9223372036854775808", "not '9223372036854775808'"},
  };
  for (const Bad& b : bad) {
    const Result<std::vector<std::uint64_t>> r = ParseSeeds(b.text);
    ASSERT_FALSE(r.ok()) << b.text;
    EXPECT_NE(std::string(r.status().c_str()).find(b.message), std::string::npos)
        << b.text << ": " << r.status().c_str();
  }
}

TEST(EvalOptions, Methods) {
  Result<std::vector<std::string>> m = ParseMethods("ours,dead_reckoning");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(*m, (std::vector<std::string>{"ours", "dead_reckoning"}));
  m = ParseMethods("ours,best");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().c_str()).find("unknown method 'best'"), std::string::npos);
  m = ParseMethods("ours,ours");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().c_str()).find("'ours' is given twice"), std::string::npos)
      << m.status().c_str();
}

constexpr const char* kMetricsJson =
    R"({"method":"ours","world":"tank","seed":1,"submaps":3,"end":"submaps","scans":300,)"
    R"("cloud_to_cloud":{"points":28800,"mean_m":0.0466745592,"median_m":0.0434086525,)"
    R"("p95_m":0.09914674,"max_m":0.135657319},"loop_closures":{"attempted":2,"accepted":2,)"
    R"("correct":1,"wrong":1,"accepted_list":[]},"u_r":{"final":0.386933666,"mean":0.1934717,)"
    R"("history":[5.38608771e-05,0.193427574,0.386933666]},"map":{"voxels":120224,)"
    R"("known":15299,"occupied":2185,"observed_fraction":0.127254126},"ate_rmse_m":0.108892908,)"
    R"("ate_rmse_deadreckoning_m":0.0836370195,"distance_m":2.18943591,"revisits":1,)"
    R"("collisions":0,"waypoints_abandoned":0,"collision_list":[]})";

TEST(EvalMetrics, ParsesMetricsJson) {
  const Result<RunMetrics> m = ParseMetrics(kMetricsJson, "runs/x/metrics.json");
  ASSERT_TRUE(m.ok()) << m.status().c_str();
  EXPECT_EQ(m->end, "submaps");
  EXPECT_DOUBLE_EQ((*m)[Metric::kC2cMean], 0.0466745592);
  EXPECT_DOUBLE_EQ((*m)[Metric::kC2cP95], 0.09914674);
  EXPECT_DOUBLE_EQ((*m)[Metric::kLoopsAccepted], 2);
  EXPECT_DOUBLE_EQ((*m)[Metric::kLoopsWrong], 1);
  EXPECT_DOUBLE_EQ((*m)[Metric::kObservedFraction], 0.127254126);
  EXPECT_DOUBLE_EQ((*m)[Metric::kRevisits], 1);
  EXPECT_EQ(m->u_r_history.size(), 3u);
  EXPECT_EQ(m->map_voxels, 120224u);
}

TEST(EvalMetrics, ChecksWhichRunItIs) {
  const Result<RunMetrics> m = ParseMetrics(kMetricsJson, "runs/tank-ours-1/metrics.json");
  ASSERT_TRUE(m.ok()) << m.status().c_str();
  EXPECT_EQ(m->method, "ours");
  EXPECT_EQ(m->world, "tank");
  EXPECT_EQ(m->seed, 1u);
  const std::string f = "runs/tank-ours-1/metrics.json";
  EXPECT_TRUE(CheckRunIdentity(*m, f, "tank", "ours", 1).ok());
  Status s = CheckRunIdentity(*m, f, "tank", "no_revisit", 1);
  EXPECT_STREQ(s.c_str(),
               "runs/tank-ours-1/metrics.json: /method is 'ours', not the run's "
               "'no_revisit'");
  s = CheckRunIdentity(*m, f, "harbour", "ours", 1);
  EXPECT_STREQ(s.c_str(),
               "runs/tank-ours-1/metrics.json: /world is 'tank', not the run's "
               "'harbour' (the world file's name)");
  s = CheckRunIdentity(*m, f, "tank", "ours", 2);
  EXPECT_STREQ(s.c_str(), "runs/tank-ours-1/metrics.json: /seed is 1, not the run's 2");
  // The fields are required like the metrics.
  std::string text = kMetricsJson;
  text.replace(text.find("\"seed\":1,"), 9, "\"seed\":-1,");
  Result<RunMetrics> bad = ParseMetrics(text, "m.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_STREQ(bad.status().c_str(), "m.json: /seed is missing or not a non-negative integer");
  text = kMetricsJson;
  text.replace(text.find("\"world\":\"tank\","), 15, "");
  bad = ParseMetrics(text, "m.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_STREQ(bad.status().c_str(), "m.json: /world is missing or not a string");
}

TEST(EvalMetrics, NamesWhatIsWrong) {
  std::string text = kMetricsJson;
  text.replace(text.find("\"ate_rmse_m\":0.108892908"), 24, "\"ate_rmse_m\":null");
  Result<RunMetrics> m = ParseMetrics(text, "m.json");
  ASSERT_FALSE(m.ok());
  EXPECT_STREQ(m.status().c_str(), "m.json: /ate_rmse_m is null (not a finite number)");
  text = kMetricsJson;
  text.replace(text.find("\"cloud_to_cloud\":{"), 17, "\"cloud_to_cloud\":null,\"x\":");
  m = ParseMetrics(text, "m.json");
  ASSERT_FALSE(m.ok());
  EXPECT_STREQ(m.status().c_str(), "m.json: /cloud_to_cloud/mean_m is missing");
  m = ParseMetrics("{\"submaps\":", "m.json");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().c_str()).find("m.json:1:"), std::string::npos)
      << m.status().c_str();
}

TEST(EvalMetrics, SubmapEvents) {
  const std::string events =
      "{\"event\":\"submap\",\"submap\":0,\"loop_accepted\":0,\"known_voxels\":10}\n"
      "{\"event\":\"loop_closure\",\"query\":1,\"candidate\":0,\"accepted\":true}\n"
      "{\"event\":\"submap\",\"submap\":1,\"loop_accepted\":2,\"known_voxels\":30}\n";
  const Result<std::vector<SubmapPoint>> p = ParseSubmapEvents(events, "e.jsonl");
  ASSERT_TRUE(p.ok()) << p.status().c_str();
  ASSERT_EQ(p->size(), 2u);
  EXPECT_EQ((*p)[1].submap, 1u);
  EXPECT_EQ((*p)[1].loop_accepted, 2u);
  EXPECT_EQ((*p)[1].known_voxels, 30u);
  const Result<std::vector<SubmapPoint>> bad =
      ParseSubmapEvents("\n{\"event\":\"submap\",\"submap\":0}\n", "e.jsonl");
  ASSERT_FALSE(bad.ok());
  EXPECT_STREQ(bad.status().c_str(),
               "e.jsonl:2: submap event: \"loop_accepted\" is missing or not a non-negative "
               "integer");
}

std::vector<RunRow> SampleRows() {
  std::vector<RunRow> rows;
  const double c2c[2][3] = {{0.05, 0.06, 0.07}, {0.20, 0.25, 0.27}};
  const char* methods[2] = {"ours", "dead_reckoning"};
  for (int m = 0; m < 2; ++m) {
    for (int s = 0; s < 3; ++s) {
      RunRow r;
      r.world = "tank";
      r.method = methods[m];
      r.seed = static_cast<std::uint64_t>(s + 1);
      r.ok = !(m == 1 && s == 2);  // dead_reckoning seed 3 failed
      if (r.ok) {
        r.metrics.end = "submaps";
        for (std::size_t k = 0; k < kMetricCount; ++k) {
          const bool integer = Info(static_cast<Metric>(k)).integer;
          r.metrics.v[k] = integer ? double(k) : 0.125 * (double(k) + 1);
        }
        r.metrics.v[static_cast<std::size_t>(Metric::kC2cMean)] = c2c[m][s];
        r.metrics.v[static_cast<std::size_t>(Metric::kLoopsAccepted)] = m == 0 ? 3 + s : 0;
        r.metrics.v[static_cast<std::size_t>(Metric::kSubmaps)] = 25;
        r.metrics.v[static_cast<std::size_t>(Metric::kDistance)] = 123.456789012345;
      }
      rows.push_back(r);
    }
  }
  return rows;
}

TEST(EvalCsv, RoundTrip) {
  const std::vector<RunRow> rows = SampleRows();
  const std::string csv = FormatResultsCsv(rows);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "world,method,seed,status,end,submaps,c2c_mean_m,c2c_median_m,c2c_p95_m,"
            "loops_accepted,loops_wrong,u_r_final,u_r_mean,observed_fraction,ate_rmse_m,"
            "distance_m,revisits,collisions");
  EXPECT_NE(csv.find("\ntank,ours,1,ok,submaps,25,0.05,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",123.456789,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\ntank,dead_reckoning,3,failed,,,,,,,,,,,,,,\n"), std::string::npos) << csv;
  const Result<std::vector<RunRow>> back = ParseResultsCsv(csv, "results.csv");
  ASSERT_TRUE(back.ok()) << back.status().c_str();
  ASSERT_EQ(back->size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ((*back)[i].world, rows[i].world);
    EXPECT_EQ((*back)[i].method, rows[i].method);
    EXPECT_EQ((*back)[i].seed, rows[i].seed);
    EXPECT_EQ((*back)[i].ok, rows[i].ok);
    if (!rows[i].ok) continue;
    for (std::size_t k = 0; k < kMetricCount; ++k) {
      EXPECT_NEAR((*back)[i].metrics.v[k], rows[i].metrics.v[k],
                  1e-8 * std::fabs(rows[i].metrics.v[k]));
    }
  }
  // Written again from what was read: the same bytes.
  EXPECT_EQ(FormatResultsCsv(*back), csv);
}

TEST(EvalCsv, RefusesWhatItDidNotWrite) {
  const std::string header = ResultsCsvHeader();
  struct Bad {
    std::string text, message;
  };
  const Bad bad[] = {
      {"", "r.csv:1: not a glossy eval results.csv"},
      {"a,b,c\n", "r.csv:1: not a glossy eval results.csv (the header is 'a,b,c')"},
      {header + "tank,ours,1,ok\n", "r.csv:2: 4 fields, expected 18"},
      {header + "tank,ours,x,ok,submaps,1,2,3,4,5,6,7,8,9,10,11,12,13\n",
       "r.csv:2: column seed: 'x' is not a seed"},
      {header + "tank,ours,1,maybe,submaps,1,2,3,4,5,6,7,8,9,10,11,12,13\n",
       "r.csv:2: column status: 'maybe' is neither ok nor failed"},
      {header + "tank,ours,1,ok,submaps,1,abc,3,4,5,6,7,8,9,10,11,12,13\n",
       "r.csv:2: column c2c_mean_m: 'abc' is not a number"},
      {header + "tank,ours,1,failed,,,,,,,,,,,,,,\ntank,ours,1,failed,,,,,,,,,,,,,,\n",
       "r.csv:3: run tank-ours-1 appears twice"},
  };
  for (const Bad& b : bad) {
    const Result<std::vector<RunRow>> r = ParseResultsCsv(b.text, "r.csv");
    ASSERT_FALSE(r.ok()) << b.text;
    EXPECT_NE(std::string(r.status().c_str()).find(b.message), std::string::npos)
        << r.status().c_str();
  }
}

TEST(EvalTable, MeanSdAndPairedDifference) {
  const std::vector<RunRow> rows = SampleRows();
  const std::vector<std::string> worlds = {"tank"}, methods = {"ours", "dead_reckoning"};
  const std::string table = FormatTable(rows, worlds, methods);
  // ours: C2C 0.05, 0.06, 0.07: mean 0.06, sd 0.01; loop closures 3, 4, 5.
  EXPECT_NE(table.find("| ours | 3/3 | 25 ± 0 | 0.06 ± 0.01 |"), std::string::npos) << table;
  EXPECT_NE(table.find("| dead_reckoning | 2/3 |"), std::string::npos) << table;
  EXPECT_NE(table.find("Failed runs (in no mean): tank-dead_reckoning-3"), std::string::npos);
  // Paired over seeds 1 and 2: C2C differences −0.15, −0.19: mean −0.17, sd 0.02828,
  // half-width 12.706 × 0.02828 / √2 = 0.2541.
  EXPECT_NE(table.find("| dead_reckoning | 2 | -0.17 [-0.4241, 0.08412] | 3.5 [-2.853, 9.853] |"),
            std::string::npos)
      << table;
}

TEST(EvalCompare, ChangesAndRunsInOnlyOne) {
  std::vector<RunRow> a = SampleRows(), b = SampleRows();
  for (RunRow& r : b) r.metrics.v[static_cast<std::size_t>(Metric::kC2cMean)] *= 2;
  b.pop_back();  // dead_reckoning seed 3 only in A
  const Comparison c = Compare(a, b, "A", "B");
  EXPECT_NE(c.text.find("tank ours: A 3 successful runs, B 3"), std::string::npos) << c.text;
  EXPECT_NE(c.text.find("+100.0 %"), std::string::npos) << c.text;
  EXPECT_NE(c.text.find("runs only in A: tank-dead_reckoning-3"), std::string::npos) << c.text;
  EXPECT_NE(c.json.find("\"only_in_a\":[\"tank-dead_reckoning-3\"],\"only_in_b\":[]"),
            std::string::npos)
      << c.json;
  EXPECT_NE(c.json.find("\"c2c_mean_m\":{\"a\":0.06,\"b\":0.12,"), std::string::npos) << c.json;
}

}  // namespace
}  // namespace glossy::tools::eval
