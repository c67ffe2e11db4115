// SPDX-License-Identifier: MIT
#include "config/config.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "alloc/fnv1a.hpp"
#include "io/file.hpp"
#include "io/json.hpp"

extern "C" const unsigned char glossy_default_config_json[];
extern "C" const unsigned long glossy_default_config_json_size;

namespace glossy::config {
namespace {

using nlohmann::json;

constexpr std::array<std::string_view, 4> kPolicyNames = {"ours", "no_revisit", "random_revisit",
                                                          "dead_reckoning"};
constexpr std::array<std::string_view, 3> kBackendNames = {"sim", "replay", "dds"};
constexpr std::array<std::string_view, 2> kReplaySpeedNames = {"fast", "recorded"};
constexpr std::array<std::string_view, 2> kAnchorNames = {"middle", "first"};
constexpr std::array<std::string_view, 2> kSimDriftNames = {"per_submap", "continuous"};

// Visits every field with its path and admissible range. One list drives reading, writing,
// the set of known keys and the documentation of ranges, so they cannot drift apart.
template <class Config_, class V>
void VisitFields(Config_& c, V& v) {
  v.Integer("memory.budget_bytes", c.memory.budget_bytes, 1, 64ull << 30);
  v.Boolean("memory.prefault", c.memory.prefault);

  v.Integer("capacities.max_submaps", c.capacities.max_submaps, 1, 100000);
  v.Integer("capacities.scans_per_submap", c.capacities.scans_per_submap, 1, 10000);
  v.Integer("capacities.beams_per_scan", c.capacities.beams_per_scan, 1, 96);
  v.Integer("capacities.max_factors", c.capacities.max_factors, 1, 1000000);
  v.Integer("capacities.max_factor_blocks", c.capacities.max_factor_blocks, 1, 10000000);
  v.Integer("capacities.max_loop_closures", c.capacities.max_loop_closures, 0, 1000000);
  v.Integer("capacities.max_keypoints_per_submap", c.capacities.max_keypoints_per_submap, 1,
            100000);
  v.Integer("capacities.rrt_max_nodes", c.capacities.rrt_max_nodes, 2, 1000000);

  v.Integer("queues.dvl_depth", c.queues.dvl_depth, 1, 65536);
  v.Integer("queues.attitude_depth", c.queues.attitude_depth, 1, 65536);
  v.Integer("queues.depth_depth", c.queues.depth_depth, 1, 65536);
  v.Integer("queues.sonar_depth", c.queues.sonar_depth, 1, 65536);
  v.Integer("queues.status_depth", c.queues.status_depth, 1, 65536);
  v.Integer("queues.command_depth", c.queues.command_depth, 1, 65536);
  v.Integer("queues.submap_depth", c.queues.submap_depth, 1, 65536);

  v.Vector("map.volume_min_m", c.map.volume_min_m, -1.0e4, 1.0e4);
  v.Vector("map.volume_max_m", c.map.volume_max_m, -1.0e4, 1.0e4);
  v.Vector("map.initial_free_space_m", c.map.initial_free_space_m, 0.0, 1.0e3);
  v.Real("map.voxel_resolution_m", c.map.voxel_resolution_m, 0.01, 5.0);
  v.Integer("map.initial_free_space_submaps", c.map.initial_free_space_submaps, 0, 100000);
  v.Real("map.refusion_tolerance_m", c.map.refusion_tolerance_m, 0.0, 10.0);
  v.Real("map.refusion_tolerance_rad", c.map.refusion_tolerance_rad, 0.0, 3.2);

  v.Vector("slam.odometry_xyh_variance", c.slam.odometry_xyh_variance, 1e-15, 1e3);
  v.Vector("slam.absolute_zpr_variance", c.slam.absolute_zpr_variance, 1e-15, 1e3);
  v.Real("slam.prior_position_variance_m2", c.slam.prior_position_variance_m2, 1e-15, 1e3);
  v.Real("slam.prior_rotation_variance_rad2", c.slam.prior_rotation_variance_rad2, 1e-15, 1e3);
  v.Choice("slam.submap_anchor", c.slam.submap_anchor, kAnchorNames);
  v.Real("slam.degraded_velocity_sigma_mps", c.slam.degraded_velocity_sigma_mps, 0.0, 10.0);
  v.Real("slam.attitude_spike_deg", c.slam.attitude_spike_deg, 0.0, 180.0);
  v.Integer("slam.frozen_depth_readings", c.slam.frozen_depth_readings, 0, 1000000);

  v.Integer("saliency.dictionary_size", c.saliency.dictionary_size, 2, 4096);

  v.Real("planner.rrt_extension_m", c.planner.rrt_extension_m, 0.05, 100.0);
  v.Real("planner.virtual_velocity_mps", c.planner.virtual_velocity_mps, 0.01, 10.0);
  v.Vector("planner.vehicle_box_m", c.planner.vehicle_box_m, 0.01, 10.0);
  v.Integer("planner.nbv_iterations", c.planner.nbv_iterations, 1, 100000);
  v.Integer("planner.nbv_max_iterations", c.planner.nbv_max_iterations, 1, 1000000);
  v.Real("planner.nbv_lambda", c.planner.nbv_lambda, 0.0, 100.0);
  v.Real("planner.nbv_min_gain", c.planner.nbv_min_gain, 0.0, 1e9);
  v.Integer("planner.gain_beam_stride", c.planner.gain_beam_stride, 1, 96);
  v.Real("planner.min_depth_m", c.planner.min_depth_m, -1.0e4, 1.0e4);
  v.Real("planner.max_depth_m", c.planner.max_depth_m, -1.0e4, 1.0e4);
  v.Real("planner.depth_margin_m", c.planner.depth_margin_m, 0.0, 100.0);

  v.Choice("policy.method", c.policy.method, kPolicyNames);
  v.Integer("policy.revisit_candidates", c.policy.revisit_candidates, 1, 16);
  v.Real("policy.allowed_d_opt", c.policy.allowed_d_opt, 1e-12, 1e6);
  v.Real("policy.alpha", c.policy.alpha, 0.0, 1.0);
  v.Integer("policy.exclude_recent_submaps", c.policy.exclude_recent_submaps, 1, 1000);
  v.Integer("policy.revisit_cooldown_submaps", c.policy.revisit_cooldown_submaps, 0, 100000);
  v.Real("policy.revisit_reached_m", c.policy.revisit_reached_m, 0.05, 100.0);
  v.Real("policy.revisit_reached_deg", c.policy.revisit_reached_deg, 1.0, 180.0);

  v.Real("features.normal_radius_m", c.features.normal_radius_m, 0.01, 10.0);
  v.Real("features.harris_radius_m", c.features.harris_radius_m, 0.01, 10.0);
  v.Real("features.harris_threshold", c.features.harris_threshold, 0.0, 1.0);
  v.Real("features.shot_radius_m", c.features.shot_radius_m, 0.01, 10.0);
  v.Text("features.vocabulary_file", c.features.vocabulary_file);

  v.Integer("loop_closure.max_candidates", c.loop_closure.max_candidates, 0, 64);
  v.Real("loop_closure.min_predicted_overlap", c.loop_closure.min_predicted_overlap, 0.0, 1.0);
  v.Real("loop_closure.mahalanobis_gate", c.loop_closure.mahalanobis_gate, 0.0, 1e6);
  v.Real("loop_closure.icp_max_correspondence_m", c.loop_closure.icp_max_correspondence_m, 0.001,
         100.0);
  v.Integer("loop_closure.icp_max_iterations", c.loop_closure.icp_max_iterations, 1, 10000);
  v.Integer("loop_closure.min_inliers", c.loop_closure.min_inliers, 3, 1000000);
  v.Real("loop_closure.min_inlier_ratio", c.loop_closure.min_inlier_ratio, 0.0, 1.0);
  v.Real("loop_closure.max_rmse_m", c.loop_closure.max_rmse_m, 1e-6, 10.0);
  v.Real("loop_closure.degeneracy_ratio", c.loop_closure.degeneracy_ratio, 0.0, 0.999);
  v.Real("loop_closure.consistency_gate", c.loop_closure.consistency_gate, 0.0, 1e6);
  v.Vector("loop_closure.covariance_floor_xyh", c.loop_closure.covariance_floor_xyh, 1e-12, 1.0);
  v.Real("loop_closure.drift_scale", c.loop_closure.drift_scale, 0.0, 100.0);
  v.Real("loop_closure.normal_radius_m", c.loop_closure.normal_radius_m, 0.01, 10.0);
  v.Boolean("loop_closure.partial_closures", c.loop_closure.partial_closures);

  v.Integer("mission.submaps", c.mission.submaps, 1, 100000);
  v.Real("mission.max_duration_s", c.mission.max_duration_s, 1.0, 1e7);
  v.Real("mission.silence_timeout_s", c.mission.silence_timeout_s, 0.1, 86400.0);

  v.Choice("hal.backend", c.hal.backend, kBackendNames);
  v.Text("hal.world_file", c.hal.world_file);
  v.Integer("hal.seed", c.hal.seed, 0, std::numeric_limits<std::int64_t>::max());
  v.Text("hal.replay_file", c.hal.replay_file);
  v.Text("hal.dds_config_file", c.hal.dds_config_file);
  v.Integer("hal.dds_domain_id", c.hal.dds_domain_id, 0, 232);
  v.Choice("hal.replay_speed", c.hal.replay_speed, kReplaySpeedNames);
  v.Real("hal.water_density_kgm3", c.hal.water_density_kgm3, 900.0, 1100.0);
  v.Real("hal.atmospheric_pressure_pa", c.hal.atmospheric_pressure_pa, 50000.0, 150000.0);
  v.Real("hal.dvl_rate_hz", c.hal.dvl_rate_hz, 0.1, 1000.0);
  v.Real("hal.attitude_rate_hz", c.hal.attitude_rate_hz, 0.1, 1000.0);
  v.Real("hal.depth_rate_hz", c.hal.depth_rate_hz, 0.1, 1000.0);
  v.Real("hal.status_rate_hz", c.hal.status_rate_hz, 0.1, 1000.0);
  v.Real("hal.sonar.fov_deg", c.hal.sonar.fov_deg, 1.0, 170.0);
  v.Real("hal.sonar.beam_width_deg", c.hal.sonar.beam_width_deg, 0.1, 30.0);
  v.Real("hal.sonar.min_range_m", c.hal.sonar.min_range_m, 0.0, 100.0);
  v.Real("hal.sonar.max_range_m", c.hal.sonar.max_range_m, 0.1, 500.0);
  v.Vector("hal.sonar.mount_position_m", c.hal.sonar.mount_position_m, -10.0, 10.0);
  v.Vector("hal.sonar.mount_rpy_deg", c.hal.sonar.mount_rpy_deg, -180.0, 180.0);
  v.Real("hal.sonar.rate_hz", c.hal.sonar.rate_hz, 0.1, 1000.0);
  v.Real("hal.sim.physics_rate_hz", c.hal.sim.physics_rate_hz, 10.0, 10000.0);
  v.Vector("hal.sim.max_velocity_mps", c.hal.sim.max_velocity_mps, 0.01, 10.0);
  v.Vector("hal.sim.max_accel_mps2", c.hal.sim.max_accel_mps2, 0.01, 10.0);
  v.Real("hal.sim.max_yaw_rate_dps", c.hal.sim.max_yaw_rate_dps, 0.1, 360.0);
  v.Real("hal.sim.max_yaw_accel_dps2", c.hal.sim.max_yaw_accel_dps2, 0.1, 3600.0);
  v.Real("hal.sim.default_speed_mps", c.hal.sim.default_speed_mps, 0.01, 10.0);
  v.Real("hal.sim.collision_radius_m", c.hal.sim.collision_radius_m, 0.0, 10.0);
  v.Real("hal.sim.range_sigma_m", c.hal.sim.range_sigma_m, 0.0, 1.0);
  v.Real("hal.sim.dropout_probability", c.hal.sim.dropout_probability, 0.0, 1.0);
  v.Choice("hal.sim.drift_model", c.hal.sim.drift_model, kSimDriftNames);
  v.Real("hal.sim.dvl_bias_fraction", c.hal.sim.dvl_bias_fraction, 0.0, 1.0);
  v.Text("hal.sim.faults", c.hal.sim.faults);
  v.Real("hal.sim.yaw_white_fraction", c.hal.sim.yaw_white_fraction, 0.0, 0.5);

  v.Boolean("web.enabled", c.web.enabled);
  v.Text("web.bind_address", c.web.bind_address);
  v.Integer("web.port", c.web.port, 0, 65535);
  v.Integer("web.threads", c.web.threads, 1, 16);
  v.Integer("web.max_request_bytes", c.web.max_request_bytes, 1024, 65536);
  v.Integer("web.request_timeout_ms", c.web.request_timeout_ms, 100, 60000);
}

std::vector<std::string> Split(std::string_view path) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = path.find('.', start);
    parts.emplace_back(path.substr(start, dot - start));
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return parts;
}

const json* Find(const json& root, std::string_view path) {
  const json* node = &root;
  for (const std::string& key : Split(path)) {
    if (!node->is_object()) return nullptr;
    auto it = node->find(key);
    if (it == node->end()) return nullptr;
    node = &*it;
  }
  return node;
}

// JSON text of `j` for messages; invalid UTF-8 in strings is replaced, never thrown.
std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

bool IsValidUtf8(const std::string& s) {
  try {
    (void)json(s).dump();
    return true;
  } catch (const json::exception&) {
    return false;
  }
}

std::string Describe(const json& j) {
  std::string text = Dump(j);
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  const char* type = j.type_name();
  return std::string(type) + " " + text;
}

std::string FormatNumber(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

// Collects the paths of all fields.
struct PathCollector {
  std::vector<std::string> paths;
  void Integer(const char* p, const std::uint64_t&, std::uint64_t, std::uint64_t) {
    paths.emplace_back(p);
  }
  void Real(const char* p, const double&, double, double) { paths.emplace_back(p); }
  void Vector(const char* p, const Vec3&, double, double) { paths.emplace_back(p); }
  void Boolean(const char* p, const bool&) { paths.emplace_back(p); }
  void Text(const char* p, const std::string&) { paths.emplace_back(p); }
  template <class E, std::size_t N>
  void Choice(const char* p, const E&, const std::array<std::string_view, N>&) {
    paths.emplace_back(p);
  }
};

// Describes fields for the schema listing.
struct Describer {
  std::vector<FieldInfo> fields;
  void Integer(const char* p, const std::uint64_t&, std::uint64_t lo, std::uint64_t hi) {
    fields.push_back({p, "integer", "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]"});
  }
  void Real(const char* p, const double&, double lo, double hi) {
    fields.push_back({p, "number", "[" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]"});
  }
  void Vector(const char* p, const Vec3&, double lo, double hi) {
    fields.push_back(
        {p, "array[3]", "each in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]"});
  }
  void Boolean(const char* p, const bool&) { fields.push_back({p, "boolean", "true | false"}); }
  void Text(const char* p, const std::string&) { fields.push_back({p, "string", ""}); }
  template <class E, std::size_t N>
  void Choice(const char* p, const E&, const std::array<std::string_view, N>& names) {
    std::string allowed;
    for (std::string_view n : names) allowed += (allowed.empty() ? "" : " | ") + std::string(n);
    fields.push_back({p, "choice", allowed});
  }
};

// Writes fields into a JSON tree.
struct Writer {
  nlohmann::ordered_json root = nlohmann::ordered_json::object();
  nlohmann::ordered_json& At(const char* path) {
    nlohmann::ordered_json* node = &root;
    for (const std::string& key : Split(path)) node = &(*node)[key];
    return *node;
  }
  void Integer(const char* p, const std::uint64_t& v, std::uint64_t, std::uint64_t) { At(p) = v; }
  void Real(const char* p, const double& v, double, double) { At(p) = v; }
  void Vector(const char* p, const Vec3& v, double, double) {
    At(p) = nlohmann::ordered_json::array({v[0], v[1], v[2]});
  }
  void Boolean(const char* p, const bool& v) { At(p) = v; }
  void Text(const char* p, const std::string& v) { At(p) = v; }
  template <class E, std::size_t N>
  void Choice(const char* p, const E& v, const std::array<std::string_view, N>& names) {
    At(p) = std::string(names[static_cast<std::size_t>(v)]);
  }
};

// Reads fields from a merged JSON tree, checking type and range; `origin` names the source
// (default, file or --set) of each leaf for the messages.
struct Reader {
  const json& root;
  const std::map<std::string, std::string>& origin;
  std::vector<ConfigError>& errors;

  const json* Get(const char* path) {
    const json* j = Find(root, path);
    if (j == nullptr) errors.push_back({path, "missing"});
    return j;
  }
  void Fail(const std::string& path, const std::string& what) {
    auto it = origin.find(path.substr(0, path.find('[')));  // elements share their array's source
    std::string where = it != origin.end() ? " (from " + it->second + ")" : "";
    errors.push_back({path, what + where});
  }
  void Integer(const char* p, std::uint64_t& out, std::uint64_t lo, std::uint64_t hi) {
    const json* j = Get(p);
    if (j == nullptr) return;
    std::uint64_t v = 0;
    if (j->is_number_unsigned()) {
      v = j->get<std::uint64_t>();
    } else if (j->is_number_integer()) {
      Fail(p, "must be at least " + std::to_string(lo) + ", got " + Dump(*j));
      return;
    } else if (j->is_number_float() && std::floor(j->get<double>()) == j->get<double>() &&
               j->get<double>() >= 0 && j->get<double>() < 1.8e19) {
      v = static_cast<std::uint64_t>(j->get<double>());
    } else {
      Fail(p, "expected a non-negative integer, got " + Describe(*j));
      return;
    }
    if (v < lo || v > hi) {
      Fail(p, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) +
                  "]: " + std::to_string(v));
      return;
    }
    out = v;
  }
  bool ReadReal(const std::string& p, const json& j, double lo, double hi, double& out) {
    if (!j.is_number()) {
      Fail(p, "expected a number, got " + Describe(j));
      return false;
    }
    const double v = j.get<double>();
    if (!std::isfinite(v) || v < lo || v > hi) {
      Fail(p,
           "out of range [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]: " + FormatNumber(v));
      return false;
    }
    out = v;
    return true;
  }
  void Real(const char* p, double& out, double lo, double hi) {
    if (const json* j = Get(p)) ReadReal(p, *j, lo, hi, out);
  }
  void Vector(const char* p, Vec3& out, double lo, double hi) {
    const json* j = Get(p);
    if (j == nullptr) return;
    if (!j->is_array() || j->size() != 3) {
      Fail(p, "expected an array of 3 numbers, got " + Describe(*j));
      return;
    }
    for (std::size_t i = 0; i < 3; ++i) {
      ReadReal(std::string(p) + "[" + std::to_string(i) + "]", (*j)[i], lo, hi, out[i]);
    }
  }
  void Boolean(const char* p, bool& out) {
    const json* j = Get(p);
    if (j == nullptr) return;
    if (!j->is_boolean()) {
      Fail(p, "expected true or false, got " + Describe(*j));
      return;
    }
    out = j->get<bool>();
  }
  void Text(const char* p, std::string& out) {
    const json* j = Get(p);
    if (j == nullptr) return;
    if (!j->is_string()) {
      Fail(p, "expected a string, got " + Describe(*j));
      return;
    }
    std::string text = j->get<std::string>();
    if (!IsValidUtf8(text)) {
      Fail(p, "is not valid UTF-8");
      return;
    }
    out = std::move(text);
  }
  template <class E, std::size_t N>
  void Choice(const char* p, E& out, const std::array<std::string_view, N>& names) {
    const json* j = Get(p);
    if (j == nullptr) return;
    std::string allowed;
    for (std::string_view n : names) allowed += (allowed.empty() ? "" : ", ") + std::string(n);
    if (j->is_string()) {
      const std::string s = j->get<std::string>();
      for (std::size_t i = 0; i < N; ++i) {
        if (names[i] == s) {
          out = static_cast<E>(i);
          return;
        }
      }
    }
    Fail(p, "expected one of " + allowed + ", got " + Describe(*j));
  }
};

// The paths of all fields, and of the objects that hold them.
const std::set<std::string>& KnownSections() {
  static const std::set<std::string> sections = [] {
    std::set<std::string> s;
    for (const std::string& path : FieldPaths()) {
      for (std::size_t dot = path.find('.'); dot != std::string::npos;
           dot = path.find('.', dot + 1)) {
        s.insert(path.substr(0, dot));
      }
    }
    return s;
  }();
  return sections;
}

bool IsField(const std::string& path) {
  static const std::set<std::string> fields = [] {
    std::vector<std::string> v = FieldPaths();
    return std::set<std::string>(v.begin(), v.end());
  }();
  return fields.count(path) != 0;
}

// Reports keys of `node` (at `prefix`) that are neither fields nor sections; records the
// origin of every field found.
void CheckKeys(const json& node, const std::string& prefix, const std::string& source,
               std::map<std::string, std::string>& origin, std::vector<ConfigError>& errors) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string key = io::Abbreviate(it.key());
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    if (it.key().find_first_of(".[]") != std::string::npos) {
      errors.push_back({path, "a key may not contain '.', '[' or ']' (nest objects instead; from " +
                                  source + ")"});
    } else if (IsField(path)) {
      origin[path] = source;
    } else if (KnownSections().count(path) != 0) {
      if (it->is_object()) {
        CheckKeys(*it, path, source, origin, errors);
      } else {
        errors.push_back(
            {path, "expected an object, got " + Describe(*it) + " (from " + source + ")"});
      }
    } else {
      errors.push_back({path, "unknown key (from " + source + ")"});
    }
  }
}

