// SPDX-License-Identifier: MIT
#include "dds_hal/dds_hal.hpp"

#include <dds/dds.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include "geometry/se3.hpp"
#include "io/file.hpp"
#include "hauv.h"

namespace glossy::dds_hal {

namespace {

constexpr int kRing = 32;  // per-stream buffer between DDS and Next()

using Dvl = hauv_msg_dds__Dvl_;
using Imu = sensor_msgs_msg_dds__Imu_;
using Pressure = sensor_msgs_msg_dds__FluidPressure_;
using Scan = sensor_msgs_msg_dds__LaserScan_;
using VStatus = hauv_msg_dds__VehicleStatus_;
using Traj = hauv_msg_dds__Trajectory_;

const dds_topic_descriptor_t* const kDesc[hal::kStreamCount] = {
    &hauv_msg_dds__Dvl__desc, &sensor_msgs_msg_dds__Imu__desc,
    &sensor_msgs_msg_dds__FluidPressure__desc, &sensor_msgs_msg_dds__LaserScan__desc,
    &hauv_msg_dds__VehicleStatus__desc};
const char* const kTopic[hal::kStreamCount] = {kDvlTopic, kImuTopic, kPressureTopic, kSonarTopic,
                                               kStatusTopic};
char kFrameDvl[] = "hauv/dvl";
char kFrameImu[] = "hauv/ahrs";
char kFramePressure[] = "hauv/pressure";
char kFrameSonar[] = "hauv/sonar";
char kFrameBase[] = "hauv/base";
char kFrameWorld[] = "world";

Status DdsError(const char* what, dds_return_t rc) {
  return Status::Error(ErrorCode::kUnavailable, "DDS: %s failed: %s", what, dds_strretcode(rc));
}

Status DdsError(const char* call, const char* topic, dds_return_t rc) {
  return Status::Error(ErrorCode::kUnavailable, "DDS: %s on %s failed: %s", call, topic,
                       dds_strretcode(rc));
}

builtin_interfaces_msg_dds__Time_ ToTime(std::int64_t us) {
  builtin_interfaces_msg_dds__Time_ t{};
  std::int64_t sec = us / 1000000, rem = us % 1000000;
  if (rem < 0) {
    rem += 1000000;
    --sec;
  }
  t.sec = static_cast<std::int32_t>(sec);
  t.nanosec = static_cast<std::uint32_t>(rem * 1000);
  return t;
}

std::int64_t FromTime(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<std::int64_t>(t.sec) * 1000000 + static_cast<std::int64_t>(t.nanosec / 1000);
}

std::uint32_t SeqFromStamp(std::int64_t stamp_us, std::int64_t period_us) {
  if (period_us <= 0) return 0;
  return static_cast<std::uint32_t>((stamp_us + period_us / 2) / period_us);
}

// Allocates a float sequence buffer of `n` (owned by Cyclone's allocator, freed by it).
void AllocFloats(dds_sequence_float& s, std::uint32_t n) {
  s._buffer = dds_sequence_float_allocbuf(n);
  s._maximum = n;
  s._length = 0;
  s._release = true;
}

// A QoS object, deleted when it goes out of scope.
using Qos = std::unique_ptr<dds_qos_t, decltype(&dds_delete_qos)>;

Qos SensorQos(std::uint32_t depth) {
  Qos q(dds_create_qos(), &dds_delete_qos);
  dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, static_cast<std::int32_t>(depth));
  return q;
}

Qos CommandQos() {
  Qos q(dds_create_qos(), &dds_delete_qos);
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  return q;
}

// Domains this process created, by id: the configuration they were made from, and how many
// participants use them. The last one to close deletes the domain.
struct DomainEntry {
  std::string xml;
  int users = 0;
  dds_entity_t handle = 0;
};
std::mutex g_domains_mutex;
std::map<std::uint32_t, DomainEntry>& Domains() {
  static std::map<std::uint32_t, DomainEntry> domains;
  return domains;
}

void ReleaseDomain(std::uint32_t id) {
  std::lock_guard<std::mutex> lock(g_domains_mutex);
  auto it = Domains().find(id);
  if (it == Domains().end()) return;
  if (--it->second.users == 0) {
    dds_delete(it->second.handle);
    Domains().erase(it);
  }
}

// True when `value` names the loopback interface or address.
bool IsLoopback(const std::string& value) {
  return value == "lo" || value == "localhost" || value.rfind("127.", 0) == 0 || value == "::1";
}

// The value of attribute `name` inside the tag text, or "" when absent.
std::string Attribute(const std::string& tag, const char* name) {
  const std::string key = std::string(" ") + name + "=\"";
  const std::size_t at = tag.find(key);
  if (at == std::string::npos) return {};
  const std::size_t start = at + key.size();
  const std::size_t end = tag.find('"', start);
  return end == std::string::npos ? std::string() : tag.substr(start, end - start);
}

}  // namespace

