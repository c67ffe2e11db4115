// SPDX-License-Identifier: MIT
// The Bluefin HAUV link over Cyclone DDS (C API, types from hal/dds/hauv.idl; mapping in
// docs/dds.md). DdsHal is the onboard side (sensors in, trajectories out); DdsVehicleLink is the
// vehicle side (`glossy sim --dds`). Every participant is created on a domain configured from
// an explicit XML file (config/dds/loopback.xml by default), never on Cyclone's default.
// Sources: domain.cpp (configuration check, domain registry, participant), convert.cpp (hal
// messages <-> IDL types, pure functions), dds_hal.cpp (DdsHal), vehicle_link.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "alloc/arena.hpp"
#include "alloc/resource_stats.hpp"
#include "config/config.hpp"
#include "hal/interfaces.hpp"

namespace glossy::hal::dds {

/// Topic names (ROS 2 convention: "rt/" prefix).
inline constexpr const char* kDvlTopic = "rt/hauv/dvl";
inline constexpr const char* kImuTopic = "rt/hauv/imu";
inline constexpr const char* kPressureTopic = "rt/hauv/pressure";
inline constexpr const char* kSonarTopic = "rt/hauv/sonar";
inline constexpr const char* kStatusTopic = "rt/hauv/status";
inline constexpr const char* kTrajectoryTopic = "rt/hauv/trajectory";

/// Where and how to connect.
struct DdsOptions {
  std::string config_file;  ///< Cyclone XML; required (the loopback configuration).
  std::uint32_t domain_id = 0;
  std::uint32_t history_depth = 32;         ///< Keep-last depth of each sensor reader.
  std::uint32_t buffer_depth = 32;          ///< DdsHal's per-stream buffer between DDS and Next().
  std::int64_t attitude_period_us = 50000;  ///< Nominal periods, to number IMU and pressure
  std::int64_t depth_period_us = 100000;    ///< samples (their ROS types carry no sequence).
  std::int64_t sonar_period_us = 100000;    ///< Published as LaserScan scan_time.
  hal::ValidationOptions validation;
  hal::SonarFan fan;  ///< Beam width and mount of the sonar (LaserScan does not carry them).
};

/// The DDS link's settings: hal.dds_config_file and domain, history depth (queues.sonar_depth),
/// the vehicle's nominal sensor periods (hal.*_rate_hz), validation and the sonar fan.
[[nodiscard]] DdsOptions DdsOptionsFromConfig(const config::Config& c);

/// Cyclone's own counters of one reader.
struct DdsReaderStats {
  std::uint64_t samples_lost = 0;      ///< Samples the middleware knows it lost.
  std::uint64_t samples_rejected = 0;  ///< Refused for lack of resources.
  std::uint64_t local_overflows = 0;   ///< Not taken because DdsHal's stream buffer was full.
  /// DdsHal's stream buffer: capacity and use (samples), high-water, and overflows (=
  /// local_overflows: samples left in the reader's history because the buffer was full).
  alloc::ResourceStats buffer;
};

/// Opaque DDS state of each side (entities, preallocated samples, buffers).
struct DdsHalState;
struct DdsLinkState;

/// Onboard side: a SensorSource of the HAUV's sensor topics and a CommandSink for trajectories.
class DdsHal final : public hal::SensorSource, public hal::CommandSink {
 public:
  explicit DdsHal(const DdsOptions& options);
  ~DdsHal() override;

  /// Bytes of arena Open takes for `options` (the memory plan's hal.dds line): one buffer of
  /// buffer_depth SensorSamples per stream.
  [[nodiscard]] static std::size_t RequiredBytes(const DdsOptions& options) noexcept;

  /// Takes the stream buffers from `arena` (RequiredBytes(options)), then creates the domain
  /// from the configuration file, the participant, readers and writer. On failure nothing stays
  /// open and the arena is rewound.
  [[nodiscard]] Status Open(alloc::Arena& arena);
  /// True when a vehicle publishes at least one sensor topic.
  [[nodiscard]] bool VehicleConnected() const noexcept;
  /// Middleware counters of one stream.
  [[nodiscard]] DdsReaderStats ReaderStats(hal::Stream s) const noexcept;

 private:
  hal::NextResult DoNext(hal::SensorSample& out, std::int64_t timeout_us) noexcept override;
  Status DoSend(const hal::Trajectory& command) noexcept override;
  void Drain() noexcept;

  DdsOptions options_;
  std::unique_ptr<DdsHalState> state_;
};

/// Vehicle side: publishes sensor samples, receives trajectory commands.
class DdsVehicleLink {
 public:
  explicit DdsVehicleLink(const DdsOptions& options);
  ~DdsVehicleLink();
  DdsVehicleLink(const DdsVehicleLink&) = delete;
  DdsVehicleLink& operator=(const DdsVehicleLink&) = delete;

  /// Creates the domain, participant, writers and the command reader.
  [[nodiscard]] Status Open();
  /// Publishes one sample on its topic.
  [[nodiscard]] Status Publish(const hal::SensorSample& sample) noexcept;
  /// Takes the newest trajectory command, if one arrived.
  [[nodiscard]] bool TakeCommand(hal::Trajectory& out) noexcept;
  /// Number of matched subscribers of the sonar topic.
  [[nodiscard]] std::uint32_t SonarSubscribers() const noexcept;

 private:
  DdsOptions options_;
  std::unique_ptr<DdsLinkState> state_;
};

/// Reads a Cyclone XML configuration and checks that it keeps DDS on the loopback interface
/// (NetworkInterface "lo" or 127.0.0.1, multicast off); the message names the file.
[[nodiscard]] Status ReadLoopbackConfig(const std::string& path, std::string& xml);

}  // namespace glossy::hal::dds
