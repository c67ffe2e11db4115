// SPDX-License-Identifier: MIT
#include "web/render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace glossy::web {

void TextBuffer::Append(std::string_view s) noexcept {
  if (!ok_) return;
  if (s.size() > storage_.size() - size_) {
    ok_ = false;
    return;
  }
  std::copy(s.begin(), s.end(), storage_.begin() + static_cast<std::ptrdiff_t>(size_));
  size_ += s.size();
}

void TextBuffer::Append(char c) noexcept { Append(std::string_view(&c, 1)); }

void TextBuffer::Appendf(const char* format, ...) noexcept {
  if (!ok_) return;
  const std::size_t room = storage_.size() - size_;
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(storage_.data() + size_, room, format, args);
  va_end(args);
  if (n < 0 || static_cast<std::size_t>(n) >= room) {
    ok_ = false;
    return;
  }
  size_ += static_cast<std::size_t>(n);
}

void JsonWriter::Separate() noexcept {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (depth_ > 0) {
    if (!first_[static_cast<std::size_t>(depth_ - 1)]) out_.Append(',');
    first_[static_cast<std::size_t>(depth_ - 1)] = false;
  }
}

void JsonWriter::Open(char c) noexcept {
  Separate();
  if (depth_ >= kMaxDepth) {
    out_.Fail();
    return;
  }
  out_.Append(c);
  first_[static_cast<std::size_t>(depth_)] = true;
  ++depth_;
}

void JsonWriter::Close(char c) noexcept {
  if (depth_ <= 0) return;
  --depth_;
  out_.Append(c);
}

void JsonWriter::Key(std::string_view key) noexcept {
  String(key);
  out_.Append(':');
  after_key_ = true;
}

void JsonWriter::String(std::string_view s) noexcept {
  Separate();
  out_.Append('"');
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out_.Append("\\\"");
        break;
      case '\\':
        out_.Append("\\\\");
        break;
      case '\n':
        out_.Append("\\n");
        break;
      case '\r':
        out_.Append("\\r");
        break;
      case '\t':
        out_.Append("\\t");
        break;
      default:
        if (c < 0x20) {
          out_.Appendf("\\u%04x", c);
        } else {
          out_.Append(ch);
        }
    }
  }
  out_.Append('"');
}

void JsonWriter::Number(double v) noexcept {
  if (!std::isfinite(v)) {
    Null();
    return;
  }
  Separate();
  out_.Appendf("%.9g", v);
}

void JsonWriter::Uint(std::uint64_t v) noexcept {
  Separate();
  out_.Appendf("%llu", static_cast<unsigned long long>(v));
}

void JsonWriter::Int(std::int64_t v) noexcept {
  Separate();
  out_.Appendf("%lld", static_cast<long long>(v));
}

void JsonWriter::Bool(bool v) noexcept {
  Separate();
  out_.Append(v ? "true" : "false");
}

void JsonWriter::Null() noexcept {
  Separate();
  out_.Append("null");
}

namespace {

// A string that is empty in the snapshot is absent: null.
void StringOrNull(JsonWriter& w, std::string_view s) {
  if (s.empty()) {
    w.Null();
  } else {
    w.String(s);
  }
}

void CountsByReason(JsonWriter& w, std::span<const status::NamedCount> counts) {
  w.BeginObject();
  for (const status::NamedCount& c : counts) {
    w.Key(c.name.view());
    w.Uint(c.count);
  }
  w.EndObject();
}

void Pose(JsonWriter& w, const status::BasePose& p) {
  w.BeginObject();
  w.Number("x_m", p.x_m);
  w.Number("y_m", p.y_m);
  w.Number("z_m", p.z_m);
  w.Number("yaw_rad", p.yaw_rad);
  w.EndObject();
}

template <class T>
std::span<const T> Used(const T* data, std::size_t count, std::size_t capacity) {
  return {data, std::min(count, capacity)};
}

}  // namespace

