// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace glossy::bench {

// 100 scans 5 cm apart; each a 96-beam fan over 29° looking down at a floor 3 m below with
// bumps and a 0.6 m box; σ_r-like noise of 1 cm. `shift` moves the vehicle along the track.
inline std::vector<Eigen::Vector3f> SubmapCloud(float shift, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0, 0.01f);
  std::vector<Eigen::Vector3f> pts;
  for (int s = 0; s < 100; ++s) {
    const float x = 0.05f * static_cast<float>(s) + shift;
    for (int b = 0; b < 96; ++b) {
      const float angle =
          (-14.5f + 29.0f * static_cast<float>(b) / 95.0f) * std::numbers::pi_v<float> / 180;
      const float y = 3.0f * std::tan(angle);
      float z = 3.0f - 0.15f * std::sin(2 * x) * std::cos(3 * y);
      if (std::abs(x - 2.5f) < 0.3f && std::abs(y - 0.2f) < 0.3f) z -= 0.6f;  // the box
      pts.emplace_back(x, y, z + noise(rng));
    }
  }
  return pts;
}

}  // namespace glossy::bench
