// SPDX-License-Identifier: MIT
// Reading logs: LogReader (every record, for tools and evaluation) and ReplayHal (the sensor
// samples only, as a SensorSource). A damaged file yields its good prefix, then an error that
// names the byte offset and the reason.
#pragma once

#include <cstdio>
#include <span>
#include <string>

#include "hal/interfaces.hpp"
#include "hal/replay/log_format.hpp"
#include "hal/truth.hpp"

namespace glossy::hal::replay {

/// One record as read; `payload` points into the reader's buffer until the next call, `value`
/// is the payload decoded (DecodeRecord).
struct Record {
  std::uint16_t type = 0;
  std::int64_t stamp_us = 0;
  std::uint64_t offset = 0;  ///< Byte offset of the record in the file.
  std::span<const std::byte> payload;
  RecordValue value;  ///< std::monostate for a type this build does not know.
};

/// How LogReader::Next ended.
enum class ReadOutcome : std::uint8_t { kRecord, kEnd, kError };

/// Sequential reader of a log file or an in-memory log.
class LogReader {
 public:
  LogReader() = default;
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// Opens a file and checks its header; errors are prefixed with the path. Only regular files
  /// are read (io::OpenRegularFile: a directory, device or FIFO is refused, without blocking).
  [[nodiscard]] Status Open(const std::string& path);
  /// Reads a log held in memory (the bytes must outlive the reader).
  [[nodiscard]] Status OpenMemory(std::span<const std::byte> bytes);
  /// The header read by Open.
  [[nodiscard]] const LogHeader& Header() const noexcept { return header_; }
  /// Reads the next record and decodes its payload (DecodeRecord): a record that is truncated,
  /// too long, fails its CRC, has flags or does not decode ends reading with kError. After
  /// kError, Error() says why; later calls return kError again.
  ReadOutcome Next(Record& out) noexcept;
  /// The error that ended reading ("log.bin: byte 1234: record CRC mismatch (type sonar)").
  [[nodiscard]] const Status& Error() const noexcept { return error_; }
  /// The file name (or "(memory)") used in messages.
  [[nodiscard]] const std::string& Name() const noexcept { return name_; }
  /// Bytes of intact records read so far (header included).
  [[nodiscard]] std::uint64_t GoodBytes() const noexcept { return offset_; }

 private:
  Status OpenStream(std::FILE* f, const std::string& name);
  ReadOutcome Fail(ErrorCode code, const char* fmt, ...) noexcept
      __attribute__((format(printf, 3, 4)));

  std::FILE* file_ = nullptr;
  std::string name_;
  LogHeader header_;
  std::uint64_t offset_ = 0;
  Status error_;
  alignas(8) std::byte buffer_[kRecordHeaderBytes + kMaxPayloadBytes + kRecordTrailerBytes]{};
};

/// Options of a replay.
struct ReplayOptions {
  hal::ValidationOptions validation;
  bool recorded_speed = false;  ///< Pace samples by their stamps instead of as fast as possible.
};

/// Replays the sensor samples of a log; ground truth and commands in it are never delivered as
/// samples. Evaluation code may attach a TruthSink to receive the log's ground truth, in log
/// order (a scan's TrueScan comes just before the scan). Commands sent to it are counted and
/// dropped.
class ReplayHal final : public hal::SensorSource, public hal::CommandSink {
 public:
  explicit ReplayHal(const ReplayOptions& options)
      : hal::SensorSource(options.validation), options_(options) {}
  /// Opens the log.
  [[nodiscard]] Status Open(const std::string& path) { return reader_.Open(path); }
  /// The reader (header, error, good bytes).
  [[nodiscard]] const LogReader& Reader() const noexcept { return reader_; }
  /// Gives the log's ground-truth records to `sink` (evaluation only); nullptr stops it.
  void SetTruthSink(hal::TruthSink* sink) noexcept { truth_ = sink; }
  /// Records skipped because they are not samples (truth, commands, unknown types). After an
  /// error the stream ends: the good prefix, one kError naming the file and byte, then the end.
  [[nodiscard]] std::uint64_t Skipped() const noexcept { return skipped_; }
  /// The log's ground truth read so far: received, delivered (valid; given to the truth sink
  /// when one is attached) and rejected per reason by hal::CheckTruePose / CheckTrueScan.
  [[nodiscard]] const hal::StreamStats& TruePoseStats() const noexcept { return true_pose_stats_; }
  [[nodiscard]] const hal::StreamStats& TrueScanStats() const noexcept { return true_scan_stats_; }

 private:
  hal::NextResult DoNext(hal::SensorSample& out, std::int64_t timeout_us) noexcept override;
  Status DoSend(const hal::Trajectory&) noexcept override { return Status::Ok(); }
  void ForwardTruth(const Record& r) noexcept;

  ReplayOptions options_;
  LogReader reader_;
  hal::TruthSink* truth_ = nullptr;
  std::uint64_t skipped_ = 0;
  hal::StreamStats true_pose_stats_{}, true_scan_stats_{};
  bool failed_ = false;  // an error was reported; the stream has ended
  bool have_pending_ = false;
  bool pending_paced_ = false;
  hal::SensorSample pending_{};
  std::int64_t due_us_ = 0, last_stamp_us_ = 0;
  bool paced_start_ = false;
};

}  // namespace glossy::hal::replay
