// SPDX-License-Identifier: MIT
#include "firmware_app/status_board.hpp"

#include <algorithm>
#include <new>

#include "alloc/allocation_counter.hpp"

namespace glossy::firmware_app {

Status PlanStatus(const config::Config& c, alloc::MemoryPlan& plan) {
  GLOSSY_RETURN_IF_ERROR(plan.Add(StatusBoard::kLine, sizeof(StatusBoard) + alignof(StatusBoard),
                                  "the published snapshot, history and top view, each with "
                                  "the writer's copy, and the back end's part of the snapshot"));
  if (c.web.enabled) {
    GLOSSY_RETURN_IF_ERROR(web::StatusServer::AddToPlan(web::ServerOptionsFromConfig(c), plan));
  }
  return Status::Ok();
}

Result<StatusBoard*> MakeStatusBoard(alloc::MemoryPlan& plan) {
  alloc::Arena* arena = plan.Get(StatusBoard::kLine);
  if (arena == nullptr) {
    return Status::Error(ErrorCode::kFailedPrecondition, "no memory-plan line %s",
                         StatusBoard::kLine);
  }
  Result<void*> raw = arena->Allocate(sizeof(StatusBoard), alignof(StatusBoard));
  if (!raw.ok()) return raw.status();
  return new (raw.value()) StatusBoard();
}

void FillMemory(const alloc::MemoryPlan& plan, status::Snapshot& s) noexcept {
  s.memory_count = static_cast<std::uint32_t>(std::min(plan.LineCount(), s.memory.size()));
  for (std::size_t i = 0; i < s.memory_count; ++i) {
    std::string_view name;
    status::MemoryLine& line = s.memory[i];
    plan.Line(i, name, line.heap, line.stats);
    line.name.Set(name);
  }
  s.heap_allocations_after_seal = alloc::PostSealAllocations();
}

void FillStreams(const std::array<hal::StreamStats, hal::kStreamCount>& streams,
                 std::int64_t now_us, status::Snapshot& s) noexcept {
  s.stream_count =
      static_cast<std::uint32_t>(std::min<std::size_t>(hal::kStreamCount, s.streams.size()));
  for (std::uint32_t i = 0; i < s.stream_count; ++i) {
    const auto stream = static_cast<hal::Stream>(i);
    const hal::StreamStats& st = streams[i];
    status::StreamHealth& h = s.streams[i];
    h.name.Set(hal::StreamName(stream));
    h.accepted = st.delivered;
    h.missed = st.missed;
    h.age_s =
        st.delivered == 0
            ? -1.0
            : static_cast<double>(std::max<std::int64_t>(now_us - st.last_stamp_us, 0)) * 1e-6;
    h.reason_count = static_cast<std::uint32_t>(
        std::min<std::size_t>(hal::kRejectReasonCount, h.rejected.size()));
    for (std::uint32_t r = 0; r < h.reason_count; ++r) {
      h.rejected[r].name.Set(hal::RejectReasonName(static_cast<hal::RejectReason>(r)));
      h.rejected[r].count = st.rejected[r];
    }
  }
}

std::array<double, hal::kStreamCount> SilentAfter(const hal::SensorPeriods& p) noexcept {
  const std::int64_t periods[hal::kStreamCount] = {p.dvl_us, p.attitude_us, p.depth_us, p.sonar_us,
                                                   p.status_us};
  std::array<double, hal::kStreamCount> out{};
  for (std::size_t k = 0; k < out.size(); ++k)
    out[k] = std::max(1.0, 3.0 * static_cast<double>(periods[k]) * 1e-6);
  return out;
}

void FillFrontEndFaults(const nav::DeadReckoning& dr, std::uint64_t blank_scans,
                        std::uint64_t blank_in_row, std::int64_t now_us,
                        const std::array<double, hal::kStreamCount>& silent_after_s,
                        status::Snapshot& s) noexcept {
  const auto add = [&](hal::Stream stream, std::string_view name, std::uint64_t count) {
    const auto i = static_cast<std::uint32_t>(stream);
    if (i >= s.stream_count) return;
    status::StreamHealth& h = s.streams[i];
    if (h.reason_count >= h.rejected.size()) return;
    status::NamedCount& n = h.rejected[h.reason_count++];
    n.name.Set(name);
    n.count = count;
  };
  add(hal::Stream::kDvl, "no_bottom_lock", dr.LostLock());
  add(hal::Stream::kAttitude, "spike", dr.AttitudeSpikes());
  add(hal::Stream::kDepth, "frozen", dr.FrozenReadings());
  add(hal::Stream::kSonar, "no_return", blank_scans);

  s.fault_count = 0;
  const auto fault = [&](std::string_view name, bool active, std::uint64_t count, double seconds) {
    if (s.fault_count >= s.faults.size()) return;
    status::Fault& f = s.faults[s.fault_count++];
    f.name.Set(name);
    f.active = active;
    f.count = count;
    f.seconds = seconds;
  };
  fault("dvl_hold", dr.HoldingAt(now_us), dr.LostLock(), dr.HoldSecondsAt(now_us));
  fault("depth_frozen", dr.DepthFrozen(), dr.FrozenReadings(), dr.DepthFrozenSeconds());
  fault("attitude_spikes", dr.LastSpikeUs() > 0 && now_us - dr.LastSpikeUs() < 1000000,
        dr.AttitudeSpikes(), 0);
  fault("sonar_blind", blank_in_row >= kBlindScans, blank_scans, 0);
  std::uint64_t silent = 0;
  double oldest = 0;
  for (std::uint32_t i = 0; i < s.stream_count && i < silent_after_s.size(); ++i) {
    const double age = s.streams[i].age_s;
    // A stream that never delivered is silent once the mission is that old.
    const double quiet = age >= 0 ? age : s.mission.elapsed_s;
    if (quiet > silent_after_s[i]) {
      ++silent;
      oldest = std::max(oldest, quiet);
    }
  }
  fault("streams_silent", silent > 0, silent, oldest);
}

}  // namespace glossy::firmware_app
