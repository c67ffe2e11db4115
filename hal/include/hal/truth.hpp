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
  PoseXyzRpy vehicle;                          ///< True vehicle pose at the scan.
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

}  // namespace glossy::hal
