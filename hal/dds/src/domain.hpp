// SPDX-License-Identifier: MIT
// What DdsHal and DdsVehicleLink share below the conversion: the process's registry of DDS
// domains (each created from a checked loopback configuration, deleted with its last user), a
// participant with the six topics, QoS profiles and error values. Internal to glossy_hal_dds.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <memory>

#include "alloc/status.hpp"
#include "hal/dds/dds_hal.hpp"

namespace glossy::hal::dds::internal {

/// Topic names of the five sensor streams, indexed by hal::Stream.
extern const char* const kSensorTopics[hal::kStreamCount];

/// "DDS: `what` failed: reason".
[[nodiscard]] Status DdsError(const char* what, dds_return_t rc);
/// "DDS: `call` on `topic` failed: reason".
[[nodiscard]] Status DdsError(const char* call, const char* topic, dds_return_t rc);

/// A QoS object, deleted when it goes out of scope.
using Qos = std::unique_ptr<dds_qos_t, decltype(&dds_delete_qos)>;
/// Sensor topics: best effort, keep last `depth`.
[[nodiscard]] Qos SensorQos(std::uint32_t depth);
/// Commands: reliable, transient local, keep last 1 (a restarted vehicle gets the last one).
[[nodiscard]] Qos CommandQos();

/// A participant on the domain of DdsOptions::domain_id, made from the checked loopback
/// configuration, with the five sensor topics and the trajectory topic. Closing it deletes its
/// entities (readers and writers made on it too) and releases the domain.
class Participant {
 public:
  Participant() noexcept = default;
  ~Participant() { Close(); }
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// Checks the configuration file, joins or creates the domain, creates the participant and
  /// the topics. A domain this process already runs with another configuration is refused.
  [[nodiscard]] Status Open(const DdsOptions& options);
  /// Deletes the participant and its entities and releases the domain (idempotent).
  void Close() noexcept;

  /// The participant entity (≤ 0 when not open).
  [[nodiscard]] dds_entity_t handle() const noexcept { return participant_; }
  /// The topic of sensor stream `s`.
  [[nodiscard]] dds_entity_t topic(hal::Stream s) const noexcept {
    return topics_[static_cast<int>(s)];
  }
  /// The trajectory topic.
  [[nodiscard]] dds_entity_t trajectory_topic() const noexcept { return trajectory_topic_; }

 private:
  std::uint32_t domain_id_ = 0;
  bool holds_domain_ = false;
  dds_entity_t participant_ = 0;
  dds_entity_t topics_[hal::kStreamCount] = {};
  dds_entity_t trajectory_topic_ = 0;
};

}  // namespace glossy::hal::dds::internal