// Replaces `base`'s fields by those of `patch` that are known fields; unknown keys and
// sections that are not objects (already reported by CheckKeys) are skipped, so the values of
// the known fields are still validated.
void MergeKnown(json& base, const json& patch, const std::string& prefix) {
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (IsField(path)) {
      base[it.key()] = *it;
    } else if (KnownSections().count(path) != 0 && it->is_object()) {
      MergeKnown(base[it.key()], *it, path);
    }
  }
}

// io::ParseJson's message for a --set value ("path:1:6: invalid JSON: …", "path: duplicate key
// …") as "column 6: invalid JSON: … (from --set)": the path is the error's place already.
std::string SetValueError(std::string_view message, const std::string& path) {
  if (message.substr(0, path.size()) == path) message.remove_prefix(path.size());
  if (!message.empty() && message[0] == ':') message.remove_prefix(1);
  std::string detail(message);
  const std::size_t a = detail.find(':'), b = detail.find(": ");
  const bool located = a != std::string::npos && b != std::string::npos && a < b &&
                       detail.find_first_not_of("0123456789:") == b + 1;
  if (located) detail = "column " + detail.substr(a + 1, b - a - 1) + detail.substr(b);
  while (!detail.empty() && detail[0] == ' ') detail.erase(0, 1);
  return detail + " (from --set)";
}

