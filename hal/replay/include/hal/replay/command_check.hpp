// SPDX-License-Identifier: MIT
// CommandCheck: the commands of a log, read in order by a reader of their own, compared with the
// commands a replayed mission sends (glossyd --hal replay). A replay of the recording's
// configuration sends the same commands; the first difference is kept in words.
#pragma once

#include <cstdint>
#include <string>

#include "alloc/status.hpp"
#include "hal/messages.hpp"
#include "hal/replay/replay_hal.hpp"

namespace glossy::hal::replay {

/// Counters of a CommandCheck.
struct CommandCheckStats {
  std::uint64_t sent = 0;       ///< Commands compared (sent by the replayed mission).
  std::uint64_t matched = 0;    ///< Equal to the log's command in the same place.
  std::uint64_t differing = 0;  ///< Different from it, or sent when the log had no more.
  std::uint64_t unsent = 0;     ///< Commands of the log after the last one sent (Finish).
};

/// Compares sent commands with a log's, one by one.
class CommandCheck {
 public:
  /// Opens the log (a second reader: the replay's own reader is not disturbed).
  [[nodiscard]] Status Open(const std::string& path);
  /// Compares `sent` with the log's next command: id, stamp, count and every waypoint field,
  /// bit for bit. Allocates nothing.
  void Compare(const hal::Trajectory& sent) noexcept;
  /// Reads the rest of the log and counts its commands that were never sent.
  void Finish() noexcept;
  [[nodiscard]] const CommandCheckStats& Stats() const noexcept { return stats_; }
  /// The first difference ("command 3 (id 4): waypoint 2 x_m is 1.25 in the log, 1.5 sent"),
  /// empty when there is none.
  [[nodiscard]] const char* FirstDifference() const noexcept { return first_; }
  /// The error that ended reading the log early (ok when it was read to its end).
  [[nodiscard]] const Status& ReadError() const noexcept { return reader_.Error(); }

 private:
  // The log's next command; false at the end of the log or on a read error.
  bool NextLogged(hal::Trajectory& out) noexcept;
  void Differ(const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));

  LogReader reader_;
  CommandCheckStats stats_;
  char first_[256]{};
};

}  // namespace glossy::hal::replay
