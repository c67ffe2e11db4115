// SPDX-License-Identifier: MIT
// libFuzzer target: the log reader and every payload decoder on arbitrary bytes. Whatever the
// input, reading ends in kEnd or kError with a message; nothing crashes, hangs or reads out of
// bounds (built with ASan + UBSan).
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/replay/log_format.hpp"
#include "hal/replay/replay_hal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace glossy;
  hal::replay::LogReader reader;
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data), size);
  if (!reader.OpenMemory(bytes).ok()) return 0;
  hal::replay::Record rec;
  hal::replay::ReadOutcome o;
  while ((o = reader.Next(rec)) == hal::replay::ReadOutcome::kRecord) {
    const auto type = static_cast<hal::replay::RecordType>(rec.type);
    if (rec.type >= 1 && rec.type <= 5) {
      hal::SensorSample s;
      if (hal::replay::DecodeSample(type, rec.stamp_us, rec.payload, s).ok()) {
        hal::RejectReason why{};
        (void)hal::CheckSample(s, hal::ValidationOptions{}, why);
      }
    } else if (type == hal::replay::RecordType::kTrajectory) {
      hal::Trajectory t;
      (void)hal::replay::DecodeTrajectory(rec.stamp_us, rec.payload, t);
    } else if (type == hal::replay::RecordType::kTruePose) {
      hal::TruePose p;
      (void)hal::replay::DecodeTruePose(rec.stamp_us, rec.payload, p);
    } else if (type == hal::replay::RecordType::kTrueScan) {
      hal::TrueScan t;
      (void)hal::replay::DecodeTrueScan(rec.stamp_us, rec.payload, t);
    }
  }
  if (o == hal::replay::ReadOutcome::kError && reader.Error().ok()) __builtin_trap();
  return 0;
}