bool ParseDocument(std::string_view text, const std::string& source, json& out,
                   std::vector<ConfigError>& errors) {
  Result<json> parsed = io::ParseJson(text, source);
  if (!parsed.ok()) {
    // The message starts with the source (and line:column); keep that part as the error's place.
    const std::string message(parsed.status().message());
    const std::size_t cut = message.find(": ");
    errors.push_back(
        {message.substr(0, cut), cut == std::string::npos ? message : message.substr(cut + 2)});
    return false;
  }
  out = std::move(*parsed);
  if (!out.is_object()) {
    errors.push_back({source, "the top level must be a JSON object, got " + Describe(out)});
    return false;
  }
  return true;
}

void CheckConsistency(const Config& c, std::vector<ConfigError>& errors) {
  for (int i = 0; i < 3; ++i) {
    if (!(c.map.volume_min_m[i] < c.map.volume_max_m[i])) {
      errors.push_back({"map.volume_max_m[" + std::to_string(i) + "]",
                        "must exceed map.volume_min_m[" + std::to_string(i) + "] (" +
                            FormatNumber(c.map.volume_min_m[i]) + ")"});
    } else if (c.map.voxel_resolution_m > c.map.volume_max_m[i] - c.map.volume_min_m[i]) {
      errors.push_back(
          {"map.voxel_resolution_m", "larger than the map volume along axis " + std::to_string(i)});
    }
    // OctoMap addresses voxels by 16-bit keys centred on the origin: it can hold only
    // coordinates within [-32768, 32767] voxels (+-327.68 m at 1 cm).
    const double reach_min = -32768.0 * c.map.voxel_resolution_m;
    const double reach_max = 32767.0 * c.map.voxel_resolution_m;
    if (c.map.volume_min_m[i] < reach_min || c.map.volume_max_m[i] > reach_max) {
      std::string axis = "[";
      axis += std::to_string(i);
      axis += "]";
      errors.push_back(
          {"map.volume_min_m" + axis,
           "the map volume along axis " + std::to_string(i) + " (" +
               FormatNumber(c.map.volume_min_m[i]) + " to " + FormatNumber(c.map.volume_max_m[i]) +
               " m) exceeds what OctoMap's 16-bit keys reach at map.voxel_resolution_m " +
               FormatNumber(c.map.voxel_resolution_m) + " (" + FormatNumber(reach_min) + " to " +
               FormatNumber(reach_max) + " m)"});
    }
  }
  // Each submap brings one odometry and one ZPR factor; the first pose also has a prior.
  const std::uint64_t needed = 2 * c.capacities.max_submaps + 1;
  if (c.capacities.max_factors < needed) {
    errors.push_back({"capacities.max_factors",
                      std::to_string(c.capacities.max_factors) + " is fewer than the " +
                          std::to_string(needed) +
                          " that capacities.max_submaps needs (2 per submap + prior)"});
  }
  if (c.planner.nbv_max_iterations < c.planner.nbv_iterations) {
    errors.push_back({"planner.nbv_max_iterations", "must be at least planner.nbv_iterations (" +
                                                        std::to_string(c.planner.nbv_iterations) +
                                                        ")"});
  }
  if (!(c.planner.min_depth_m < c.planner.max_depth_m)) {
    errors.push_back({"planner.min_depth_m", "must be less than planner.max_depth_m"});
  }
  if (c.mission.submaps > c.capacities.max_submaps) {
    errors.push_back({"mission.submaps", "exceeds capacities.max_submaps"});
  }
  if (c.policy.revisit_candidates > c.capacities.max_submaps) {
    errors.push_back({"policy.revisit_candidates", "exceeds capacities.max_submaps"});
  }
  if (!(c.hal.sonar.min_range_m < c.hal.sonar.max_range_m)) {
    errors.push_back({"hal.sonar.max_range_m", "must exceed hal.sonar.min_range_m (" +
                                                   FormatNumber(c.hal.sonar.min_range_m) + ")"});
  }
  for (const auto& [name, rate] : {std::pair{"hal.dvl_rate_hz", c.hal.dvl_rate_hz},
                                   {"hal.attitude_rate_hz", c.hal.attitude_rate_hz},
                                   {"hal.depth_rate_hz", c.hal.depth_rate_hz},
                                   {"hal.sonar.rate_hz", c.hal.sonar.rate_hz},
                                   {"hal.status_rate_hz", c.hal.status_rate_hz}}) {
    if (rate > c.hal.sim.physics_rate_hz) {
      errors.push_back({name, "exceeds hal.sim.physics_rate_hz (" +
                                  FormatNumber(c.hal.sim.physics_rate_hz) + ")"});
    }
  }
  if (c.hal.backend == HalBackend::kReplay && c.hal.replay_file.empty()) {
    errors.push_back({"hal.replay_file", "must name a log when hal.backend is \"replay\""});
  }
  SimFaults faults;
  std::string fault_error;
  if (!ParseSimFaults(c.hal.sim.faults, faults, fault_error)) {
    errors.push_back({"hal.sim.faults", fault_error});
  }
  unsigned char buf[16];
  if (inet_pton(AF_INET, c.web.bind_address.c_str(), buf) != 1 &&
      inet_pton(AF_INET6, c.web.bind_address.c_str(), buf) != 1) {
    errors.push_back({"web.bind_address",
                      "\"" + c.web.bind_address + "\" is not an IPv4 or IPv6 address literal"});
  }
}

}  // namespace

