// SPDX-License-Identifier: MIT
#include "hal/replay/replay_hal.hpp"

#include <time.h>

#include <cstdarg>
#include <cstring>

#include "alloc/crc32.hpp"
#include "io/file.hpp"

namespace glossy::hal::replay {

LogReader::~LogReader() {
  if (file_ != nullptr) std::fclose(file_);
}

Status LogReader::OpenStream(std::FILE* f, const std::string& name) {
  if (file_ != nullptr) std::fclose(file_);
  file_ = f;
  name_ = name;
  offset_ = 0;
  error_ = Status::Ok();
  std::byte h[kHeaderBytes];
  const std::size_t got = std::fread(h, 1, kHeaderBytes, file_);
  Status s = DecodeHeader(std::span<const std::byte>(h, got), header_);
  if (!s.ok()) {
    error_ = Status::Error(s.code(), "%s: %s", name_.c_str(), s.c_str());
    return error_;
  }
  offset_ = kHeaderBytes;
  return Status::Ok();
}

Status LogReader::Open(const std::string& path) {
  // Regular files only (a directory would read as 0 bytes, a FIFO block, a device never end);
  // a log is read as a stream with bounded memory, so its size is not limited.
  Result<std::FILE*> f = io::OpenRegularFile(path, io::kUnbounded, "log");
  if (!f.ok()) {
    if (file_ != nullptr) std::fclose(file_);
    file_ = nullptr;
    name_ = path;
    error_ = f.status();
    return error_;
  }
  return OpenStream(*f, path);
}

Status LogReader::OpenMemory(std::span<const std::byte> bytes) {
  if (bytes.empty()) {
    error_ = Status::Error(ErrorCode::kDataLoss, "(memory): byte 0: empty log");
    return error_;
  }
  std::FILE* f = fmemopen(const_cast<std::byte*>(bytes.data()), bytes.size(), "rb");
  if (f == nullptr) {
    error_ = Status::Error(ErrorCode::kIoError, "(memory): cannot open");
    return error_;
  }
  return OpenStream(f, "(memory)");
}

ReadOutcome LogReader::Fail(ErrorCode code, const char* fmt, ...) noexcept {
  char what[160];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(what, sizeof(what), fmt, args);
  va_end(args);
  error_ = Status::Error(code, "%s: byte %llu: %s", name_.c_str(),
                         static_cast<unsigned long long>(offset_), what);
  return ReadOutcome::kError;
}

ReadOutcome LogReader::Next(Record& out) noexcept {
  if (!error_.ok()) return ReadOutcome::kError;
  if (file_ == nullptr) return Fail(ErrorCode::kFailedPrecondition, "log not open");
  const std::size_t got = std::fread(buffer_, 1, kRecordHeaderBytes, file_);
  if (got == 0 && std::feof(file_)) return ReadOutcome::kEnd;
  if (got < kRecordHeaderBytes) {
    return Fail(ErrorCode::kDataLoss, "truncated record header (%zu of %zu bytes)", got,
                kRecordHeaderBytes);
  }
  std::uint16_t type = 0, flags = 0;
  std::uint32_t len = 0;
  std::int64_t stamp = 0;
  std::memcpy(&type, buffer_, 2);
  std::memcpy(&flags, buffer_ + 2, 2);
  std::memcpy(&len, buffer_ + 4, 4);
  std::memcpy(&stamp, buffer_ + 8, 8);
  if (len > kMaxPayloadBytes) {
    return Fail(ErrorCode::kDataLoss, "record length %u exceeds the %zu-byte limit (corrupt)", len,
                kMaxPayloadBytes);
  }
  const std::size_t rest = len + kRecordTrailerBytes;
  const std::size_t body = std::fread(buffer_ + kRecordHeaderBytes, 1, rest, file_);
  if (body < rest) {
    return Fail(ErrorCode::kDataLoss, "truncated %s record (%zu of %zu bytes)",
                RecordTypeName(type), kRecordHeaderBytes + body, kRecordHeaderBytes + rest);
  }
  std::uint32_t crc = 0;
  std::memcpy(&crc, buffer_ + kRecordHeaderBytes + len, 4);
  if (crc != Crc32(std::span<const std::byte>(buffer_, kRecordHeaderBytes + len))) {
    return Fail(ErrorCode::kDataLoss, "record CRC mismatch (type %u, %s)", type,
                RecordTypeName(type));
  }
  if (flags != 0) return Fail(ErrorCode::kDataLoss, "record flags %u are not 0", flags);
  const std::span<const std::byte> payload(buffer_ + kRecordHeaderBytes, len);
  if (Status s = DecodeRecord(type, stamp, payload, out.value); !s.ok()) {
    return Fail(s.code(), "%s", s.c_str());
  }
  out.type = type;
  out.stamp_us = stamp;
  out.offset = offset_;
  out.payload = payload;
  offset_ += kRecordHeaderBytes + rest;
  return ReadOutcome::kRecord;
}

namespace {
std::int64_t MonotonicUs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}
}  // namespace

