// SPDX-License-Identifier: MIT
#include "hal/replay/command_check.hpp"

#include <bit>
#include <cstdarg>
#include <cstdio>
#include <variant>

namespace glossy::hal::replay {

Status CommandCheck::Open(const std::string& path) { return reader_.Open(path); }

bool CommandCheck::NextLogged(hal::Trajectory& out) noexcept {
  Record r;
  while (reader_.Next(r) == ReadOutcome::kRecord) {
    if (const auto* t = std::get_if<hal::Trajectory>(&r.value)) {
      out = *t;
      return true;
    }
  }
  return false;
}

void CommandCheck::Differ(const char* fmt, ...) noexcept {
  ++stats_.differing;
  if (first_[0] != '\0') return;
  const int n = std::snprintf(first_, sizeof first_,
                              "command %llu: ", static_cast<unsigned long long>(stats_.sent));
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(first_ + n, sizeof first_ - static_cast<std::size_t>(n), fmt, args);
  va_end(args);
}

void CommandCheck::Compare(const hal::Trajectory& sent) noexcept {
  ++stats_.sent;
  hal::Trajectory logged;
  if (!NextLogged(logged)) {
    const bool failed = !reader_.Error().ok();
    return Differ("id %u sent, but the log has no more commands%s%s%s", sent.id, failed ? " (" : "",
                  failed ? reader_.Error().c_str() : "", failed ? ")" : "");
  }
  if (logged.id != sent.id) return Differ("id is %u in the log, %u sent", logged.id, sent.id);
  if (logged.stamp_us != sent.stamp_us) {
    return Differ("(id %u) stamp is %lld us in the log, %lld sent", sent.id,
                  static_cast<long long>(logged.stamp_us), static_cast<long long>(sent.stamp_us));
  }
  if (logged.count != sent.count) {
    return Differ("(id %u) has %u waypoints in the log, %u sent", sent.id, logged.count,
                  sent.count);
  }
  for (std::uint16_t i = 0; i < sent.count; ++i) {
    const hal::Waypoint& a = logged.waypoints[i];
    const hal::Waypoint& b = sent.waypoints[i];
    const struct {
      const char* name;
      double log, sent;
    } fields[] = {{"x_m", a.x_m, b.x_m},
                  {"y_m", a.y_m, b.y_m},
                  {"z_m", a.z_m, b.z_m},
                  {"yaw_rad", a.yaw_rad, b.yaw_rad},
                  {"speed_mps", a.speed_mps, b.speed_mps}};
    for (const auto& f : fields) {
      // Bit for bit (−0 is not +0, and a NaN never matches a number).
      if (std::bit_cast<std::uint64_t>(f.log) != std::bit_cast<std::uint64_t>(f.sent)) {
        return Differ("(id %u) waypoint %u %s is %.17g in the log, %.17g sent", sent.id, i, f.name,
                      f.log, f.sent);
      }
    }
  }
  ++stats_.matched;
}

void CommandCheck::Finish() noexcept {
  hal::Trajectory t;
  while (NextLogged(t)) ++stats_.unsent;
}

}  // namespace glossy::hal::replay