std::string LoadResult::Message() const {
  std::string out;
  for (const ConfigError& e : errors) {
    if (!out.empty()) out += '\n';
    out += e.path + ": " + e.message;
  }
  return out;
}

std::string_view DefaultConfigJson() noexcept {
  return {reinterpret_cast<const char*>(glossy_default_config_json),
          static_cast<std::size_t>(glossy_default_config_json_size)};
}

std::vector<std::string> FieldPaths() {
  PathCollector collector;
  const Config c;
  VisitFields(c, collector);
  return collector.paths;
}

std::vector<FieldInfo> Schema() {
  Describer describer;
  const Config c;
  VisitFields(c, describer);
  return describer.fields;
}

LoadResult LoadConfig(const LoadOptions& options) {
  LoadResult result;
  std::vector<ConfigError>& errors = result.errors;
  std::map<std::string, std::string> origin;

  json merged;
  if (!ParseDocument(DefaultConfigJson(), "default.json", merged, errors)) return result;
  CheckKeys(merged, "", "the embedded default", origin, errors);

  if (!options.file.empty()) {
    Result<std::string> text =
        io::ReadRegularFile(options.file, io::kMaxJsonFileBytes, "configuration");
    if (!text.ok()) {
      // The message starts with the path; the error's place is the path already.
      const std::string message(text.status().message());
      const std::size_t cut = message.find(": ");
      errors.push_back(
          {options.file, cut == std::string::npos ? message : message.substr(cut + 2)});
      return result;
    }
    if (text->empty()) {
      errors.push_back({options.file, "empty file"});
      return result;
    }
    json file_json;
    if (!ParseDocument(*text, options.file, file_json, errors)) return result;
    CheckKeys(file_json, "", options.file, origin, errors);
    MergeKnown(merged, file_json, "");
  }

  for (const std::string& item : options.overrides) {
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      errors.push_back({item, "--set expects path=value"});
      continue;
    }
    const std::string path = item.substr(0, eq);
    const std::string text = item.substr(eq + 1);
    if (!IsField(path)) {
      errors.push_back({path, "unknown key (from --set)"});
      continue;
    }
    if (!IsValidUtf8(text)) {
      errors.push_back({path, "value is not valid UTF-8 (from --set)"});
      continue;
    }
    Result<json> parsed = io::ParseJson(text, path);
    json value;
    if (parsed.ok()) {
      value = std::move(*parsed);
    } else if (json::accept(text) ||
               parsed.status().message().find("number overflow") != std::string_view::npos) {
      // JSON refused by the checks (too deep, repeated keys, a number beyond a double): an
      // error, not a bare word.
      errors.push_back({path, SetValueError(parsed.status().message(), path)});
      continue;
    } else {
      value = text;  // a bare word is a string
    }
    json* node = &merged;
    for (const std::string& key : Split(path)) node = &(*node)[key];
    *node = value;
    origin[path] = "--set";
  }

  Config config;
  Reader reader{merged, origin, errors};
  VisitFields(config, reader);
  if (errors.empty()) CheckConsistency(config, errors);
  if (errors.empty()) result.config = std::move(config);
  return result;
}

