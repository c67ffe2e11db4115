// SPDX-License-Identifier: MIT
// DdsHal: the onboard side. Readers of the five sensor topics feed one buffer per stream (an
// alloc::Ring from the arena given to Open); Next hands out the oldest stamp first.
#include "hal/dds/dds_hal.hpp"

#include <dds/dds.h>

#include <array>
#include <memory>

#include "alloc/ring.hpp"
#include "convert.hpp"
#include "domain.hpp"

namespace glossy::hal::dds {

namespace {

using internal::DdsError;
using internal::kSensorTopics;
using SampleRing = alloc::Ring<hal::SensorSample>;

// Allocates a float sequence buffer of `n` (owned by Cyclone's allocator, freed by it).
void AllocFloats(dds_sequence_float& s, std::uint32_t n) {
  s._buffer = dds_sequence_float_allocbuf(n);
  s._maximum = n;
  s._length = 0;
  s._release = true;
}

}  // namespace

struct DdsHalState {
  internal::Participant participant;
  dds_entity_t readers[hal::kStreamCount] = {};
  dds_entity_t traj_writer = 0;
  dds_entity_t waitset = 0;
  // Preallocated samples for take, of fixed size (kMaxBeams floats per scan sequence). They stay
  // on Cyclone's heap: its deserializer grows a sequence it may release (a scan of more beams)
  // and truncates one it may not, which would hide a bad beam count.
  convert::Dvl dvl{};
  convert::Imu imu{};
  convert::Pressure pressure{};
  convert::Scan scan{};
  convert::VStatus status{};
  // Per-stream buffers of converted samples, oldest first (storage from Open's arena).
  std::array<SampleRing, hal::kStreamCount> rings;
  std::array<std::uint64_t, hal::kStreamCount> overflows{};

  DdsHalState() {
    AllocFloats(scan.ranges, hal::kMaxBeams);
    AllocFloats(scan.intensities, hal::kMaxBeams);
  }
  ~DdsHalState() {
    participant.Close();
    dds_sample_free(&scan, &sensor_msgs_msg_dds__LaserScan__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&dvl, &hauv_msg_dds__Dvl__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&imu, &sensor_msgs_msg_dds__Imu__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&pressure, &sensor_msgs_msg_dds__FluidPressure__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&status, &hauv_msg_dds__VehicleStatus__desc, DDS_FREE_CONTENTS);
  }
  DdsHalState(const DdsHalState&) = delete;
  DdsHalState& operator=(const DdsHalState&) = delete;

  // The preallocated sample that stream `k`'s reader takes into.
  void* TakeBuffer(hal::Stream k) noexcept {
    switch (k) {
      case hal::Stream::kDvl:
        return &dvl;
      case hal::Stream::kAttitude:
        return &imu;
      case hal::Stream::kDepth:
        return &pressure;
      case hal::Stream::kSonar:
        return &scan;
      case hal::Stream::kStatus:
        return &status;
    }
    return nullptr;
  }
};

DdsHal::DdsHal(const DdsOptions& options)
    : hal::SensorSource(options.validation), options_(options) {}

DdsHal::~DdsHal() = default;

std::size_t DdsHal::RequiredBytes(const DdsOptions& options) noexcept {
  // buffer_depth is 32 bits and a sample a few KiB: the product cannot wrap 64 bits.
  return hal::kStreamCount * SampleRing::RequiredBytes(options.buffer_depth);
}

Status DdsHal::Open(alloc::Arena& arena) {
  state_.reset();
  const alloc::Arena::Mark mark = arena.GetMark();
  auto state = std::make_unique<DdsHalState>();
  Status status = [&]() -> Status {
    for (SampleRing& ring : state->rings) {
      if (Status s = ring.Init(arena, options_.buffer_depth); !s.ok()) {
        return Status::Error(s.code(), "DdsHal stream buffers (DdsHal::RequiredBytes): %s",
                             s.c_str());
      }
    }
    GLOSSY_RETURN_IF_ERROR(state->participant.Open(options_));
    DdsHalState& s = *state;
    const dds_entity_t participant = s.participant.handle();
    const internal::Qos q = internal::SensorQos(options_.history_depth);
    s.waitset = dds_create_waitset(participant);
    if (s.waitset < 0) return DdsError("create_waitset", s.waitset);
    for (int k = 0; k < hal::kStreamCount; ++k) {
      s.readers[k] = dds_create_reader(
          participant, s.participant.topic(static_cast<hal::Stream>(k)), q.get(), nullptr);
      if (s.readers[k] < 0) return DdsError("dds_create_reader", kSensorTopics[k], s.readers[k]);
      const dds_entity_t cond = dds_create_readcondition(s.readers[k], DDS_ANY_STATE);
      if (cond < 0) return DdsError("dds_create_readcondition", cond);
      if (const dds_return_t rc = dds_waitset_attach(s.waitset, cond, k); rc < 0) {
        return DdsError("dds_waitset_attach", rc);
      }
    }
    s.traj_writer = dds_create_writer(participant, s.participant.trajectory_topic(),
                                      internal::CommandQos().get(), nullptr);
    if (s.traj_writer < 0) return DdsError("dds_create_writer", kTrajectoryTopic, s.traj_writer);
    return Status::Ok();
  }();
  if (!status.ok()) {
    state.reset();  // closes what was opened, releases the domain
    (void)arena.Rewind(mark);
    return status;
  }
  state_ = std::move(state);
  return Status::Ok();
}

bool DdsHal::VehicleConnected() const noexcept {
  if (state_ == nullptr) return false;
  for (dds_entity_t r : state_->readers) {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(r, &st) == DDS_RETCODE_OK && st.current_count > 0)
      return true;
  }
  return false;
}

