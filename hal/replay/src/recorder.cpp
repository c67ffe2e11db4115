// SPDX-License-Identifier: MIT
#include "hal/replay/recorder.hpp"

#include <cerrno>
#include <cstring>

#include "alloc/crc32.hpp"

namespace glossy::hal::replay {

Recorder::~Recorder() { (void)Close(); }

Status Recorder::Open(const std::string& path, const LogHeader& header) {
  (void)Close();
  error_ = Status::Ok();
  stats_ = {};
  path_ = path;
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) {
    return Status::Error(ErrorCode::kIoError, "%s: cannot create: %s", path.c_str(),
                         std::strerror(errno));
  }
  std::setvbuf(file_, stdio_buffer_, _IOFBF, sizeof(stdio_buffer_));
  std::byte h[kHeaderBytes];
  EncodeHeader(header, std::span<std::byte, kHeaderBytes>(h));
  if (std::fwrite(h, 1, kHeaderBytes, file_) != kHeaderBytes) {
    error_ = Status::Error(ErrorCode::kIoError, "%s: cannot write the header", path.c_str());
    return error_;
  }
  stats_.bytes = kHeaderBytes;
  return Status::Ok();
}

Status Recorder::Flush() {
  if (file_ != nullptr && std::fflush(file_) != 0 && error_.ok()) {
    ++stats_.write_errors;
    error_ = Status::Error(ErrorCode::kIoError, "%s: flush failed: %s", path_.c_str(),
                           std::strerror(errno));
  }
  return error_;
}

Status Recorder::Close() {
  if (file_ == nullptr) return error_;
  (void)Flush();
  if (std::fclose(file_) != 0 && error_.ok()) {
    error_ = Status::Error(ErrorCode::kIoError, "%s: close failed", path_.c_str());
  }
  file_ = nullptr;
  return error_;
}

void Recorder::Write(RecordType type, std::int64_t stamp_us, std::size_t payload_bytes) noexcept {
  if (file_ == nullptr) return;
  const auto t = static_cast<std::uint16_t>(type);
  const std::uint16_t flags = 0;
  const auto len = static_cast<std::uint32_t>(payload_bytes);
  std::memcpy(record_, &t, 2);
  std::memcpy(record_ + 2, &flags, 2);
  std::memcpy(record_ + 4, &len, 4);
  std::memcpy(record_ + 8, &stamp_us, 8);
  const std::size_t body = kRecordHeaderBytes + payload_bytes;
  const std::uint32_t crc = Crc32(std::span<const std::byte>(record_, body));
  std::memcpy(record_ + body, &crc, 4);
  const std::size_t total = body + kRecordTrailerBytes;
  if (std::fwrite(record_, 1, total, file_) != total) {
    ++stats_.write_errors;
    if (error_.ok()) {
      error_ = Status::Error(ErrorCode::kIoError, "%s: write failed at byte %llu", path_.c_str(),
                             static_cast<unsigned long long>(stats_.bytes));
    }
    return;
  }
  ++stats_.records;
  stats_.bytes += total;
}

void Recorder::OnSample(const hal::SensorSample& sample) {
  RecordType type{};
  const std::size_t n = EncodeSample(sample, record_ + kRecordHeaderBytes, type);
  Write(type, hal::StampOf(sample), n);
}

void Recorder::OnCommand(const hal::Trajectory& command) {
  Write(RecordType::kTrajectory, command.stamp_us,
        EncodeTrajectory(command, record_ + kRecordHeaderBytes));
}

void Recorder::OnTruePose(const hal::TruePose& pose) {
  Write(RecordType::kTruePose, pose.stamp_us, EncodeTruePose(pose, record_ + kRecordHeaderBytes));
}

void Recorder::OnTrueScan(const hal::TrueScan& scan) {
  Write(RecordType::kTrueScan, scan.stamp_us, EncodeTrueScan(scan, record_ + kRecordHeaderBytes));
}

}  // namespace glossy::hal::replay
