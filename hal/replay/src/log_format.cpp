// SPDX-License-Identifier: MIT
#include "hal/replay/log_format.hpp"

#include <bit>
#include <cstring>
#include <type_traits>

#include "alloc/crc32.hpp"

namespace glossy::hal::replay {
namespace {

static_assert(std::endian::native == std::endian::little, "the log format is little-endian");

class Writer {
 public:
  explicit Writer(std::byte* out) : out_(out) {}
  template <class T>
  void Put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    std::memcpy(out_ + n_, &v, sizeof(T));
    n_ += sizeof(T);
  }
  void Pose(const hal::PoseXyzRpy& p) {
    Put(p.x_m);
    Put(p.y_m);
    Put(p.z_m);
    Put(p.roll_rad);
    Put(p.pitch_rad);
    Put(p.yaw_rad);
  }
  [[nodiscard]] std::size_t size() const { return n_; }

 private:
  std::byte* out_;
  std::size_t n_ = 0;
};

class Reader {
 public:
  explicit Reader(std::span<const std::byte> in) : in_(in) {}
  template <class T>
  bool Get(T& v) {
    static_assert(std::is_arithmetic_v<T>);
    if (in_.size() - n_ < sizeof(T)) return ok_ = false;
    std::memcpy(&v, in_.data() + n_, sizeof(T));
    n_ += sizeof(T);
    return true;
  }
  bool GetBool(bool& b) {
    std::uint8_t v = 0;
    if (!Get(v)) return false;
    if (v > 1) return ok_ = false;
    b = v == 1;
    return true;
  }
  bool Pose(hal::PoseXyzRpy& p) {
    return Get(p.x_m) && Get(p.y_m) && Get(p.z_m) && Get(p.roll_rad) && Get(p.pitch_rad) &&
           Get(p.yaw_rad);
  }
  // True when everything parsed and nothing is left over.
  [[nodiscard]] bool Done() const { return ok_ && n_ == in_.size(); }

 private:
  std::span<const std::byte> in_;
  std::size_t n_ = 0;
  bool ok_ = true;
};

Status Bad(const char* what) {
  return Status::Error(ErrorCode::kDataLoss, "%s payload is malformed (wrong length or value)",
                       what);
}

}  // namespace

const char* RecordTypeName(std::uint16_t type) noexcept {
  switch (static_cast<RecordType>(type)) {
    case RecordType::kDvl:
      return "dvl";
    case RecordType::kAttitude:
      return "attitude";
    case RecordType::kDepth:
      return "depth";
    case RecordType::kSonar:
      return "sonar";
    case RecordType::kStatus:
      return "status";
    case RecordType::kTrajectory:
      return "trajectory";
    case RecordType::kTruePose:
      return "true_pose";
    case RecordType::kTrueScan:
      return "true_scan";
  }
  return "unknown";
}

void EncodeHeader(const LogHeader& h, std::span<std::byte, kHeaderBytes> out) noexcept {
  Writer w(out.data());
  for (char c : kMagic) w.Put(static_cast<std::uint8_t>(c));
  w.Put(h.version);
  w.Put(static_cast<std::uint32_t>(kHeaderBytes));
  w.Put(h.config_hash);
  w.Put(static_cast<std::uint32_t>(h.source));
  w.Put(Crc32(std::span<const std::byte>(out.data(), kHeaderBytes - 4)));
}

Status DecodeHeader(std::span<const std::byte> in, LogHeader& h) noexcept {
  if (in.size() < kHeaderBytes) {
    return Status::Error(ErrorCode::kDataLoss,
                         "byte 0: file is %zu bytes, shorter than the %zu-byte header", in.size(),
                         kHeaderBytes);
  }
  if (std::memcmp(in.data(), kMagic, sizeof(kMagic)) != 0) {
    return Status::Error(ErrorCode::kParseError, "byte 0: not a Glossy log (bad magic)");
  }
  Reader r(in.subspan(8, kHeaderBytes - 8));
  std::uint32_t header_bytes = 0, source = 0, crc = 0;
  r.Get(h.version);
  r.Get(header_bytes);
  r.Get(h.config_hash);
  r.Get(source);
  r.Get(crc);
  if (h.version != kVersion) {
    return Status::Error(ErrorCode::kParseError,
                         "byte 8: log version %u, this build reads version %u", h.version,
                         kVersion);
  }
  if (header_bytes != kHeaderBytes) {
    return Status::Error(ErrorCode::kParseError, "byte 12: header size %u, expected %zu",
                         header_bytes, kHeaderBytes);
  }
  if (crc != Crc32(in.first(kHeaderBytes - 4))) {
    return Status::Error(ErrorCode::kDataLoss, "byte 28: header CRC mismatch");
  }
  h.source = source <= 3 ? static_cast<LogSource>(source) : LogSource::kUnknown;
  return Status::Ok();
}

