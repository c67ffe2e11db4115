// SPDX-License-Identifier: MIT
// DdsVehicleLink: the vehicle side (`glossy sim --dds`). Writers of the five sensor topics and a
// reader of trajectory commands.
#include <dds/dds.h>

#include "convert.hpp"
#include "domain.hpp"
#include "hal/dds/dds_hal.hpp"

namespace glossy::hal::dds {

using internal::DdsError;

struct DdsLinkState {
  internal::Participant participant;
  dds_entity_t writers[hal::kStreamCount] = {};
  dds_entity_t traj_reader = 0;
  // Preallocated command for take (kMaxWaypoints waypoints on Cyclone's heap; Cyclone grows it
  // for a longer command, which FromDds then refuses).
  convert::Traj traj{};

  DdsLinkState() {
    traj.waypoints._buffer = dds_sequence_hauv_msg_dds__Waypoint__allocbuf(hal::kMaxWaypoints);
    traj.waypoints._maximum = hal::kMaxWaypoints;
    traj.waypoints._release = true;
  }
  ~DdsLinkState() {
    participant.Close();
    dds_sample_free(&traj, &hauv_msg_dds__Trajectory__desc, DDS_FREE_CONTENTS);
  }
  DdsLinkState(const DdsLinkState&) = delete;
  DdsLinkState& operator=(const DdsLinkState&) = delete;
};

DdsVehicleLink::DdsVehicleLink(const DdsOptions& options) : options_(options) {}
DdsVehicleLink::~DdsVehicleLink() = default;

Status DdsVehicleLink::Open() {
  state_.reset();
  auto state = std::make_unique<DdsLinkState>();
  DdsLinkState& s = *state;
  GLOSSY_RETURN_IF_ERROR(s.participant.Open(options_));
  const dds_entity_t participant = s.participant.handle();
  const internal::Qos q = internal::SensorQos(options_.history_depth);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    s.writers[k] = dds_create_writer(participant, s.participant.topic(static_cast<hal::Stream>(k)),
                                     q.get(), nullptr);
    if (s.writers[k] < 0) {
      return DdsError("dds_create_writer", internal::kSensorTopics[k], s.writers[k]);
    }
  }
  s.traj_reader = dds_create_reader(participant, s.participant.trajectory_topic(),
                                    internal::CommandQos().get(), nullptr);
  if (s.traj_reader < 0) return DdsError("dds_create_reader", kTrajectoryTopic, s.traj_reader);
  state_ = std::move(state);
  return Status::Ok();
}

std::uint32_t DdsVehicleLink::SonarSubscribers() const noexcept {
  if (state_ == nullptr) return 0;
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(state_->writers[static_cast<int>(hal::Stream::kSonar)],
                                         &st) != DDS_RETCODE_OK)
    return 0;
  return st.current_count;
}

Status DdsVehicleLink::Publish(const hal::SensorSample& sample) noexcept {
  if (state_ == nullptr || state_->participant.handle() <= 0) {
    return Status::Error(ErrorCode::kFailedPrecondition, "DdsVehicleLink: not open");
  }
  const dds_entity_t writer = state_->writers[static_cast<int>(hal::StreamOf(sample))];
  dds_return_t rc = 0;
  if (const auto* d = std::get_if<hal::DvlSample>(&sample)) {
    const convert::Dvl m = convert::ToDds(*d);
    rc = dds_write(writer, &m);
  } else if (const auto* a = std::get_if<hal::AttitudeSample>(&sample)) {
    const convert::Imu m = convert::ToDds(*a);
    rc = dds_write(writer, &m);
  } else if (const auto* p = std::get_if<hal::DepthSample>(&sample)) {
    const convert::Pressure m = convert::ToDds(*p);
    rc = dds_write(writer, &m);
  } else if (const auto* sc = std::get_if<hal::SonarScan>(&sample)) {
    convert::ScanBuffers storage;
    const convert::Scan m = convert::ToDds(*sc, options_.sonar_period_us, storage);
    rc = dds_write(writer, &m);
  } else if (const auto* v = std::get_if<hal::VehicleStatus>(&sample)) {
    const convert::VStatus m = convert::ToDds(*v);
    rc = dds_write(writer, &m);
  }
  return rc < 0 ? DdsError("write", rc) : Status::Ok();
}

bool DdsVehicleLink::TakeCommand(hal::Trajectory& out) noexcept {
  if (state_ == nullptr || state_->traj_reader <= 0) return false;
  DdsLinkState& s = *state_;
  bool got = false;
  for (;;) {
    void* buf[1] = {&s.traj};
    dds_sample_info_t info[1];
    if (dds_take(s.traj_reader, buf, info, 1, 1) <= 0) break;
    if (!info[0].valid_data) continue;
    convert::FromDds(s.traj, out);
    got = true;
  }
  return got;
}

}  // namespace glossy::hal::dds
