// SPDX-License-Identifier: MIT
// Ground truth from the simulator, for evaluation only. The pipeline never receives these: they
// reach a TruthSink given to SimHal by evaluation code, and the recorder stores them as record
// types that ReplayHal skips.
#pragma once

#include <array>
#include <cstdint>

#include "hal/messages.hpp"

namespace glossy::hal {

/// The vehicle's true pose (world frame) and heading-frame velocity at a stamp.
struct TruePose {
  std::int64_t stamp_us = 0;
  PoseXyzRpy pose;
  double u_mps = 0, v_mps = 0, w_mps = 0;  ///< Surge, sway, heave.
};

/// The true world position of every return of one sonar scan (same stamp and seq as the scan).
struct TrueScan {
  std::int64_t stamp_us = 0;
  std::uint32_t seq = 0;
  PoseXyzRpy vehicle;  ///< True vehicle pose at the scan.
  std::uint16_t beam_count = 0;
  std::array<std::uint8_t, kMaxBeams> hit{};   ///< 1 when the beam hit a surface within range.
  std::array<float, 3 * kMaxBeams> point_m{};  ///< World x, y, z of each hit (0 otherwise).
};

/// Receives ground truth (evaluation code and the recorder).
class TruthSink {
 public:
  virtual ~TruthSink() = default;
  /// A true pose (at the attitude rate).
  virtual void OnTruePose(const TruePose& pose) = 0;
  /// The true returns of a scan.
  virtual void OnTrueScan(const TrueScan& scan) = 0;
};

/// A TruthSink that keeps the latest true pose and true scan (evaluation code, tests, tools).
class LatestTruth final : public TruthSink {
 public:
  void OnTruePose(const TruePose& pose) override { pose_ = pose; }
  void OnTrueScan(const TrueScan& scan) override {
    scan_ = scan;
    ++scans_;
  }
  [[nodiscard]] const TruePose& Pose() const noexcept { return pose_; }
  [[nodiscard]] const TrueScan& Scan() const noexcept { return scan_; }
  [[nodiscard]] std::uint64_t Scans() const noexcept { return scans_; }
  /// True when the latest true scan is the one of `scan` (same seq and stamp).
  [[nodiscard]] bool Matches(const SonarScan& scan) const noexcept {
    return scans_ > 0 && scan_.seq == scan.seq && scan_.stamp_us == scan.stamp_us;
  }

 private:
  TruePose pose_{};
  TrueScan scan_{};
  std::uint64_t scans_ = 0;
};

}  // namespace glossy::hal