std::size_t EncodeSample(const hal::SensorSample& sample, std::byte* out,
                         RecordType& type) noexcept {
  Writer w(out);
  std::visit(
      [&](const auto& s) {
        using T = std::decay_t<decltype(s)>;
        w.Put(s.seq);
        if constexpr (std::is_same_v<T, hal::DvlSample>) {
          type = RecordType::kDvl;
          w.Put(s.vx_mps);
          w.Put(s.vy_mps);
          w.Put(s.vz_mps);
          w.Put(static_cast<std::uint8_t>(s.bottom_lock));
          w.Put(s.altitude_m);
        } else if constexpr (std::is_same_v<T, hal::AttitudeSample>) {
          type = RecordType::kAttitude;
          w.Put(s.roll_rad);
          w.Put(s.pitch_rad);
          w.Put(s.yaw_rad);
          w.Put(s.roll_rate_rps);
          w.Put(s.pitch_rate_rps);
          w.Put(s.yaw_rate_rps);
        } else if constexpr (std::is_same_v<T, hal::DepthSample>) {
          type = RecordType::kDepth;
          w.Put(s.pressure_pa);
        } else if constexpr (std::is_same_v<T, hal::SonarScan>) {
          type = RecordType::kSonar;
          const std::uint16_t n = s.fan.beam_count <= hal::kMaxBeams ? s.fan.beam_count : 0;
          w.Put(n);
          w.Put(s.fan.fov_rad);
          w.Put(s.fan.beam_width_rad);
          w.Put(s.fan.min_range_m);
          w.Put(s.fan.max_range_m);
          w.Pose(s.fan.mount);
          for (int i = 0; i < n; ++i) {
            w.Put(s.range_m[static_cast<std::size_t>(i)]);
            w.Put(s.intensity[static_cast<std::size_t>(i)]);
          }
        } else {
          type = RecordType::kStatus;
          w.Put(s.trajectory_id);
          w.Put(s.waypoint_index);
          w.Put(static_cast<std::uint8_t>(s.idle));
          w.Put(static_cast<std::uint8_t>(s.collision));
          w.Put(s.collisions);
          w.Put(s.waypoints_abandoned);
        }
      },
      sample);
  return w.size();
}

std::size_t EncodeTrajectory(const hal::Trajectory& t, std::byte* out) noexcept {
  Writer w(out);
  const std::uint16_t n = t.count <= hal::kMaxWaypoints ? t.count : 0;
  w.Put(t.id);
  w.Put(n);
  for (int i = 0; i < n; ++i) {
    const hal::Waypoint& p = t.waypoints[static_cast<std::size_t>(i)];
    w.Put(p.x_m);
    w.Put(p.y_m);
    w.Put(p.z_m);
    w.Put(p.yaw_rad);
    w.Put(p.speed_mps);
  }
  return w.size();
}

std::size_t EncodeTruePose(const hal::TruePose& p, std::byte* out) noexcept {
  Writer w(out);
  w.Pose(p.pose);
  w.Put(p.u_mps);
  w.Put(p.v_mps);
  w.Put(p.w_mps);
  return w.size();
}

std::size_t EncodeTrueScan(const hal::TrueScan& s, std::byte* out) noexcept {
  Writer w(out);
  const std::uint16_t n = s.beam_count <= hal::kMaxBeams ? s.beam_count : 0;
  w.Put(s.seq);
  w.Pose(s.vehicle);
  w.Put(n);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    w.Put(s.hit[k]);
    w.Put(s.point_m[3 * k]);
    w.Put(s.point_m[3 * k + 1]);
    w.Put(s.point_m[3 * k + 2]);
  }
  return w.size();
}