struct DdsState {
  std::uint32_t domain_id = 0;
  bool holds_domain = false;
  dds_entity_t participant = 0;
  dds_entity_t topics[hal::kStreamCount] = {};
  dds_entity_t traj_topic = 0;
  dds_entity_t readers[hal::kStreamCount] = {};
  dds_entity_t writers[hal::kStreamCount] = {};
  dds_entity_t traj_reader = 0, traj_writer = 0;
  dds_entity_t waitset = 0;
  // Preallocated samples for take (Cyclone may grow their buffers; freed at close).
  Dvl dvl{};
  Imu imu{};
  Pressure pressure{};
  Scan scan{};
  VStatus status{};
  Traj traj{};
  // Per-stream buffers of converted samples, oldest first.
  std::array<std::array<hal::SensorSample, kRing>, hal::kStreamCount> ring{};
  std::array<int, hal::kStreamCount> head{}, count{};
  std::array<std::uint64_t, hal::kStreamCount> overflows{};

  ~DdsState() {
    if (participant > 0) dds_delete(participant);
    if (holds_domain) ReleaseDomain(domain_id);
    dds_sample_free(&scan, &sensor_msgs_msg_dds__LaserScan__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&dvl, &hauv_msg_dds__Dvl__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&imu, &sensor_msgs_msg_dds__Imu__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&pressure, &sensor_msgs_msg_dds__FluidPressure__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&status, &hauv_msg_dds__VehicleStatus__desc, DDS_FREE_CONTENTS);
    dds_sample_free(&traj, &hauv_msg_dds__Trajectory__desc, DDS_FREE_CONTENTS);
  }
};

// Largest DDS configuration read (the loopback one is under 2 KB).
constexpr std::uint64_t kMaxDdsConfigBytes = 1ull << 20;

Status ReadLoopbackConfig(const std::string& path, std::string& xml) {
  if (path.empty()) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "no DDS configuration file given (hal.dds_config_file); refusing to "
                         "start a participant on Cyclone's default configuration");
  }
  Result<std::string> text = io::ReadRegularFile(path, kMaxDdsConfigBytes, "DDS configuration");
  if (!text.ok()) return text.status();
  xml = std::move(*text);
  // Every interface, interface address and peer must be the loopback; multicast must be off.
  auto refuse = [&](const char* why) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "%s: not a loopback-only DDS configuration: %s", path.c_str(), why);
  };
  if (xml.find("<AllowMulticast>false</AllowMulticast>") == std::string::npos) {
    return refuse("needs <AllowMulticast>false</AllowMulticast>");
  }
  int interfaces = 0;
  for (std::size_t at = xml.find("<NetworkInterface "); at != std::string::npos;
       at = xml.find("<NetworkInterface ", at + 1)) {
    const std::string tag = xml.substr(at, xml.find('>', at) - at);
    const std::string name = Attribute(tag, "name"), address = Attribute(tag, "address");
    if (!(IsLoopback(name) || (name.empty() && IsLoopback(address)))) {
      return refuse("a NetworkInterface other than lo / 127.0.0.1");
    }
    ++interfaces;
  }
  for (std::size_t at = xml.find("<NetworkInterfaceAddress>"); at != std::string::npos;
       at = xml.find("<NetworkInterfaceAddress>", at + 1)) {
    const std::size_t start = at + std::strlen("<NetworkInterfaceAddress>");
    if (!IsLoopback(xml.substr(start, xml.find('<', start) - start))) {
      return refuse("a NetworkInterfaceAddress other than lo / 127.0.0.1");
    }
    ++interfaces;
  }
  if (interfaces == 0) return refuse("no NetworkInterface lo");
  for (std::size_t at = xml.find("<Peer "); at != std::string::npos; at = xml.find("<Peer ", at + 1)) {
    const std::string tag = xml.substr(at, xml.find('>', at) - at);
    if (!IsLoopback(Attribute(tag, "address"))) return refuse("a Peer that is not on 127.0.0.1");
  }
  return Status::Ok();
}

