// SPDX-License-Identifier: MIT
// The simulator's noise is calibrated to Table III: over many submaps, the covariance of the
// dead-reckoned per-submap XYH odometry error matches Ψ and the ZPR error matches Φ (±20 %),
// under either drift model (hal.sim.drift_model).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

#include "geometry/projections.hpp"
#include "geometry/se3.hpp"
#include "hal/sim/surveys.hpp"
#include "hal/sonar_geometry.hpp"
#include "nav/dead_reckoning.hpp"
#include "sim_support.hpp"
#include "submap/submap_builder.hpp"

namespace glossy::hal::sim {
namespace {

void CheckWithin20Percent(const char* what, double measured, double expected) {
  EXPECT_GT(measured, 0.8 * expected) << what << ": " << measured << " vs " << expected;
  EXPECT_LT(measured, 1.2 * expected) << what << ": " << measured << " vs " << expected;
}

// Flies 1000 submaps of alternating lawnmower and perimeter surveys under `drift` and
// dead-reckons them; submaps are runs of scans_per_submap scans from the first one dead
// reckoning can place, as the pipeline makes them. Ψ is measured between consecutive base
// (middle) scans, the default slam.submap_anchor. The per-submap DVL step reaches dead reckoning
// during a submap's first two scans (docs/hal.md), so within-submap drift is measured from its
// third scan: to the middle scan (`mid_xy_variance`) and to the last one (`tail_xy_variance`),
// per axis.
void CheckCalibration(config::SimDrift drift, double* mid_xy_variance, double* tail_xy_variance) {
  config::Config c = glossy::testing::DefaultConfig();
  c.hal.sim.drift_model = drift;
  SimOptions o = SimOptionsFromConfig(c);
  o.seed = 2024;
  SimHal sim(glossy::testing::TankWorld(), o);
  hal::LatestTruth truth;
  sim.SetTruthSink(&truth);
  hal::CommandSink& commands = sim;
  hal::SensorSource& sensors = sim;
  const std::uint32_t scans_per_submap = static_cast<std::uint32_t>(c.capacities.scans_per_submap);
  const std::uint32_t first = 2, middle = scans_per_submap / 2, last = scans_per_submap - 1;
  hal::Trajectory perimeter, lawnmower;
  ASSERT_TRUE(MakeSurvey("perimeter", glossy::testing::TankWorld(), 0.3, perimeter).ok());
  ASSERT_TRUE(MakeSurvey("lawnmower", glossy::testing::TankWorld(), 0.3, lawnmower).ok());

  constexpr int kSubmaps = 1000;
  nav::DeadReckoning dr(glossy::testing::TankWorld().start_position.x(),
                        glossy::testing::TankWorld().start_position.y());
  std::vector<Eigen::Vector3d> xyh_err, zpr_err, mid_err, tail_err;
  geometry::Pose3 prev_est, prev_true;    // the previous base scan
  geometry::Pose3 first_est, first_true;  // this submap's third scan
  bool have_prev = false, have_first = false;
  std::uint32_t trajectories = 0;
  std::uint32_t placed = 0;  // scans dead reckoning could place
  hal::SensorSample s;
  double travelled = 0;
  while (static_cast<int>(xyh_err.size()) < kSubmaps) {
    if (sim.CurrentStatus().idle) {
      hal::Trajectory t = (trajectories % 2 == 0) ? lawnmower : perimeter;
      t.id = ++trajectories;
      ASSERT_TRUE(commands.Send(t).ok());
    }
    ASSERT_EQ(sensors.Next(s, 0).outcome, hal::NextOutcome::kSample);
    dr.OnSample(s);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr || !dr.Ready()) continue;
    const std::uint32_t index = placed++ % scans_per_submap;
    if (index != first && index != middle && index != last) continue;
    ASSERT_EQ(truth.Scan().seq, scan->seq);
    const geometry::Pose3 est = dr.Pose3At(scan->stamp_us);
    const geometry::Pose3 tru = hal::ToPose3(truth.Scan().vehicle);
    const auto drift_since = [&](const geometry::Pose3& from_est,
                                 const geometry::Pose3& from_true) {
      Eigen::Vector3d e =
          geometry::RelativeXYH(from_est, est) - geometry::RelativeXYH(from_true, tru);
      e.z() = geometry::WrapAngle(e.z());
      return e;
    };
    if (index == first) {
      first_est = est;
      first_true = tru;
      have_first = true;
      continue;
    }
    if (index == last) {
      if (have_first) tail_err.push_back(drift_since(first_est, first_true));
      continue;
    }
    // The middle (base) scan.
    if (have_first) mid_err.push_back(drift_since(first_est, first_true));
    zpr_err.push_back(geometry::AbsoluteZPR(est) - geometry::AbsoluteZPR(tru));
    if (have_prev) {
      xyh_err.push_back(drift_since(prev_est, prev_true));
      travelled += (tru.t - prev_true.t).head<2>().norm();
    }
    prev_est = est;
    prev_true = tru;
    have_prev = true;
  }
  EXPECT_GT(travelled / kSubmaps, 1.0) << "the vehicle must move during the submaps";
  EXPECT_EQ(sim.CurrentStatus().collisions, 0U);
  auto covariance = [](const std::vector<Eigen::Vector3d>& v) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& e : v) mean += e;
    mean /= static_cast<double>(v.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& e : v) cov += (e - mean) * (e - mean).transpose();
    return Eigen::Matrix3d(cov / static_cast<double>(v.size() - 1));
  };
  const Eigen::Matrix3d psi = covariance(xyh_err);
  const Eigen::Matrix3d phi = covariance(zpr_err);
  const Eigen::Matrix3d mid = covariance(mid_err);
  const Eigen::Matrix3d tail = covariance(tail_err);
  CheckWithin20Percent("Psi x", psi(0, 0), c.slam.odometry_xyh_variance[0]);
  CheckWithin20Percent("Psi y", psi(1, 1), c.slam.odometry_xyh_variance[1]);
  CheckWithin20Percent("Psi heading", psi(2, 2), c.slam.odometry_xyh_variance[2]);
  CheckWithin20Percent("Phi z", phi(0, 0), c.slam.absolute_zpr_variance[0]);
  CheckWithin20Percent("Phi pitch", phi(1, 1), c.slam.absolute_zpr_variance[1]);
  CheckWithin20Percent("Phi roll", phi(2, 2), c.slam.absolute_zpr_variance[2]);
  // Off-diagonal terms are small (the model is diagonal, as Ψ and Φ are).
  EXPECT_LT(std::fabs(psi(0, 1)) / std::sqrt(psi(0, 0) * psi(1, 1)), 0.2);
  *mid_xy_variance = 0.5 * (mid(0, 0) + mid(1, 1));
  *tail_xy_variance = 0.5 * (tail(0, 0) + tail(1, 1));
  std::printf(
      "%s: Psi diag %.4g %.4g %.4g (Table III %.4g %.4g %.4g), within-submap drift from the "
      "third scan to the middle %.3g m^2 %.3g rad^2, to the last %.3g m^2\n",
      drift == config::SimDrift::kPerSubmap ? "per_submap" : "continuous", psi(0, 0), psi(1, 1),
      psi(2, 2), c.slam.odometry_xyh_variance[0], c.slam.odometry_xyh_variance[1],
      c.slam.odometry_xyh_variance[2], *mid_xy_variance, mid(2, 2), *tail_xy_variance);
  std::printf("Phi diag %.4g %.4g %.4g (Table III %.4g %.4g %.4g)\n", phi(0, 0), phi(1, 1),
              phi(2, 2), c.slam.absolute_zpr_variance[0], c.slam.absolute_zpr_variance[1],
              c.slam.absolute_zpr_variance[2]);
}

