// SPDX-License-Identifier: MIT
// glossy log info|export: summarise a recorded log or export its records as CSV.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "hal/replay/replay_hal.hpp"
#include "hal/sonar_geometry.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy log info LOG\n"
    "       glossy log export LOG -o DIR\n"
    "info prints one JSON line: header, record counts per type, time span, and the error that\n"
    "ended reading if the file is damaged (exit 1; the counts cover the good prefix).\n"
    "export writes DIR/{dvl,attitude,depth,sonar,status,trajectory,true_pose,true_scan}.csv\n"
    "(sonar and true_scan one row per beam) from the good prefix.\n";

int Usage(const std::string& message) { return UsageError("log", message, kUsage); }

const char* SourceName(hal::replay::LogSource s) {
  switch (s) {
    case hal::replay::LogSource::kSim:
      return "sim";
    case hal::replay::LogSource::kDds:
      return "dds";
    case hal::replay::LogSource::kReplay:
      return "replay";
    case hal::replay::LogSource::kUnknown:
      break;
  }
  return "unknown";
}

std::string JsonEscape(std::string_view s) {
  std::string out;
  for (char ch : s) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", ch);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out;
}

int Info(const std::string& path) {
  hal::replay::LogReader r;
  if (Status s = r.Open(path); !s.ok()) {
    std::fprintf(stderr, "glossy log: %s\n", s.c_str());
    std::printf("{\"file\":\"%s\",\"error\":\"%s\"}\n", JsonEscape(path).c_str(),
                JsonEscape(s.message()).c_str());
    return firmware_app::kExitFailure;
  }
  // The reader decodes and checks every record as ReplayHal does (hal::replay::DecodeRecord), so a
  // log that glossy map or log export rejects is reported here with the same located error.
  std::map<std::string, std::uint64_t> counts;
  std::uint64_t records = 0;
  std::int64_t first = 0, last = 0;
  hal::replay::Record rec;
  hal::replay::ReadOutcome o;
  while ((o = r.Next(rec)) == hal::replay::ReadOutcome::kRecord) {
    if (records == 0) first = rec.stamp_us;
    last = rec.stamp_us;
    ++records;
    ++counts[hal::replay::RecordTypeName(rec.type)];
  }
  std::printf(
      "{\"file\":\"%s\",\"version\":%u,\"source\":\"%s\",\"config_hash\":\"%016llx\","
      "\"records\":%llu,\"by_type\":{",
      JsonEscape(path).c_str(), r.Header().version, SourceName(r.Header().source),
      static_cast<unsigned long long>(r.Header().config_hash),
      static_cast<unsigned long long>(records));
  bool comma = false;
  for (const auto& [name, n] : counts) {
    std::printf("%s\"%s\":%llu", comma ? "," : "", name.c_str(),
                static_cast<unsigned long long>(n));
    comma = true;
  }
  std::printf(
      "},\"first_stamp_us\":%lld,\"last_stamp_us\":%lld,\"duration_s\":%.6f,"
      "\"good_bytes\":%llu,\"error\":",
      static_cast<long long>(first), static_cast<long long>(last),
      (static_cast<double>(last) - static_cast<double>(first)) * 1e-6,
      static_cast<unsigned long long>(r.GoodBytes()));
  if (o == hal::replay::ReadOutcome::kError) {
    std::printf("\"%s\"}\n", JsonEscape(r.Error().message()).c_str());
    std::fprintf(stderr, "glossy log: %s\n", r.Error().c_str());
    return firmware_app::kExitFailure;
  }
  std::printf("null}\n");
  return firmware_app::kExitOk;
}