Status DecodeSample(RecordType type, std::int64_t stamp_us, std::span<const std::byte> payload,
                    hal::SensorSample& out) noexcept {
  Reader r(payload);
  switch (type) {
    case RecordType::kDvl: {
      hal::DvlSample s;
      s.stamp_us = stamp_us;
      r.Get(s.seq);
      r.Get(s.vx_mps);
      r.Get(s.vy_mps);
      r.Get(s.vz_mps);
      r.GetBool(s.bottom_lock);
      r.Get(s.altitude_m);
      if (!r.Done()) return Bad("dvl");
      out = s;
      return Status::Ok();
    }
    case RecordType::kAttitude: {
      hal::AttitudeSample s;
      s.stamp_us = stamp_us;
      r.Get(s.seq);
      r.Get(s.roll_rad);
      r.Get(s.pitch_rad);
      r.Get(s.yaw_rad);
      r.Get(s.roll_rate_rps);
      r.Get(s.pitch_rate_rps);
      r.Get(s.yaw_rate_rps);
      if (!r.Done()) return Bad("attitude");
      out = s;
      return Status::Ok();
    }
    case RecordType::kDepth: {
      hal::DepthSample s;
      s.stamp_us = stamp_us;
      r.Get(s.seq);
      r.Get(s.pressure_pa);
      if (!r.Done()) return Bad("depth");
      out = s;
      return Status::Ok();
    }
    case RecordType::kSonar: {
      hal::SonarScan s;
      s.stamp_us = stamp_us;
      std::uint16_t n = 0;
      r.Get(s.seq);
      r.Get(n);
      if (n > hal::kMaxBeams) return Bad("sonar");
      s.fan.beam_count = n;
      r.Get(s.fan.fov_rad);
      r.Get(s.fan.beam_width_rad);
      r.Get(s.fan.min_range_m);
      r.Get(s.fan.max_range_m);
      r.Pose(s.fan.mount);
      for (int i = 0; i < n; ++i) {
        r.Get(s.range_m[static_cast<std::size_t>(i)]);
        r.Get(s.intensity[static_cast<std::size_t>(i)]);
      }
      if (!r.Done()) return Bad("sonar");
      out = s;
      return Status::Ok();
    }
    case RecordType::kStatus: {
      hal::VehicleStatus s;
      s.stamp_us = stamp_us;
      r.Get(s.seq);
      r.Get(s.trajectory_id);
      r.Get(s.waypoint_index);
      r.GetBool(s.idle);
      r.GetBool(s.collision);
      r.Get(s.collisions);
      r.Get(s.waypoints_abandoned);
      if (!r.Done()) return Bad("status");
      out = s;
      return Status::Ok();
    }
    default:
      return Status::Error(ErrorCode::kInvalidArgument, "record type %u is not a sensor sample",
                           static_cast<unsigned>(type));
  }
}

Status DecodeTrajectory(std::int64_t stamp_us, std::span<const std::byte> payload,
                        hal::Trajectory& out) noexcept {
  Reader r(payload);
  out.stamp_us = stamp_us;
  r.Get(out.id);
  r.Get(out.count);
  if (out.count > hal::kMaxWaypoints) return Bad("trajectory");
  for (int i = 0; i < out.count; ++i) {
    hal::Waypoint& p = out.waypoints[static_cast<std::size_t>(i)];
    r.Get(p.x_m);
    r.Get(p.y_m);
    r.Get(p.z_m);
    r.Get(p.yaw_rad);
    r.Get(p.speed_mps);
  }
  return r.Done() ? Status::Ok() : Bad("trajectory");
}

Status DecodeTruePose(std::int64_t stamp_us, std::span<const std::byte> payload,
                      hal::TruePose& out) noexcept {
  Reader r(payload);
  out.stamp_us = stamp_us;
  r.Pose(out.pose);
  r.Get(out.u_mps);
  r.Get(out.v_mps);
  r.Get(out.w_mps);
  return r.Done() ? Status::Ok() : Bad("true_pose");
}

Status DecodeTrueScan(std::int64_t stamp_us, std::span<const std::byte> payload,
                      hal::TrueScan& out) noexcept {
  Reader r(payload);
  out.stamp_us = stamp_us;
  r.Get(out.seq);
  r.Pose(out.vehicle);
  r.Get(out.beam_count);
  if (out.beam_count > hal::kMaxBeams) return Bad("true_scan");
  for (int i = 0; i < out.beam_count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    bool hit = false;
    r.GetBool(hit);  // a boolean: 0 or 1
    out.hit[k] = hit ? 1 : 0;
    r.Get(out.point_m[3 * k]);
    r.Get(out.point_m[3 * k + 1]);
    r.Get(out.point_m[3 * k + 2]);
  }
  return r.Done() ? Status::Ok() : Bad("true_scan");
}

Status DecodeRecord(std::uint16_t type, std::int64_t stamp_us, std::span<const std::byte> payload,
                    RecordValue& out) noexcept {
  switch (static_cast<RecordType>(type)) {
    case RecordType::kDvl:
    case RecordType::kAttitude:
    case RecordType::kDepth:
    case RecordType::kSonar:
    case RecordType::kStatus:
      return DecodeSample(static_cast<RecordType>(type), stamp_us, payload,
                          out.emplace<hal::SensorSample>());
    case RecordType::kTrajectory:
      return DecodeTrajectory(stamp_us, payload, out.emplace<hal::Trajectory>());
    case RecordType::kTruePose:
      return DecodeTruePose(stamp_us, payload, out.emplace<hal::TruePose>());
    case RecordType::kTrueScan:
      return DecodeTrueScan(stamp_us, payload, out.emplace<hal::TrueScan>());
  }
  out.emplace<std::monostate>();
  return Status::Ok();
}

}  // namespace glossy::hal::replay
