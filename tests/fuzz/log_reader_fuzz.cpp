// SPDX-License-Identifier: MIT
// libFuzzer target: the log reader and every payload decoder on arbitrary bytes. Whatever the
// input, reading ends in kEnd or kError with a message; nothing crashes, hangs or reads out of
// bounds (built with ASan + UBSan).
#include <cstddef>
#include <cstdint>
#include <span>

#include "replay/log_format.hpp"
#include "replay/replay_hal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace glossy;
  replay::LogReader reader;
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data), size);
  if (!reader.OpenMemory(bytes).ok()) return 0;
  replay::Record rec;
  replay::ReadOutcome o;
  while ((o = reader.Next(rec)) == replay::ReadOutcome::kRecord) {
    const auto type = static_cast<replay::RecordType>(rec.type);
    if (rec.type >= 1 && rec.type <= 5) {
      hal::SensorSample s;
      if (replay::DecodeSample(type, rec.stamp_us, rec.payload, s).ok()) {
        hal::RejectReason why{};
        (void)hal::CheckSample(s, hal::ValidationOptions{}, why);
      }
    } else if (type == replay::RecordType::kTrajectory) {
      hal::Trajectory t;
      (void)replay::DecodeTrajectory(rec.stamp_us, rec.payload, t);
    } else if (type == replay::RecordType::kTruePose) {
      hal::TruePose p;
      (void)replay::DecodeTruePose(rec.stamp_us, rec.payload, p);
    } else if (type == replay::RecordType::kTrueScan) {
      hal::TrueScan t;
      (void)replay::DecodeTrueScan(rec.stamp_us, rec.payload, t);
    }
  }
  if (o == replay::ReadOutcome::kError && reader.Error().ok()) __builtin_trap();
  return 0;
}