void RenderStatus(const status::Snapshot& s, const ServerCounters& server, JsonWriter& w) noexcept {
  w.BeginObject();
  w.Uint("version", s.version);

  const status::Mission& m = s.mission;
  w.Key("mission");
  w.BeginObject();
  w.String("method", m.method.view());
  w.String("mode", status::ModeName(m.mode));
  w.String("hal_backend", m.hal_backend.view());
  w.Uint("submaps", m.submaps);
  w.Uint("target_submaps", m.target_submaps);
  w.Uint("scans", m.scans);
  w.Number("elapsed_s", m.elapsed_s);
  w.Number("deadline_s", m.deadline_s);
  w.Number("back_end_last_s", m.back_end_last_s);
  w.Number("back_end_max_s", m.back_end_max_s);
  w.Uint("deadline_overruns", m.deadline_overruns);
  w.Key("end_reason");
  StringOrNull(w, m.end_reason.view());
  w.EndObject();

  const status::Uncertainty& u = s.uncertainty;
  w.Key("uncertainty");
  w.BeginObject();
  w.Number("d_sigma_r", u.d_sigma_r);
  w.Number("d_sigma_allow", u.d_sigma_allow);
  w.Number("u_r", u.u_r);
  w.Key("sigma_r_xyh");
  w.BeginArray();
  for (const double v : u.sigma_r_xyh) w.Number(v);
  w.EndArray();
  w.EndObject();

  const status::RevisitDecision& d = s.decision;
  w.Key("decision");
  w.BeginObject();
  w.Bool("made", d.made);
  w.Uint("at_submap", d.at_submap);
  const auto candidates = Used(d.candidates.data(), d.count, d.candidates.size());
  const auto chosen = std::find_if(candidates.begin(), candidates.end(),
                                   [](const status::RevisitCandidate& c) { return c.chosen; });
  w.Key("chosen_submap");
  if (chosen == candidates.end()) {
    w.Null();
  } else {
    w.Uint(chosen->submap_id);
  }
  w.Key("none_reason");
  StringOrNull(w, d.none_reason.view());
  w.Key("candidates");
  w.BeginArray();
  for (const status::RevisitCandidate& c : candidates) {
    w.BeginObject();
    w.Uint("submap", c.submap_id);
    w.Number("glossy_score", c.glossy_score);
    w.Number("u_k", c.u_k);
    w.Number("gain_k", c.gain_k);
    w.Number("p_k", c.p_k);
    w.Number("path_length_m", c.path_length_m);
    w.Bool("chosen", c.chosen);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();

  const status::LoopClosures& l = s.loop_closures;
  w.Key("loop_closures");
  w.BeginObject();
  w.Uint("attempted", l.attempted);
  w.Uint("accepted", l.accepted);
  w.Key("rejected");
  CountsByReason(w, Used(l.rejected.data(), l.reason_count, l.rejected.size()));
  w.Key("last");
  if (!l.has_last) {
    w.Null();
  } else {
    w.BeginObject();
    w.Uint("from_submap", l.last.from_submap);
    w.Uint("to_submap", l.last.to_submap);
    w.Bool("accepted", l.last.accepted);
    w.Key("reason");
    StringOrNull(w, l.last.reason.view());
    w.Number("rmse_m", l.last.rmse_m);
    w.Number("inlier_ratio", l.last.inlier_ratio);
    w.Number("degeneracy", l.last.degeneracy);
    w.Number("chi2", l.last.chi2);
    w.Uint("iterations", l.last.iterations);
    w.EndObject();
  }
  w.EndObject();

  w.Key("map");
  w.BeginObject();
  w.Uint("known_voxels", s.map.known_voxels);
  w.Uint("occupied_voxels", s.map.occupied_voxels);
  w.Uint("free_voxels", s.map.free_voxels);
  w.Number("observed_fraction", s.map.observed_fraction);
  w.EndObject();

  w.Key("memory");
  w.BeginObject();
  w.Uint("heap_allocations_after_seal", s.heap_allocations_after_seal);
  w.Key("lines");
  w.BeginArray();
  for (const status::MemoryLine& line : Used(s.memory.data(), s.memory_count, s.memory.size())) {
    w.BeginObject();
    w.String("name", line.name.view());
    w.Bool("heap", line.heap);
    w.Uint("capacity", line.stats.capacity);
    w.Uint("used", line.stats.used);
    w.Uint("high_water", line.stats.high_water);
    w.Uint("refused", line.stats.overflows);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();

  w.Key("queues");
  w.BeginArray();
  for (const status::Queue& q : Used(s.queues.data(), s.queue_count, s.queues.size())) {
    w.BeginObject();
    w.String("name", q.name.view());
    w.Uint("capacity", q.stats.capacity);
    w.Uint("depth", q.stats.used);
    w.Uint("high_water", q.stats.high_water);
    w.Uint("dropped", q.stats.overflows);
    w.EndObject();
  }
  w.EndArray();

  w.Key("faults");
  w.BeginArray();
  for (const status::Fault& f : Used(s.faults.data(), s.fault_count, s.faults.size())) {
    w.BeginObject();
    w.String("name", f.name.view());
    w.Bool("active", f.active);
    w.Uint("count", f.count);
    w.Number("seconds", f.seconds);
    w.EndObject();
  }
  w.EndArray();

  w.Key("capacities");
  w.BeginArray();
  for (const status::Capacity& c :
       Used(s.capacities.data(), s.capacity_count, s.capacities.size())) {
    w.BeginObject();
    w.String("name", c.name.view());
    w.Uint("capacity", c.stats.capacity);
    w.Uint("used", c.stats.used);
    w.Uint("high_water", c.stats.high_water);
    w.Uint("refused", c.stats.overflows);
    w.Bool("full", c.stats.overflows > 0);
    w.String("rule", c.rule.view());
    w.EndObject();
  }
  w.EndArray();

  w.Key("stages");
  w.BeginArray();
  for (const status::StageTiming& t : Used(s.stages.data(), s.stage_count, s.stages.size())) {
    w.BeginObject();
    w.String("name", t.name.view());
    w.Number("last_ms", t.last_ms);
    w.Number("mean_ms", t.mean_ms);
    w.Number("max_ms", t.max_ms);
    w.Uint("runs", t.runs);
    w.EndObject();
  }
  w.EndArray();

  w.Key("sensors");
  w.BeginArray();
  for (const status::StreamHealth& h : Used(s.streams.data(), s.stream_count, s.streams.size())) {
    w.BeginObject();
    w.String("name", h.name.view());
    w.Key("age_s");
    if (h.age_s < 0) {
      w.Null();
    } else {
      w.Number(h.age_s);
    }
    w.Uint("accepted", h.accepted);
    w.Uint("missed", h.missed);
    w.Key("rejected");
    CountsByReason(w, Used(h.rejected.data(), h.reason_count, h.rejected.size()));
    w.EndObject();
  }
  w.EndArray();

  w.Key("server");
  w.BeginObject();
  w.Uint("threads", server.threads);
  w.Uint("requests", server.requests);
  w.Uint("errors", server.errors);
  w.Uint("not_ready", server.not_ready);
  w.Uint("too_large", server.too_large);
  w.Uint("log_messages", server.log_messages);
  w.Uint("heap_allocations", server.heap_allocations);
  w.Bool("low_priority", server.low_priority);
  w.EndObject();
  w.EndObject();
}

void RenderHistory(const status::History& h, JsonWriter& w) noexcept {
  const std::size_t stages = std::min<std::size_t>(h.stage_count, h.stage_names.size());
  w.BeginObject();
  w.Uint("version", h.version);
  w.Number("d_sigma_allow", h.d_sigma_allow);
  w.Key("stage_names");
  w.BeginArray();
  for (std::size_t i = 0; i < stages; ++i) w.String(h.stage_names[i].view());
  w.EndArray();
  w.Uint("not_kept", h.not_kept);
  w.Key("submaps");
  w.BeginArray();
  for (const status::SubmapPoint& p : Used(h.submaps.data(), h.count, h.submaps.size())) {
    w.BeginObject();
    w.Uint("submap", p.submap);
    w.Number("elapsed_s", p.elapsed_s);
    w.Number("u_r", p.u_r);
    w.Number("d_sigma_r", p.d_sigma_r);
    w.Uint("loop_closures", p.loop_closures);
    w.Uint("loop_closures_total", p.loop_closures_total);
    w.String("mode", status::ModeName(p.mode));
    w.Key("revisit_target");
    if (p.revisit_target < 0) {
      w.Null();
    } else {
      w.Int(p.revisit_target);
    }
    w.Number("observed_fraction", p.observed_fraction);
    w.Number("back_end_ms", p.back_end_ms);
    w.Key("stage_ms");
    w.BeginArray();
    for (std::size_t i = 0; i < stages; ++i) w.Number(p.stage_ms[i]);
    w.EndArray();
    w.Key("estimated");
    Pose(w, p.estimated);
    w.Key("dead_reckoned");
    Pose(w, p.dead_reckoned);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
}

void RenderTopView(const status::TopView& v, JsonWriter& w) noexcept {
  const std::size_t nx = std::min<std::size_t>(v.nx, status::TopView::kMaxCells);
  const std::size_t ny = std::min<std::size_t>(v.ny, status::TopView::kMaxCells);
  w.BeginObject();
  w.Uint("version", v.version);
  w.Uint("submaps", v.submaps);
  w.Number("min_x_m", v.min_x_m);
  w.Number("min_y_m", v.min_y_m);
  w.Number("cell_m", v.cell_m);
  w.Uint("nx", nx);
  w.Uint("ny", ny);
  w.Key("occupied");
  w.BeginArray();
  for (std::size_t i = 0; i < nx * ny; ++i) w.Uint(v.occupied[i]);
  w.EndArray();
  w.EndObject();
}

namespace {

// Prometheus text format: label values escape backslash, quote and newline.
void LabelValue(TextBuffer& out, std::string_view v) {
  for (const char c : v) {
    if (c == '\\') {
      out.Append("\\\\");
    } else if (c == '"') {
      out.Append("\\\"");
    } else if (c == '\n') {
      out.Append("\\n");
    } else {
      out.Append(c);
    }
  }
}

void Value(TextBuffer& out, double v) {
  if (std::isnan(v)) {
    out.Append(" NaN\n");
  } else if (std::isinf(v)) {
    out.Append(v > 0 ? " +Inf\n" : " -Inf\n");
  } else if (v == std::floor(v) && std::fabs(v) < 1e15) {
    out.Appendf(" %.0f\n", v);  // counts and bytes exactly
  } else {
    out.Appendf(" %.9g\n", v);
  }
}

void Family(TextBuffer& out, std::string_view name, std::string_view type, std::string_view help) {
  out.Append("# HELP ");
  out.Append(name);
  out.Append(' ');
  out.Append(help);
  out.Append("\n# TYPE ");
  out.Append(name);
  out.Append(' ');
  out.Append(type);
  out.Append('\n');
}

struct Label {
  std::string_view key, value;
};

void Sample(TextBuffer& out, std::string_view name, std::initializer_list<Label> labels, double v) {
  out.Append(name);
  if (labels.size() > 0) {
    out.Append('{');
    bool first = true;
    for (const Label& l : labels) {
      if (!first) out.Append(',');
      first = false;
      out.Append(l.key);
      out.Append("=\"");
      LabelValue(out, l.value);
      out.Append('"');
    }
    out.Append('}');
  }
  Value(out, v);
}

void One(TextBuffer& out, std::string_view name, std::string_view type, std::string_view help,
         double v) {
  Family(out, name, type, help);
  Sample(out, name, {}, v);
}

double D(std::uint64_t v) { return static_cast<double>(v); }

}  // namespace

void RenderMetrics(const status::Snapshot& s, const ServerCounters& server,
                   TextBuffer& out) noexcept {
  const status::Mission& m = s.mission;
  One(out, "glossy_mission_submaps_total", "counter", "Closed submaps.", m.submaps);
  One(out, "glossy_mission_scans_total", "counter", "Sonar scans taken into submaps.", D(m.scans));
  One(out, "glossy_mission_elapsed_seconds", "gauge", "Mission time (sensor clock).", m.elapsed_s);
  Family(out, "glossy_mission_mode", "gauge", "1 for the mission's current mode, 0 otherwise.");
  for (const status::Mode mode :
       {status::Mode::kStarting, status::Mode::kExplore, status::Mode::kRevisit,
        status::Mode::kHold, status::Mode::kDone}) {
    Sample(out, "glossy_mission_mode", {{"mode", status::ModeName(mode)}},
           mode == m.mode ? 1.0 : 0.0);
  }
  One(out, "glossy_mission_deadline_seconds", "gauge",
      "Back-end deadline per submap (its duration at the sonar rate).", m.deadline_s);
  One(out, "glossy_back_end_last_seconds", "gauge", "Wall-clock time of the last back end.",
      m.back_end_last_s);
  One(out, "glossy_back_end_max_seconds", "gauge", "Wall-clock time of the slowest back end.",
      m.back_end_max_s);
  One(out, "glossy_deadline_overruns_total", "counter", "Back ends longer than their deadline.",
      D(m.deadline_overruns));

  const status::Uncertainty& u = s.uncertainty;
  One(out, "glossy_uncertainty_ratio", "gauge", "U_r = D(Sigma_r) / D(Sigma_allow) (Eq. 5).",
      u.u_r);
  One(out, "glossy_uncertainty_d_opt", "gauge", "D(Sigma_r) = det(Sigma_r)^(1/3), world XYH.",
      u.d_sigma_r);
  One(out, "glossy_uncertainty_d_opt_allowed", "gauge", "D(Sigma_allow), the revisit threshold.",
      u.d_sigma_allow);

  const status::LoopClosures& l = s.loop_closures;
  One(out, "glossy_loop_closures_attempted_total", "counter", "Loop-closure ICP attempts.",
      D(l.attempted));
  One(out, "glossy_loop_closures_accepted_total", "counter", "Accepted loop closures.",
      D(l.accepted));
  Family(out, "glossy_loop_closures_rejected_total", "counter",
         "Rejected loop-closure attempts by reason.");
  for (const status::NamedCount& c : Used(l.rejected.data(), l.reason_count, l.rejected.size()))
    Sample(out, "glossy_loop_closures_rejected_total", {{"reason", c.name.view()}}, D(c.count));

  Family(out, "glossy_map_voxels", "gauge", "Global-map voxels by state.");
  Sample(out, "glossy_map_voxels", {{"state", "known"}}, D(s.map.known_voxels));
  Sample(out, "glossy_map_voxels", {{"state", "occupied"}}, D(s.map.occupied_voxels));
  Sample(out, "glossy_map_voxels", {{"state", "free"}}, D(s.map.free_voxels));
  One(out, "glossy_map_observed_ratio", "gauge",
      "Observed fraction of the volume unknown at the start.", s.map.observed_fraction);

  const auto lines = Used(s.memory.data(), s.memory_count, s.memory.size());
  struct MemoryFamily {
    std::string_view name, type, help;
  };
  const MemoryFamily memory_families[] = {
      {"glossy_memory_capacity_bytes", "gauge", "Memory-plan line capacity."},
      {"glossy_memory_used_bytes", "gauge", "Memory-plan line use."},
      {"glossy_memory_high_water_bytes", "gauge", "Memory-plan line high-water mark."},
      {"glossy_memory_refused_total", "counter", "Allocations the line refused (heap: over)."}};
  for (std::size_t f = 0; f < std::size(memory_families); ++f) {
    Family(out, memory_families[f].name, memory_families[f].type, memory_families[f].help);
    for (const status::MemoryLine& line : lines) {
      const alloc::ResourceStats& st = line.stats;
      const double v = f == 0   ? D(st.capacity)
                       : f == 1 ? D(st.used)
                       : f == 2 ? D(st.high_water)
                                : D(st.overflows);
      Sample(out, memory_families[f].name,
             {{"line", line.name.view()}, {"kind", line.heap ? "heap" : "arena"}}, v);
    }
  }
  One(out, "glossy_heap_allocations_after_seal_total", "counter",
      "Heap allocations anywhere in the process after start-up.", D(s.heap_allocations_after_seal));

  const auto queues = Used(s.queues.data(), s.queue_count, s.queues.size());
  const MemoryFamily queue_families[] = {
      {"glossy_queue_capacity_items", "gauge", "Queue capacity."},
      {"glossy_queue_depth_items", "gauge", "Queue depth."},
      {"glossy_queue_high_water_items", "gauge", "Queue high-water mark."},
      {"glossy_queue_dropped_total", "counter", "Items the queue dropped or refused."}};
  for (std::size_t f = 0; f < std::size(queue_families); ++f) {
    Family(out, queue_families[f].name, queue_families[f].type, queue_families[f].help);
    for (const status::Queue& q : queues) {
      const double v = f == 0   ? D(q.stats.capacity)
                       : f == 1 ? D(q.stats.used)
                       : f == 2 ? D(q.stats.high_water)
                                : D(q.stats.overflows);
      Sample(out, queue_families[f].name, {{"queue", q.name.view()}}, v);
    }
  }

  const auto faults = Used(s.faults.data(), s.fault_count, s.faults.size());
  const MemoryFamily fault_families[] = {
      {"glossy_fault_active", "gauge", "1 while the sensor fault is under way."},
      {"glossy_fault_samples", "gauge",
       "Samples the fault concerned (streams_silent: streams now)."},
      {"glossy_fault_seconds", "gauge",
       "Time the fault lasted (streams_silent: the longest silence now)."}};
  for (std::size_t f = 0; f < std::size(fault_families); ++f) {
    Family(out, fault_families[f].name, fault_families[f].type, fault_families[f].help);
    for (const status::Fault& k : faults) {
      const double v = f == 0 ? (k.active ? 1.0 : 0.0) : f == 1 ? D(k.count) : k.seconds;
      Sample(out, fault_families[f].name, {{"fault", k.name.view()}}, v);
    }
  }

  const auto capacities = Used(s.capacities.data(), s.capacity_count, s.capacities.size());
  const MemoryFamily capacity_families[] = {
      {"glossy_capacity_items", "gauge", "A mission capacity (capacities.*)."},
      {"glossy_capacity_used_items", "gauge", "Its use now."},
      {"glossy_capacity_high_water_items", "gauge", "Its high-water mark."},
      {"glossy_capacity_refused_total", "counter", "Items refused because it was full."}};
  for (std::size_t f = 0; f < std::size(capacity_families); ++f) {
    Family(out, capacity_families[f].name, capacity_families[f].type, capacity_families[f].help);
    for (const status::Capacity& c : capacities) {
      const double v = f == 0   ? D(c.stats.capacity)
                       : f == 1 ? D(c.stats.used)
                       : f == 2 ? D(c.stats.high_water)
                                : D(c.stats.overflows);
      Sample(out, capacity_families[f].name, {{"capacity", c.name.view()}}, v);
    }
  }

  const auto stages = Used(s.stages.data(), s.stage_count, s.stages.size());
  const MemoryFamily stage_families[] = {
      {"glossy_stage_last_seconds", "gauge", "Back-end stage time, last submap."},
      {"glossy_stage_mean_seconds", "gauge", "Back-end stage time, mean per submap."},
      {"glossy_stage_max_seconds", "gauge", "Back-end stage time, slowest submap."},
      {"glossy_stage_runs_total", "counter", "Back-end stage runs."}};
  for (std::size_t f = 0; f < std::size(stage_families); ++f) {
    Family(out, stage_families[f].name, stage_families[f].type, stage_families[f].help);
    for (const status::StageTiming& t : stages) {
      const double v = f == 0   ? t.last_ms * 1e-3
                       : f == 1 ? t.mean_ms * 1e-3
                       : f == 2 ? t.max_ms * 1e-3
                                : D(t.runs);
      Sample(out, stage_families[f].name, {{"stage", t.name.view()}}, v);
    }
  }

  const auto streams = Used(s.streams.data(), s.stream_count, s.streams.size());
  Family(out, "glossy_sensor_age_seconds", "gauge",
         "Time since the stream's last accepted sample (NaN: none yet).");
  for (const status::StreamHealth& h : streams)
    Sample(out, "glossy_sensor_age_seconds", {{"stream", h.name.view()}},
           h.age_s < 0 ? std::nan("") : h.age_s);
  Family(out, "glossy_sensor_accepted_total", "counter", "Samples that passed validation.");
  for (const status::StreamHealth& h : streams)
    Sample(out, "glossy_sensor_accepted_total", {{"stream", h.name.view()}}, D(h.accepted));
  Family(out, "glossy_sensor_missed_total", "counter",
         "Samples missing by the source's sequence numbers.");
  for (const status::StreamHealth& h : streams)
    Sample(out, "glossy_sensor_missed_total", {{"stream", h.name.view()}}, D(h.missed));
  Family(out, "glossy_sensor_rejected_total", "counter", "Samples refused, by reason.");
  for (const status::StreamHealth& h : streams)
    for (const status::NamedCount& c : Used(h.rejected.data(), h.reason_count, h.rejected.size()))
      Sample(out, "glossy_sensor_rejected_total",
             {{"stream", h.name.view()}, {"reason", c.name.view()}}, D(c.count));

  One(out, "glossy_web_requests_total", "counter", "Status-server requests answered.",
      D(server.requests));
  One(out, "glossy_web_errors_total", "counter", "Status-server answers with 4xx or 5xx.",
      D(server.errors));
  One(out, "glossy_web_not_ready_total", "counter", "Status-server answers 503.",
      D(server.not_ready));
  One(out, "glossy_web_too_large_total", "counter", "Status-server answers 413.",
      D(server.too_large));
  One(out, "glossy_web_log_messages_total", "counter", "Civetweb error-log lines.",
      D(server.log_messages));
  One(out, "glossy_web_heap_allocations_total", "counter",
      "Heap allocations by the status server's worker threads.", D(server.heap_allocations));
  One(out, "glossy_web_threads", "gauge", "Status-server worker threads.", server.threads);
}

std::size_t MaxResponseBytes() noexcept {
  // A history entry is under 1 KiB (26 numbers of at most 16 characters, 13 keys); a top-view
  // cell at most 4 characters; the status and the metrics stay under 64 KiB.
  const std::size_t history = status::History::kMaxSubmaps * 1024 + 4096;
  const std::size_t top_view = status::TopView::kMaxCells * status::TopView::kMaxCells * 4 + 4096;
  return std::max({history, top_view, std::size_t{64} * 1024});
}

}  // namespace glossy::web
