// SPDX-License-Identifier: MIT
// The loopback-configuration check, the registry of DDS domains this process created, and the
// participant with its topics.
#include "domain.hpp"

#include <cstring>
#include <map>
#include <mutex>
#include <string>

#include "hauv.h"
#include "io/file.hpp"

namespace glossy::hal::dds {

namespace {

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

// Joins domain `o.domain_id`, creating it from `xml` (read from o.config_file) when this
// process has none; refuses a domain that runs with another configuration.
Status AcquireDomain(const DdsOptions& o, const std::string& xml) {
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
                         "%s: DDS domain %u already runs in this process with another "
                         "configuration",
                         o.config_file.c_str(), o.domain_id);
  }
  ++it->second.users;
  return Status::Ok();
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

// Largest DDS configuration read (the loopback one is under 2 KB).
constexpr std::uint64_t kMaxDdsConfigBytes = 1ull << 20;

const dds_topic_descriptor_t* const kSensorDescriptors[hal::kStreamCount] = {
    &hauv_msg_dds__Dvl__desc, &sensor_msgs_msg_dds__Imu__desc,
    &sensor_msgs_msg_dds__FluidPressure__desc, &sensor_msgs_msg_dds__LaserScan__desc,
    &hauv_msg_dds__VehicleStatus__desc};

}  // namespace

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
  for (std::size_t at = xml.find("<Peer "); at != std::string::npos;
       at = xml.find("<Peer ", at + 1)) {
    const std::string tag = xml.substr(at, xml.find('>', at) - at);
    if (!IsLoopback(Attribute(tag, "address"))) return refuse("a Peer that is not on 127.0.0.1");
  }
  return Status::Ok();
}

namespace internal {

const char* const kSensorTopics[hal::kStreamCount] = {kDvlTopic, kImuTopic, kPressureTopic,
                                                      kSonarTopic, kStatusTopic};

Status DdsError(const char* what, dds_return_t rc) {
  return Status::Error(ErrorCode::kUnavailable, "DDS: %s failed: %s", what, dds_strretcode(rc));
}

Status DdsError(const char* call, const char* topic, dds_return_t rc) {
  return Status::Error(ErrorCode::kUnavailable, "DDS: %s on %s failed: %s", call, topic,
                       dds_strretcode(rc));
}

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

Status Participant::Open(const DdsOptions& o) {
  Close();
  std::string xml;
  GLOSSY_RETURN_IF_ERROR(ReadLoopbackConfig(o.config_file, xml));
  GLOSSY_RETURN_IF_ERROR(AcquireDomain(o, xml));
  domain_id_ = o.domain_id;
  holds_domain_ = true;
  // The domain exists with the checked loopback configuration; the participant joins it.
  participant_ = dds_create_participant(o.domain_id, nullptr, nullptr);
  if (participant_ < 0) return DdsError("create_participant", participant_);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    topics_[k] =
        dds_create_topic(participant_, kSensorDescriptors[k], kSensorTopics[k], nullptr, nullptr);
    if (topics_[k] < 0) return DdsError("dds_create_topic", kSensorTopics[k], topics_[k]);
  }
  trajectory_topic_ = dds_create_topic(participant_, &hauv_msg_dds__Trajectory__desc,
                                       kTrajectoryTopic, nullptr, nullptr);
  if (trajectory_topic_ < 0) {
    return DdsError("dds_create_topic", kTrajectoryTopic, trajectory_topic_);
  }
  return Status::Ok();
}

void Participant::Close() noexcept {
  if (participant_ > 0) dds_delete(participant_);
  participant_ = 0;
  for (dds_entity_t& t : topics_) t = 0;
  trajectory_topic_ = 0;
  if (holds_domain_) ReleaseDomain(domain_id_);
  holds_domain_ = false;
}

}  // namespace internal
}  // namespace glossy::hal::dds