namespace {

Status OpenParticipant(const DdsOptions& o, DdsState& s);
void PrepareSamples(DdsState& s);

// A fresh state with its preallocated samples, the participant and the topics.
Status OpenState(const DdsOptions& o, std::unique_ptr<DdsState>& state) {
  state = std::make_unique<DdsState>();
  PrepareSamples(*state);
  return OpenParticipant(o, *state);
}

Status OpenParticipant(const DdsOptions& o, DdsState& s) {
  std::string xml;
  GLOSSY_RETURN_IF_ERROR(ReadLoopbackConfig(o.config_file, xml));
  {
    std::lock_guard<std::mutex> lock(g_domains_mutex);
    auto it = Domains().find(o.domain_id);
    if (it == Domains().end()) {
      const dds_entity_t domain = dds_create_domain(o.domain_id, xml.c_str());
      if (domain < 0) {
        return Status::Error(ErrorCode::kUnavailable, "%s: dds_create_domain(%u) failed: %s",
                             o.config_file.c_str(), o.domain_id, dds_strretcode(domain));
      }
      it = Domains().emplace(o.domain_id, DomainEntry{xml, 0, domain}).first;
    } else if (it->second.xml != xml) {
      return Status::Error(ErrorCode::kFailedPrecondition,
                           "%s: DDS domain %u already runs in this process with another configuration",
                           o.config_file.c_str(), o.domain_id);
    }
    ++it->second.users;
    s.domain_id = o.domain_id;
    s.holds_domain = true;
  }
  // The domain exists with the checked loopback configuration; the participant joins it.
  s.participant = dds_create_participant(o.domain_id, nullptr, nullptr);
  if (s.participant < 0) return DdsError("create_participant", s.participant);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    s.topics[k] = dds_create_topic(s.participant, kDesc[k], kTopic[k], nullptr, nullptr);
    if (s.topics[k] < 0) return DdsError("dds_create_topic", kTopic[k], s.topics[k]);
  }
  s.traj_topic = dds_create_topic(s.participant, &hauv_msg_dds__Trajectory__desc,
                                  kTrajectoryTopic, nullptr, nullptr);
  if (s.traj_topic < 0) return DdsError("dds_create_topic", kTrajectoryTopic, s.traj_topic);
  return Status::Ok();
}

void PrepareSamples(DdsState& s) {
  AllocFloats(s.scan.ranges, hal::kMaxBeams);
  AllocFloats(s.scan.intensities, hal::kMaxBeams);
  s.traj.waypoints._buffer = dds_sequence_hauv_msg_dds__Waypoint__allocbuf(hal::kMaxWaypoints);
  s.traj.waypoints._maximum = hal::kMaxWaypoints;
  s.traj.waypoints._release = true;
}

}  // namespace

// ---------------------------------------------------------------- DdsHal

DdsHal::DdsHal(const DdsOptions& options)
    : hal::SensorSource(options.validation), options_(options) {}