DdsReaderStats DdsHal::ReaderStats(hal::Stream stream) const noexcept {
  DdsReaderStats out;
  if (state_ == nullptr) return out;
  const int k = static_cast<int>(stream);
  const auto kk = static_cast<std::size_t>(k);
  dds_sample_lost_status_t lost{};
  if (dds_get_sample_lost_status(state_->readers[k], &lost) == DDS_RETCODE_OK)
    out.samples_lost = lost.total_count;
  dds_sample_rejected_status_t rej{};
  if (dds_get_sample_rejected_status(state_->readers[k], &rej) == DDS_RETCODE_OK)
    out.samples_rejected = rej.total_count;
  out.local_overflows = state_->overflows[kk];
  out.buffer = state_->rings[kk].Stats();
  out.buffer.overflows = state_->overflows[kk];
  return out;
}

void DdsHal::Drain() noexcept {
  DdsHalState& s = *state_;
  for (int k = 0; k < hal::kStreamCount; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const auto stream = static_cast<hal::Stream>(k);
    SampleRing& ring = s.rings[kk];
    void* buf[1] = {s.TakeBuffer(stream)};
    for (;;) {
      dds_sample_info_t info[1];
      if (ring.full()) {
        // Leave it in the reader's history; count that we could not take it.
        // Mark one waiting sample read, so that each is counted once however often we look.
        dds_sample_info_t peek[1];
        void* pb[1] = {buf[0]};
        if (dds_read_mask(s.readers[k], pb, peek, 1, 1, DDS_NOT_READ_SAMPLE_STATE) > 0) {
          ++s.overflows[kk];
        }
        break;
      }
      if (dds_take(s.readers[k], buf, info, 1, 1) <= 0) break;
      if (!info[0].valid_data) continue;
      hal::SensorSample out;
      switch (stream) {
        case hal::Stream::kDvl:
          out = convert::FromDds(s.dvl);
          break;
        case hal::Stream::kAttitude:
          out = convert::FromDds(s.imu, options_.attitude_period_us);
          break;
        case hal::Stream::kDepth:
          out = convert::FromDds(s.pressure, options_.depth_period_us);
          break;
        case hal::Stream::kSonar:
          convert::FromDds(s.scan, options_.fan, out.emplace<hal::SonarScan>());
          break;
        case hal::Stream::kStatus:
          out = convert::FromDds(s.status);
          break;
      }
      (void)ring.TryPush(out);  // not full: checked above
    }
  }
}

hal::NextResult DdsHal::DoNext(hal::SensorSample& out, std::int64_t timeout_us) noexcept {
  if (state_ == nullptr || state_->participant.handle() <= 0) {
    return {hal::NextOutcome::kError, Status::Error(ErrorCode::kFailedPrecondition,
                                                    "DdsHal: Open() was not called or failed")};
  }
  DdsHalState& s = *state_;
  hal::SteadyClock clock;
  const std::int64_t deadline =
      clock.NowUs() + (timeout_us < hal::kMaxWaitUs ? timeout_us : hal::kMaxWaitUs);
  for (;;) {
    Drain();
    SampleRing* best = nullptr;
    std::int64_t best_stamp = 0;
    for (SampleRing& ring : s.rings) {
      if (ring.empty()) continue;
      const std::int64_t st = hal::StampOf(ring.Front());
      if (best == nullptr || st < best_stamp) {
        best = &ring;
        best_stamp = st;
      }
    }
    if (best != nullptr) {
      out = best->Front();
      best->Pop();
      return {hal::NextOutcome::kSample, {}};
    }
    const std::int64_t remaining = deadline - clock.NowUs();
    if (remaining <= 0) return {hal::NextOutcome::kTimeout, {}};
    const dds_return_t rc = dds_waitset_wait(s.waitset, nullptr, 0, DDS_USECS(remaining));
    if (rc < 0) return {hal::NextOutcome::kError, DdsError("waitset_wait", rc)};
  }
}

Status DdsHal::DoSend(const hal::Trajectory& command) noexcept {
  if (state_ == nullptr || state_->traj_writer <= 0) {
    return Status::Error(ErrorCode::kFailedPrecondition, "DdsHal: Open() was not called or failed");
  }
  convert::TrajectoryBuffer storage;
  const convert::Traj t = convert::ToDds(command, storage);
  const dds_return_t rc = dds_write(state_->traj_writer, &t);
  return rc < 0 ? DdsError("write trajectory", rc) : Status::Ok();
}

}  // namespace glossy::hal::dds