std::string ToJsonString(const Config& config, int indent) {
  Writer writer;
  VisitFields(config, writer);
  return writer.root.dump(indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

std::uint64_t ConfigHash(const Config& config) {
  Fnv1a h;
  h.AddBytes(ToJsonString(config, -1));
  return h.Value();
}

std::string_view PolicyMethodName(PolicyMethod m) noexcept {
  return kPolicyNames[static_cast<std::size_t>(m)];
}

std::string_view HalBackendName(HalBackend b) noexcept {
  return kBackendNames[static_cast<std::size_t>(b)];
}

namespace {
constexpr std::array<std::string_view, kSimFaultKindCount> kFaultNames = {
    "dvl_dropout", "dvl_lost_lock", "ahrs_spike", "depth_frozen", "sonar_blackout",
    "time_jump",   "out_of_order",  "duplicate",  "malformed"};

std::string_view Trimmed(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// A finite decimal number in [lo, hi], the whole of `s`.
bool FaultNumber(std::string_view s, double lo, double hi, double& out) {
  const std::string text(Trimmed(s));
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(text.c_str(), &end);
  return errno == 0 && end == text.c_str() + text.size() && std::isfinite(out) && out >= lo &&
         out <= hi;
}
}  // namespace

const SimFault* ActiveFault(const SimFaults& faults, SimFaultKind kind, double t_s) noexcept {
  for (std::size_t i = 0; i < faults.count; ++i) {
    const SimFault& f = faults.items[i];
    if (f.kind == kind && t_s >= f.start_s && t_s < f.start_s + f.duration_s) return &f;
  }
  return nullptr;
}

bool ParseSimFaults(std::string_view text, SimFaults& out, std::string& error) {
  out = SimFaults{};
  if (Trimmed(text).empty()) return true;
  std::size_t entry = 0;
  while (true) {
    const std::size_t comma = text.find(',');
    const std::string_view item = Trimmed(text.substr(0, comma));
    ++entry;
    const std::string where = "entry " + std::to_string(entry) + " \"" + std::string(item) + "\"";
    std::array<std::string_view, 5> parts{};
    std::size_t n = 0;
    for (std::string_view rest = item; n < parts.size();) {
      const std::size_t colon = rest.find(':');
      parts[n++] = rest.substr(0, colon);
      if (colon == std::string_view::npos) break;
      rest.remove_prefix(colon + 1);
    }
    if (n < 3 || n > 4) {
      error = where + ": expected kind:start_s:duration_s[:magnitude]";
      return false;
    }
    const std::string_view kind = Trimmed(parts[0]);
    const auto it = std::find(kFaultNames.begin(), kFaultNames.end(), kind);
    if (it == kFaultNames.end()) {
      error = where + ": unknown kind \"" + std::string(kind) +
              "\" (dvl_dropout, dvl_lost_lock, ahrs_spike, depth_frozen, sonar_blackout, "
              "time_jump, out_of_order, duplicate, malformed)";
      return false;
    }
    SimFault f;
    f.kind = static_cast<SimFaultKind>(it - kFaultNames.begin());
    if (!FaultNumber(parts[1], 0, 1e6, f.start_s)) {
      error = where + ": start_s must be a number of seconds in [0, 1e6]";
      return false;
    }
    if (!FaultNumber(parts[2], 0, 1e6, f.duration_s)) {
      error = where + ": duration_s must be a number of seconds in [0, 1e6]";
      return false;
    }
    if (n == 4 && !FaultNumber(parts[3], 0, 1e6, f.magnitude)) {
      error = where + ": magnitude must be a number in [0, 1e6]";
      return false;
    }
    if (f.kind == SimFaultKind::kAhrsSpike && f.magnitude > 180) {
      error = where + ": an AHRS spike's magnitude is in degrees, at most 180";
      return false;
    }
    if (out.count >= out.items.size()) {
      error = where + ": more than " + std::to_string(kMaxSimFaults) + " faults";
      return false;
    }
    out.items[out.count++] = f;
    if (comma == std::string_view::npos) return true;
    text.remove_prefix(comma + 1);
  }
}

}  // namespace glossy::config