DdsHal::~DdsHal() = default;

Status DdsHal::Open() {
  GLOSSY_RETURN_IF_ERROR(OpenState(options_, state_));
  DdsState& s = *state_;
  const Qos q = SensorQos(options_.history_depth);
  s.waitset = dds_create_waitset(s.participant);
  if (s.waitset < 0) return DdsError("create_waitset", s.waitset);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    s.readers[k] = dds_create_reader(s.participant, s.topics[k], q.get(), nullptr);
    if (s.readers[k] < 0) return DdsError("dds_create_reader", kTopic[k], s.readers[k]);
    const dds_entity_t cond = dds_create_readcondition(s.readers[k], DDS_ANY_STATE);
    if (cond < 0) return DdsError("dds_create_readcondition", cond);
    if (const dds_return_t rc = dds_waitset_attach(s.waitset, cond, k); rc < 0) {
      return DdsError("dds_waitset_attach", rc);
    }
  }
  s.traj_writer = dds_create_writer(s.participant, s.traj_topic, CommandQos().get(), nullptr);
  if (s.traj_writer < 0) return DdsError("dds_create_writer", kTrajectoryTopic, s.traj_writer);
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
  dds_sample_lost_status_t lost{};
  if (dds_get_sample_lost_status(state_->readers[k], &lost) == DDS_RETCODE_OK)
    out.samples_lost = lost.total_count;
  dds_sample_rejected_status_t rej{};
  if (dds_get_sample_rejected_status(state_->readers[k], &rej) == DDS_RETCODE_OK)
    out.samples_rejected = rej.total_count;
  out.local_overflows = state_->overflows[static_cast<std::size_t>(k)];
  return out;
}