// Continuous drift: the random walk runs through the submap (48 % of it from the third to the
// middle scan, 97 % to the last).
TEST(SimCalibration, ContinuousDriftMatchesPsiPerSubmapAndDriftsWithin) {
  double mid = 0, tail = 0;
  CheckCalibration(config::SimDrift::kContinuous, &mid, &tail);
  const double psi = glossy::testing::DefaultConfig().slam.odometry_xyh_variance[0];
  EXPECT_GT(mid, 0.3 * psi);
  EXPECT_LT(mid, 0.7 * psi);
  EXPECT_GT(tail, 0.7 * psi);
}

// Per-submap drift (the paper's simulation): the same Ψ between submaps, and none within one
// beyond the AHRS's white heading noise.
TEST(SimCalibration, PerSubmapDriftMatchesPsiPerSubmapAndHoldsWithin) {
  double mid = 0, tail = 0;
  CheckCalibration(config::SimDrift::kPerSubmap, &mid, &tail);
  const double psi = glossy::testing::DefaultConfig().slam.odometry_xyh_variance[0];
  EXPECT_LT(mid, 0.01 * psi);
  EXPECT_LT(tail, 0.01 * psi);  // the next submap's step stays out of this one's last scans
}

}  // namespace
// A DVL dropout across a submap's end: the step waits for a locked sample that follows another
// one period before (dead reckoning integrates a sample by trapezoid from the one before it, so
// a step on the first sample after the 20 s gap would count about 100 times). The vehicle
// hovers; dead reckoning's error after 6 submaps is that of 5 steps of √Ψ_xy per axis.
TEST(SimCalibration, PerSubmapStepAfterADvlDropoutIsNotMultipliedByTheGap) {
  config::Config c = glossy::testing::DefaultConfig();
  c.hal.sim.faults = "dvl_dropout:5:20";
  SimOptions o = SimOptionsFromConfig(c);
  ASSERT_EQ(o.faults.count, 1U);
  o.seed = 7;
  SimHal sim(glossy::testing::TankWorld(), o);
  hal::LatestTruth truth;
  sim.SetTruthSink(&truth);
  hal::SensorSource& sensors = sim;
  nav::DeadReckoning dr(glossy::testing::TankWorld().start_position.x(),
                        glossy::testing::TankWorld().start_position.y());
  hal::SensorSample s;
  std::int64_t stamp = 0;
  while (stamp < 61'000'000) {
    ASSERT_EQ(sensors.Next(s, 0).outcome, hal::NextOutcome::kSample);
    dr.OnSample(s);
    std::visit([&](const auto& m) { stamp = std::max(stamp, m.stamp_us); }, s);
  }
  const hal::PoseXyzRpy est = dr.PoseAt(truth.Pose().stamp_us);
  const hal::PoseXyzRpy& tru = truth.Pose().pose;
  const Eigen::Vector2d error(est.x_m - tru.x_m, est.y_m - tru.y_m);
  const double sigma = std::sqrt(5 * c.slam.odometry_xyh_variance[0]);  // per axis
  EXPECT_LT(error.norm(), 4 * sigma) << error.transpose();
}

}  // namespace glossy::hal::sim