int Export(const std::string& path, const std::string& dir) {
  hal::replay::LogReader r;
  if (Status s = r.Open(path); !s.ok()) {
    std::fprintf(stderr, "glossy log: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  struct Csv {
    const char* name;
    const char* header;
    std::FILE* f = nullptr;
  };
  Csv files[] = {
      {"dvl", "stamp_us,seq,vx_mps,vy_mps,vz_mps,bottom_lock,altitude_m"},
      {"attitude",
       "stamp_us,seq,roll_rad,pitch_rad,yaw_rad,roll_rate_rps,pitch_rate_rps,yaw_rate_rps"},
      {"depth", "stamp_us,seq,pressure_pa"},
      {"sonar", "stamp_us,seq,beam,angle_rad,range_m,intensity"},
      {"status",
       "stamp_us,seq,trajectory_id,waypoint_index,idle,collision,collisions,waypoints_abandoned"},
      {"trajectory", "stamp_us,id,index,x_m,y_m,z_m,yaw_rad,speed_mps"},
      {"true_pose", "stamp_us,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,u_mps,v_mps,w_mps"},
      {"true_scan", "stamp_us,seq,beam,hit,x_m,y_m,z_m"},
  };
  for (Csv& c : files) {
    const std::string p = (std::filesystem::path(dir) / (std::string(c.name) + ".csv")).string();
    c.f = std::fopen(p.c_str(), "w");
    if (c.f == nullptr) {
      std::fprintf(stderr, "glossy log: %s: cannot create\n", p.c_str());
      for (Csv& d : files)
        if (d.f != nullptr) std::fclose(d.f);
      return firmware_app::kExitFailure;
    }
    std::fprintf(c.f, "%s\n", c.header);
  }
  std::uint64_t records = 0;
  hal::replay::Record rec;
  hal::replay::ReadOutcome o;
  // The reader decodes every record (hal::replay::DecodeRecord, as ReplayHal and glossy map read
  // them): a malformed payload ends the good prefix with a located error.
  while ((o = r.Next(rec)) == hal::replay::ReadOutcome::kRecord) {
    ++records;
    const long long t = rec.stamp_us;
    if (const auto* s = std::get_if<hal::SensorSample>(&rec.value)) {
      if (auto* d = std::get_if<hal::DvlSample>(s)) {
        std::fprintf(files[0].f, "%lld,%u,%.9g,%.9g,%.9g,%d,%.9g\n", t, d->seq, d->vx_mps,
                     d->vy_mps, d->vz_mps, d->bottom_lock ? 1 : 0, d->altitude_m);
      } else if (auto* a = std::get_if<hal::AttitudeSample>(s)) {
        std::fprintf(files[1].f, "%lld,%u,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", t, a->seq, a->roll_rad,
                     a->pitch_rad, a->yaw_rad, a->roll_rate_rps, a->pitch_rate_rps,
                     a->yaw_rate_rps);
      } else if (auto* p = std::get_if<hal::DepthSample>(s)) {
        std::fprintf(files[2].f, "%lld,%u,%.9g\n", t, p->seq, p->pressure_pa);
      } else if (auto* sc = std::get_if<hal::SonarScan>(s)) {
        const int n = sc->fan.beam_count;
        for (int i = 0; i < n; ++i) {
          const double angle = hal::BeamAngle(sc->fan, i);
          std::fprintf(files[3].f, "%lld,%u,%d,%.6f,%.6g,%.6g\n", t, sc->seq, i, angle,
                       static_cast<double>(sc->range_m[static_cast<std::size_t>(i)]),
                       static_cast<double>(sc->intensity[static_cast<std::size_t>(i)]));
        }
      } else if (auto* st = std::get_if<hal::VehicleStatus>(s)) {
        std::fprintf(files[4].f, "%lld,%u,%u,%u,%d,%d,%u,%u\n", t, st->seq, st->trajectory_id,
                     st->waypoint_index, st->idle ? 1 : 0, st->collision ? 1 : 0, st->collisions,
                     st->waypoints_abandoned);
      }
    } else if (const auto* tr = std::get_if<hal::Trajectory>(&rec.value)) {
      for (int i = 0; i < tr->count; ++i) {
        const hal::Waypoint& w = tr->waypoints[static_cast<std::size_t>(i)];
        std::fprintf(files[5].f, "%lld,%u,%d,%.9g,%.9g,%.9g,%.9g,%.9g\n", t, tr->id, i, w.x_m,
                     w.y_m, w.z_m, w.yaw_rad, w.speed_mps);
      }
    } else if (const auto* p = std::get_if<hal::TruePose>(&rec.value)) {
      std::fprintf(files[6].f, "%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", t,
                   p->pose.x_m, p->pose.y_m, p->pose.z_m, p->pose.roll_rad, p->pose.pitch_rad,
                   p->pose.yaw_rad, p->u_mps, p->v_mps, p->w_mps);
    } else if (const auto* sc = std::get_if<hal::TrueScan>(&rec.value)) {
      for (int i = 0; i < sc->beam_count; ++i) {
        const auto k = static_cast<std::size_t>(i);
        std::fprintf(files[7].f, "%lld,%u,%d,%d,%.7g,%.7g,%.7g\n", t, sc->seq, i, sc->hit[k],
                     static_cast<double>(sc->point_m[3 * k]),
                     static_cast<double>(sc->point_m[3 * k + 1]),
                     static_cast<double>(sc->point_m[3 * k + 2]));
      }
    }
  }
  bool write_failed = false;
  for (Csv& c : files) write_failed = std::fclose(c.f) != 0 || write_failed;
  std::printf("{\"file\":\"%s\",\"out\":\"%s\",\"records\":%llu,\"complete\":%s}\n",
              JsonEscape(path).c_str(), JsonEscape(dir).c_str(),
              static_cast<unsigned long long>(records),
              o == hal::replay::ReadOutcome::kEnd ? "true" : "false");
  if (o == hal::replay::ReadOutcome::kError) {
    std::fprintf(stderr, "glossy log: %s\n", r.Error().c_str());
    return firmware_app::kExitFailure;
  }
  if (write_failed) {
    std::fprintf(stderr, "glossy log: writing CSV files under %s failed\n", dir.c_str());
    return firmware_app::kExitFailure;
  }
  return firmware_app::kExitOk;
}

}  // namespace

int RunLog(int argc, char** argv) {
  if (argc >= 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::fputs(kUsage, stdout);
    return firmware_app::kExitOk;
  }
  if (argc < 3) return Usage("expected info|export and a LOG");
  const std::string sub = argv[1];
  if (sub == "info") {
    if (argc != 3) return Usage("info takes one LOG");
    return Info(argv[2]);
  }
  if (sub == "export") {
    std::string out;
    for (int i = 3; i < argc; ++i) {
      if (std::string(argv[i]) == "-o" && i + 1 < argc)
        out = argv[++i];
      else
        return Usage(std::string("unknown argument '") + argv[i] + "'");
    }
    if (out.empty()) return Usage("export needs -o DIR");
    return Export(argv[2], out);
  }
  return Usage("unknown sub-command '" + sub + "'");
}

}  // namespace glossy::tools