void DdsHal::Drain() noexcept {
  DdsState& s = *state_;
  for (int k = 0; k < hal::kStreamCount; ++k) {
    auto& count = s.count[static_cast<std::size_t>(k)];
    for (;;) {
      void* buf[1];
      dds_sample_info_t info[1];
      switch (static_cast<hal::Stream>(k)) {
        case hal::Stream::kDvl: buf[0] = &s.dvl; break;
        case hal::Stream::kAttitude: buf[0] = &s.imu; break;
        case hal::Stream::kDepth: buf[0] = &s.pressure; break;
        case hal::Stream::kSonar: buf[0] = &s.scan; break;
        case hal::Stream::kStatus: buf[0] = &s.status; break;
      }
      if (count >= kRing) {
        // Leave it in the reader's history; count that we could not take it.
        // Mark one waiting sample read, so that each is counted once however often we look.
        dds_sample_info_t peek[1];
        void* pb[1] = {buf[0]};
        if (dds_read_mask(s.readers[k], pb, peek, 1, 1, DDS_NOT_READ_SAMPLE_STATE) > 0) {
          ++s.overflows[static_cast<std::size_t>(k)];
        }
        break;
      }
      if (dds_take(s.readers[k], buf, info, 1, 1) <= 0) break;
      if (!info[0].valid_data) continue;
      hal::SensorSample out;
      switch (static_cast<hal::Stream>(k)) {
        case hal::Stream::kDvl: {
          hal::DvlSample d;
          d.stamp_us = FromTime(s.dvl.header.stamp);
          d.seq = s.dvl.seq;
          d.vx_mps = s.dvl.velocity.x;
          d.vy_mps = s.dvl.velocity.y;
          d.vz_mps = s.dvl.velocity.z;
          d.bottom_lock = s.dvl.bottom_lock;
          d.altitude_m = s.dvl.altitude;
          out = d;
          break;
        }
        case hal::Stream::kAttitude: {
          hal::AttitudeSample a;
          a.stamp_us = FromTime(s.imu.header.stamp);
          a.seq = SeqFromStamp(a.stamp_us, options_.attitude_period_us);
          const Eigen::Quaterniond q(s.imu.orientation.w, s.imu.orientation.x, s.imu.orientation.y,
                                     s.imu.orientation.z);
          if (std::fabs(q.norm() - 1.0) > 1e-3 || !std::isfinite(q.norm())) {
            a.roll_rad = std::numeric_limits<double>::quiet_NaN();  // rejected as non-finite
          } else {
            const geometry::EulerZYX e = geometry::ToEulerZYX(q.normalized().toRotationMatrix());
            a.roll_rad = e.roll_rad;
            a.pitch_rad = e.pitch_rad;
            a.yaw_rad = e.yaw_rad;
          }
          a.roll_rate_rps = s.imu.angular_velocity.x;
          a.pitch_rate_rps = s.imu.angular_velocity.y;
          a.yaw_rate_rps = s.imu.angular_velocity.z;
          out = a;
          break;
        }
        case hal::Stream::kDepth: {
          hal::DepthSample d;
          d.stamp_us = FromTime(s.pressure.header.stamp);
          d.seq = SeqFromStamp(d.stamp_us, options_.depth_period_us);
          d.pressure_pa = s.pressure.fluid_pressure;
          out = d;
          break;
        }
        case hal::Stream::kSonar: {
          hal::SonarScan sc;
          sc.stamp_us = FromTime(s.scan.header.stamp);
          const double period_s = s.scan.scan_time > 0 ? static_cast<double>(s.scan.scan_time) : 0.1;
          sc.seq = SeqFromStamp(sc.stamp_us, std::llround(period_s * 1e6));
          const std::uint32_t n = s.scan.ranges._length;
          sc.fan = options_.fan;
          sc.fan.beam_count = static_cast<std::uint16_t>(n > 0xFFFF ? 0xFFFF : n);
          sc.fan.fov_rad = static_cast<double>(s.scan.angle_max) - static_cast<double>(s.scan.angle_min);
          sc.fan.min_range_m = static_cast<double>(s.scan.range_min);
          sc.fan.max_range_m = static_cast<double>(s.scan.range_max);
          const double inc = static_cast<double>(s.scan.angle_increment);
          if (n > 1 && std::fabs(inc * (n - 1) - sc.fan.fov_rad) > 1e-4) sc.fan.fov_rad = -1;  // inconsistent fan
          if (s.scan.intensities._length != n) sc.fan.fov_rad = -1;
          const std::uint32_t m = n < hal::kMaxBeams ? n : hal::kMaxBeams;
          for (std::uint32_t i = 0; i < m; ++i) {
            const float r = s.scan.ranges._buffer[i];
            // REP 117: ±inf (nothing within range / too close) and NaN (invalid) are no return.
            sc.range_m[i] = std::isfinite(r) ? r : hal::SonarScan::kNoReturn;
            sc.intensity[i] = i < s.scan.intensities._length ? s.scan.intensities._buffer[i] : 0.0F;
          }
          out = sc;
          break;
        }
        case hal::Stream::kStatus: {
          hal::VehicleStatus v;
          v.stamp_us = FromTime(s.status.header.stamp);
          v.seq = s.status.seq;
          v.trajectory_id = s.status.trajectory_id;
          v.waypoint_index = s.status.waypoint_index;
          v.idle = s.status.idle;
          v.collision = s.status.collision;
          v.collisions = s.status.collisions;
          v.waypoints_abandoned = s.status.waypoints_abandoned;
          out = v;
          break;
        }
      }
      const auto kk = static_cast<std::size_t>(k);
      s.ring[kk][static_cast<std::size_t>((s.head[kk] + count) % kRing)] = out;
      ++count;
    }
  }
}