void ReplayHal::ForwardTruth(const Record& r) noexcept {
  // Ground truth is range-checked like samples (hal::CheckTruePose / CheckTrueScan) and counted
  // by reason; only valid truth reaches the sink.
  hal::RejectReason reason{};
  if (const auto* p = std::get_if<hal::TruePose>(&r.value)) {
    ++true_pose_stats_.received;
    if (!hal::CheckTruePose(*p, Options(), reason)) {
      ++true_pose_stats_.rejected[static_cast<std::size_t>(reason)];
      return;
    }
    ++true_pose_stats_.delivered;
    if (truth_ != nullptr) truth_->OnTruePose(*p);
  } else if (const auto* s = std::get_if<hal::TrueScan>(&r.value)) {
    ++true_scan_stats_.received;
    if (!hal::CheckTrueScan(*s, Options(), reason)) {
      ++true_scan_stats_.rejected[static_cast<std::size_t>(reason)];
      return;
    }
    ++true_scan_stats_.delivered;
    if (truth_ != nullptr) truth_->OnTrueScan(*s);
  }
}

hal::NextResult ReplayHal::DoNext(hal::SensorSample& out, std::int64_t timeout_us) noexcept {
  while (!have_pending_) {
    if (failed_) return {hal::NextOutcome::kEndOfStream, {}};
    Record r;
    const ReadOutcome o = reader_.Next(r);
    if (o == ReadOutcome::kEnd) return {hal::NextOutcome::kEndOfStream, {}};
    if (o == ReadOutcome::kError) {
      failed_ = true;
      return {hal::NextOutcome::kError, reader_.Error()};
    }
    if (r.type < static_cast<std::uint16_t>(RecordType::kDvl) ||
        r.type > static_cast<std::uint16_t>(RecordType::kStatus)) {
      ++skipped_;  // commands, ground truth and types this build does not know
      ForwardTruth(r);
      continue;
    }
    // The reader decoded the payload (a malformed one ended reading above).
    const auto* sample = std::get_if<hal::SensorSample>(&r.value);
    if (sample == nullptr) continue;  // cannot happen: types 1-5 decode to samples
    pending_ = *sample;
    have_pending_ = true;
  }
  if (options_.recorded_speed) {
    // Pace by the step from the previous sample, clamped to [0, 1 s], so that a wild or
    // backwards stamp in the log costs at most a second and never overflows.
    const std::int64_t stamp = hal::StampOf(pending_);
    const std::int64_t now = MonotonicUs();
    if (!paced_start_) {
      paced_start_ = true;
      due_us_ = now;
    } else if (!pending_paced_) {
      std::int64_t step = 0;
      if (__builtin_sub_overflow(stamp, last_stamp_us_, &step) || step < 0) step = 0;
      due_us_ += step > 1000000 ? 1000000 : step;
    }
    pending_paced_ = true;
    last_stamp_us_ = stamp;
    const std::int64_t wait = due_us_ - now;
    if (wait > 0) {
      const std::int64_t sleep_us = wait < timeout_us ? wait : timeout_us;
      timespec ts{static_cast<time_t>(sleep_us / 1000000),
                  static_cast<long>(sleep_us % 1000000) * 1000};
      nanosleep(&ts, nullptr);
      if (sleep_us < wait) return {hal::NextOutcome::kTimeout, {}};
    }
  }
  out = pending_;
  have_pending_ = false;
  pending_paced_ = false;
  return {hal::NextOutcome::kSample, {}};
}

}  // namespace glossy::hal::replay
