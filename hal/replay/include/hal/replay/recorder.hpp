// SPDX-License-Identifier: MIT
// Recorder: writes every raw sample, command and ground-truth item it observes to a log
// (docs/log-format.md). Attach it to any backend with SetObserver / SetTruthSink. Writing never
// allocates after Open; a write failure is counted and kept, never thrown.
#pragma once

#include <cstdio>
#include <string>

#include "hal/interfaces.hpp"
#include "hal/replay/log_format.hpp"
#include "hal/truth.hpp"

namespace glossy::hal::replay {

/// Counters of a recorder.
struct RecorderStats {
  std::uint64_t records = 0;
  std::uint64_t bytes = 0;
  std::uint64_t write_errors = 0;
};

/// Writes a log.
class Recorder final : public hal::HalObserver, public hal::TruthSink {
 public:
  Recorder() = default;
  ~Recorder() override;
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Creates (truncates) `path` and writes the header.
  [[nodiscard]] Status Open(const std::string& path, const LogHeader& header);
  /// Flushes and closes; returns the first write error, if any.
  [[nodiscard]] Status Close();
  /// Flushes buffered records to the file.
  [[nodiscard]] Status Flush();

  void OnSample(const hal::SensorSample& sample) override;
  void OnCommand(const hal::Trajectory& command) override;
  void OnTruePose(const hal::TruePose& pose) override;
  void OnTrueScan(const hal::TrueScan& scan) override;

  /// Counters.
  [[nodiscard]] const RecorderStats& Stats() const noexcept { return stats_; }

 private:
  void Write(RecordType type, std::int64_t stamp_us, std::size_t payload_bytes) noexcept;

  std::FILE* file_ = nullptr;
  std::string path_;
  Status error_;
  RecorderStats stats_;
  alignas(8) std::byte record_[kRecordHeaderBytes + kMaxPayloadBytes + kRecordTrailerBytes]{};
  char stdio_buffer_[1 << 16]{};
};

}  // namespace glossy::hal::replay