hal::NextResult DdsHal::DoNext(hal::SensorSample& out, std::int64_t timeout_us) noexcept {
  if (state_ == nullptr || state_->participant <= 0) {
    return {hal::NextOutcome::kError,
            Status::Error(ErrorCode::kFailedPrecondition, "DdsHal: Open() was not called or failed")};
  }
  DdsState& s = *state_;
  hal::SteadyClock clock;
  const std::int64_t deadline = clock.NowUs() + (timeout_us < hal::kMaxWaitUs ? timeout_us : hal::kMaxWaitUs);
  for (;;) {
    Drain();
    int best = -1;
    std::int64_t best_stamp = 0;
    for (int k = 0; k < hal::kStreamCount; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      if (s.count[kk] == 0) continue;
      const std::int64_t st = hal::StampOf(s.ring[kk][static_cast<std::size_t>(s.head[kk])]);
      if (best < 0 || st < best_stamp) {
        best = k;
        best_stamp = st;
      }
    }
    if (best >= 0) {
      const auto kk = static_cast<std::size_t>(best);
      out = s.ring[kk][static_cast<std::size_t>(s.head[kk])];
      s.head[kk] = (s.head[kk] + 1) % kRing;
      --s.count[kk];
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
  Traj t{};
  hauv_msg_dds__Waypoint_ wps[hal::kMaxWaypoints];
  t.header.stamp = ToTime(command.stamp_us);
  t.header.frame_id = kFrameWorld;
  t.id = command.id;
  for (int i = 0; i < command.count; ++i) {
    const hal::Waypoint& w = command.waypoints[static_cast<std::size_t>(i)];
    wps[i].position = {w.x_m, w.y_m, w.z_m};
    wps[i].yaw = w.yaw_rad;
    wps[i].speed = w.speed_mps;
  }
  t.waypoints._buffer = wps;
  t.waypoints._length = command.count;
  t.waypoints._maximum = command.count;
  t.waypoints._release = false;
  const dds_return_t rc = dds_write(state_->traj_writer, &t);
  return rc < 0 ? DdsError("write trajectory", rc) : Status::Ok();
}

// ---------------------------------------------------------------- DdsVehicleLink

DdsVehicleLink::DdsVehicleLink(const DdsOptions& options) : options_(options) {}
DdsVehicleLink::~DdsVehicleLink() = default;

Status DdsVehicleLink::Open() {
  GLOSSY_RETURN_IF_ERROR(OpenState(options_, state_));
  DdsState& s = *state_;
  const Qos q = SensorQos(options_.history_depth);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    s.writers[k] = dds_create_writer(s.participant, s.topics[k], q.get(), nullptr);
    if (s.writers[k] < 0) return DdsError("dds_create_writer", kTopic[k], s.writers[k]);
  }
  s.traj_reader = dds_create_reader(s.participant, s.traj_topic, CommandQos().get(), nullptr);
  if (s.traj_reader < 0) return DdsError("dds_create_reader", kTrajectoryTopic, s.traj_reader);
  return Status::Ok();
}

std::uint32_t DdsVehicleLink::SonarSubscribers() const noexcept {
  if (state_ == nullptr) return 0;
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(state_->writers[static_cast<int>(hal::Stream::kSonar)], &st) !=
      DDS_RETCODE_OK)
    return 0;
  return st.current_count;
}

Status DdsVehicleLink::Publish(const hal::SensorSample& sample) noexcept {
  if (state_ == nullptr || state_->participant <= 0) {
    return Status::Error(ErrorCode::kFailedPrecondition, "DdsVehicleLink: not open");
  }
  DdsState& s = *state_;
  const int k = static_cast<int>(hal::StreamOf(sample));
  dds_return_t rc = 0;
  if (const auto* d = std::get_if<hal::DvlSample>(&sample)) {
    Dvl m{};
    m.header.stamp = ToTime(d->stamp_us);
    m.header.frame_id = kFrameDvl;
    m.seq = d->seq;
    m.velocity = {d->vx_mps, d->vy_mps, d->vz_mps};
    m.bottom_lock = d->bottom_lock;
    m.altitude = d->altitude_m;
    rc = dds_write(s.writers[k], &m);
  } else if (const auto* a = std::get_if<hal::AttitudeSample>(&sample)) {
    Imu m{};
    m.header.stamp = ToTime(a->stamp_us);
    m.header.frame_id = kFrameImu;
    const Eigen::Quaterniond q(geometry::FromEulerZYX(a->roll_rad, a->pitch_rad, a->yaw_rad));
    m.orientation = {q.x(), q.y(), q.z(), q.w()};
    m.angular_velocity = {a->roll_rate_rps, a->pitch_rate_rps, a->yaw_rate_rps};
    m.linear_acceleration_covariance[0] = -1;  // ROS: not provided
    rc = dds_write(s.writers[k], &m);
  } else if (const auto* p = std::get_if<hal::DepthSample>(&sample)) {
    Pressure m{};
    m.header.stamp = ToTime(p->stamp_us);
    m.header.frame_id = kFramePressure;
    m.fluid_pressure = p->pressure_pa;
    rc = dds_write(s.writers[k], &m);
  } else if (const auto* sc = std::get_if<hal::SonarScan>(&sample)) {
    Scan m{};
    float ranges[hal::kMaxBeams], intens[hal::kMaxBeams];
    const std::uint32_t n = sc->fan.beam_count <= hal::kMaxBeams ? sc->fan.beam_count : 0;
    m.header.stamp = ToTime(sc->stamp_us);
    m.header.frame_id = kFrameSonar;
    m.angle_min = static_cast<float>(-0.5 * sc->fan.fov_rad);
    m.angle_max = static_cast<float>(0.5 * sc->fan.fov_rad);
    m.angle_increment = n > 1 ? static_cast<float>(sc->fan.fov_rad / (n - 1)) : 0.0F;
    m.scan_time = static_cast<float>(static_cast<double>(options_.sonar_period_us) * 1e-6);
    m.range_min = static_cast<float>(sc->fan.min_range_m);
    m.range_max = static_cast<float>(sc->fan.max_range_m);
    for (std::uint32_t i = 0; i < n; ++i) {
      ranges[i] = sc->range_m[i] == hal::SonarScan::kNoReturn ? std::numeric_limits<float>::infinity()
                                                              : sc->range_m[i];
      intens[i] = sc->intensity[i];
    }
    m.ranges = {n, n, ranges, false};
    m.intensities = {n, n, intens, false};
    rc = dds_write(s.writers[k], &m);
  } else if (const auto* v = std::get_if<hal::VehicleStatus>(&sample)) {
    VStatus m{};
    m.header.stamp = ToTime(v->stamp_us);
    m.header.frame_id = kFrameBase;
    m.seq = v->seq;
    m.trajectory_id = v->trajectory_id;
    m.waypoint_index = v->waypoint_index;
    m.idle = v->idle;
    m.collision = v->collision;
    m.collisions = v->collisions;
    m.waypoints_abandoned = v->waypoints_abandoned;
    rc = dds_write(s.writers[k], &m);
  }
  return rc < 0 ? DdsError("write", rc) : Status::Ok();
}

bool DdsVehicleLink::TakeCommand(hal::Trajectory& out) noexcept {
  if (state_ == nullptr || state_->traj_reader <= 0) return false;
  DdsState& s = *state_;
  bool got = false;
  for (;;) {
    void* buf[1] = {&s.traj};
    dds_sample_info_t info[1];
    if (dds_take(s.traj_reader, buf, info, 1, 1) <= 0) break;
    if (!info[0].valid_data) continue;
    out = {};
    out.stamp_us = FromTime(s.traj.header.stamp);
    out.id = s.traj.id;
    const std::uint32_t n = s.traj.waypoints._length;
    out.count = static_cast<std::uint16_t>(n <= hal::kMaxWaypoints ? n : 0);
    for (std::uint32_t i = 0; i < out.count; ++i) {
      const auto& w = s.traj.waypoints._buffer[i];
      out.waypoints[i] = {w.position.x, w.position.y, w.position.z, w.yaw, w.speed};
    }
    got = true;
  }
  return got;
}

}  // namespace glossy::dds_hal
