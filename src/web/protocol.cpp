// Encoding and validation of the training-view messages (docs/training-view.md §Messages).
#include "angioforce/web/protocol.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <nlohmann/json.hpp>

namespace af::web {
namespace {

using nlohmann::json;

// little-endian writers: the frame is little-endian whatever the host is
void put_u16(std::string& b, std::size_t at, std::uint16_t v) {
  b[at] = static_cast<char>(v & 0xff);
  b[at + 1] = static_cast<char>(v >> 8);
}
void put_u32(std::string& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
void put_u64(std::string& b, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
void put_f64(std::string& b, std::size_t at, double v) {
  put_u64(b, at, std::bit_cast<std::uint64_t>(v));
}
void put_f32(std::string& b, std::size_t at, float v) {
  put_u32(b, at, std::bit_cast<std::uint32_t>(v));
}
std::uint16_t get_u16(std::string_view b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) |
                                    (static_cast<unsigned char>(b[at + 1]) << 8));
}
std::uint32_t get_u32(std::string_view b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}
std::uint64_t get_u64(std::string_view b, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}
double get_f64(std::string_view b, std::size_t at) { return std::bit_cast<double>(get_u64(b, at)); }
float get_f32(std::string_view b, std::size_t at) { return std::bit_cast<float>(get_u32(b, at)); }

// the f64 fields of the state frame: one table read by both the encoder and the decoder, so
// the order cannot drift between them
struct ScalarField {
  const char* name;
  double Snapshot::*top = nullptr;
  double StepReport::*report = nullptr;
  double LoopTelemetry::*telemetry = nullptr;
  int tip_axis = -1;  // p_tip component
  int weight = -1;    // weights component
};

const std::array<ScalarField, kStateScalars>& scalar_fields() {
  static const std::array<ScalarField, kStateScalars> fields{{
      {"t", &Snapshot::t},
      {"insertion", nullptr, &StepReport::insertion},
      {"rotation", nullptr, &StepReport::rotation},
      {"tip_x", nullptr, nullptr, nullptr, 0},
      {"tip_y", nullptr, nullptr, nullptr, 1},
      {"tip_z", nullptr, nullptr, nullptr, 2},
      {"f_collision", nullptr, &StepReport::f_collision},
      {"f_friction", nullptr, &StepReport::f_friction},
      {"f_blood", nullptr, &StepReport::f_blood},
      {"f_viscous", nullptr, &StepReport::f_viscous},
      {"f_sum", nullptr, &StepReport::f_sum},
      {"f_fused", nullptr, &StepReport::f_fused},
      {"f_proximal", nullptr, &StepReport::f_proximal},
      {"torque_proximal", nullptr, &StepReport::torque_proximal},
      {"max_deformation", nullptr, &StepReport::max_deformation},
      {"insertion_speed", &Snapshot::insertion_speed},
      {"tip_arc_length", &Snapshot::tip_arc_length},
      {"w_collision", nullptr, nullptr, nullptr, -1, 0},
      {"w_friction", nullptr, nullptr, nullptr, -1, 1},
      {"w_blood", nullptr, nullptr, nullptr, -1, 2},
      {"w_viscous", nullptr, nullptr, nullptr, -1, 3},
      {"force_command", &Snapshot::force_command},
      {"torque_command", &Snapshot::torque_command},
      {"force_threshold", &Snapshot::force_threshold},
      {"period_p50", nullptr, nullptr, &LoopTelemetry::period_p50},
      {"period_p99", nullptr, nullptr, &LoopTelemetry::period_p99},
      {"period_p999", nullptr, nullptr, &LoopTelemetry::period_p999},
      {"period_max", nullptr, nullptr, &LoopTelemetry::period_max},
      {"compute_p50", nullptr, nullptr, &LoopTelemetry::compute_p50},
      {"compute_p99", nullptr, nullptr, &LoopTelemetry::compute_p99},
      {"compute_p999", nullptr, nullptr, &LoopTelemetry::compute_p999},
      {"compute_max", nullptr, nullptr, &LoopTelemetry::compute_max},
  }};
  return fields;
}

// the f64 fields of each instrument in the instrument-set part (one table for both directions)
struct InstrumentField {
  const char* name;
  double InstrumentSnapshot::*top = nullptr;
  double StepReport::*report = nullptr;
  int tip_axis = -1;  // p_tip component
};

const std::array<InstrumentField, kInstrumentScalars>& instrument_fields() {
  static const std::array<InstrumentField, kInstrumentScalars> fields{{
      {"insertion", nullptr, &StepReport::insertion},
      {"rotation", nullptr, &StepReport::rotation},
      {"tip_x", nullptr, nullptr, 0},
      {"tip_y", nullptr, nullptr, 1},
      {"tip_z", nullptr, nullptr, 2},
      {"f_collision", nullptr, &StepReport::f_collision},
      {"f_friction", nullptr, &StepReport::f_friction},
      {"f_blood", nullptr, &StepReport::f_blood},
      {"f_viscous", nullptr, &StepReport::f_viscous},
      {"f_sum", nullptr, &StepReport::f_sum},
      {"f_fused", nullptr, &StepReport::f_fused},
      {"f_proximal", nullptr, &StepReport::f_proximal},
      {"torque_proximal", nullptr, &StepReport::torque_proximal},
      {"max_deformation", nullptr, &StepReport::max_deformation},
      {"insertion_speed", &InstrumentSnapshot::insertion_speed},
      {"tip_arc_length", &InstrumentSnapshot::tip_arc_length},
      {"force_command", &InstrumentSnapshot::force_command},
      {"torque_command", &InstrumentSnapshot::torque_command},
      {"f_device", &InstrumentSnapshot::device_normal_force},
  }};
  return fields;
}

double& instrument_ref(InstrumentSnapshot& s, const InstrumentField& f) {
  if (f.top) return s.*f.top;
  if (f.report) return s.report.*f.report;
  return s.report.p_tip[f.tip_axis];
}

double& scalar_ref(Snapshot& s, const ScalarField& f) {
  if (f.top) return s.*f.top;
  if (f.report) return s.report.*f.report;
  if (f.telemetry) return s.telemetry.*f.telemetry;
  if (f.tip_axis >= 0) return s.report.p_tip[f.tip_axis];
  return s.weights[static_cast<std::size_t>(f.weight)];
}

double scalar_value(const Snapshot& s, const ScalarField& f) {
  return scalar_ref(const_cast<Snapshot&>(s), f);
}

// JSON cannot hold NaN or infinity: such values are sent as null
json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// coordinates rounded to 1 um keep the scene message short (shortest round-trip printing)
double round_um(double v) { return std::isfinite(v) ? std::round(v * 1e6) / 1e6 : 0.0; }

// the flat fields of the metrics, in the CSV's column order (docs/training-view.md)
const char* const kMetricColumns[] = {"procedure_time_s",
                                      "tip_path_length_m",
                                      "max_proximal_force_N",
                                      "mean_proximal_force_N",
                                      "time_above_threshold_s",
                                      "wall_contacts",
                                      "excessive_deformation_events",
                                      "task_state",
                                      "time_to_target_s",
                                      "task_completed_s",
                                      "wall_force_limit_N",
                                      "wall_force_exceedances",
                                      "wall_force_exceedance_time_s",
                                      "peak_wall_force_N",
                                      "buckling_events",
                                      "prolapse_events",
                                      "hand_path_length_m",
                                      "total_rotation_rad",
                                      "fluoro_time_s",
                                      "fluoro_pulses",
                                      "cine_runs",
                                      "cine_frames",
                                      "cine_time_s",
                                      "dap_proxy_mGy_cm2",
                                      "air_kerma_proxy_mGy",
                                      "contrast_volume_mL",
                                      "contrast_injections",
                                      "milestones"};

json xyz(const std::array<double, 3>& p) {
  return json::array({finite_or_null(p[0]), finite_or_null(p[1]), finite_or_null(p[2])});
}

json metrics_object(const SessionMetrics& m) {
  const TaskMetrics& t = m.task;
  const ImagingMetrics& x = m.imaging;
  json milestones = json::array();
  for (int i = 0; i < std::clamp(t.n_milestones, 0, kMaxMilestones); ++i) {
    const Milestone& ms = t.milestones[static_cast<std::size_t>(i)];
    milestones.push_back(json{{"branch", std::string(ms.name.data())},
                              {"branch_index", ms.branch_index},
                              {"time_s", finite_or_null(ms.time)}});
  }
  json spots = json::array();
  for (int i = 0; i < std::clamp(t.n_spots, 0, kMaxExceedanceSpots); ++i) {
    const ExceedanceSpot& sp = t.spots[static_cast<std::size_t>(i)];
    spots.push_back(json{{"start_s", finite_or_null(sp.start_time)},
                         {"duration_s", finite_or_null(sp.duration)},
                         {"peak_N", finite_or_null(sp.peak_force)},
                         {"position_m", xyz(sp.position)},
                         {"branch_index", sp.branch_index},
                         {"arc_length_m", finite_or_null(sp.arc_length)}});
  }
  json events = json::array();
  for (int i = 0; i < std::clamp(t.n_tip_events, 0, kMaxTipEvents); ++i) {
    const TipEvent& e = t.tip_events[static_cast<std::size_t>(i)];
    events.push_back(json{{"kind", e.kind == TipEventKind::kBuckling ? "buckling" : "prolapse"},
                          {"time_s", finite_or_null(e.time)},
                          {"position_m", xyz(e.position)},
                          {"branch_index", e.branch_index},
                          {"arc_length_m", finite_or_null(e.arc_length)},
                          {"hand_advance_m", finite_or_null(e.hand_advance)},
                          {"tip_advance_m", finite_or_null(e.tip_advance)}});
  }
  return json{{"procedure_time_s", finite_or_null(m.procedure_time)},
              {"tip_path_length_m", finite_or_null(m.tip_path_length)},
              {"max_proximal_force_N", finite_or_null(m.max_proximal_force)},
              {"mean_proximal_force_N", finite_or_null(m.mean_proximal_force)},
              {"time_above_threshold_s", finite_or_null(m.time_above_threshold)},
              {"wall_contacts", m.wall_contacts},
              {"excessive_deformation_events", m.excessive_deformation_events},
              {"task_state", task_state_name(t.state)},
              {"time_to_target_s", finite_or_null(t.time_to_target)},
              {"task_completed_s", finite_or_null(t.completed_at)},
              {"time_in_target_s", finite_or_null(t.time_in_target)},
              {"tip_depth_m", finite_or_null(t.tip_depth)},
              {"distance_to_target_m", finite_or_null(t.distance_to_target)},
              {"wall_force_limit_N", finite_or_null(t.wall_force_limit)},
              {"wall_force_exceedances", t.exceedances},
              {"wall_force_exceedance_time_s", finite_or_null(t.exceedance_time)},
              {"peak_wall_force_N", finite_or_null(t.peak_wall_force)},
              {"buckling_events", t.buckling_events},
              {"prolapse_events", t.prolapse_events},
              {"hand_path_length_m", finite_or_null(t.insertion_path_length)},
              {"total_rotation_rad", finite_or_null(t.total_rotation)},
              // as the page's X-ray and contrast modules last reported them
              {"fluoro_time_s", finite_or_null(x.fluoro_time)},
              {"fluoro_pulses", x.fluoro_pulses},
              {"cine_runs", x.cine_runs},
              {"cine_frames", x.cine_frames},
              {"cine_time_s", finite_or_null(x.cine_time)},
              {"dap_proxy_mGy_cm2", finite_or_null(x.dap_proxy)},
              {"air_kerma_proxy_mGy", finite_or_null(x.air_kerma_proxy)},
              {"contrast_volume_mL", finite_or_null(x.contrast_volume * 1e6)},
              {"contrast_injections", x.contrast_injections},
              {"milestones", std::move(milestones)},
              {"exceedance_spots", std::move(spots)},
              {"tip_events", std::move(events)}};
}

// one CSV field (RFC 4180): numbers as JSON prints them, strings quoted, milestones as
// "branch=time;..." (time empty while not reached), null empty
std::string csv_field(const json& v) {
  auto quote = [](const std::string& x) {
    std::string q = "\"";
    for (char c : x) {
      if (c == '"') q += '"';
      q += c;
    }
    q += '"';
    return q;
  };
  if (v.is_null()) return "";
  if (v.is_string()) return quote(v.get<std::string>());
  if (v.is_array()) {
    std::string list;
    for (const json& e : v) {
      if (!list.empty()) list += ';';
      list.append(e.value("branch", std::string())).append("=");
      if (e.contains("time_s") && e["time_s"].is_number()) list += e["time_s"].dump();
    }
    return quote(list);
  }
  return v.dump();
}

// a client's string as quoted in an error: at most `max` bytes, control characters (a newline
// would break the one-line error) as '?'
std::string echo(const std::string& s, std::size_t max) {
  std::string out = s.substr(0, max);
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return out;
}

// the page's X-ray and contrast totals: {"type":"imaging","generation":g, the nine counters};
// every field present, counts non-negative integers, the rest finite numbers in [0, max]
bool decode_imaging(const json& j, UiCommand& c, std::string& error) {
  struct Field {
    const char* name;
    double max;            // largest accepted value (a bound, far above any session's)
    double* real;          // a number, or
    std::uint64_t* count;  // an integer
    double scale;          // wire unit -> stored unit
  };
  ImagingMetrics& x = c.imaging;
  const Field fields[] = {
      {"fluoro_time_s", 1e6, &x.fluoro_time, nullptr, 1.0},
      {"fluoro_pulses", 1e9, nullptr, &x.fluoro_pulses, 1.0},
      {"cine_runs", 1e6, nullptr, &x.cine_runs, 1.0},
      {"cine_frames", 1e9, nullptr, &x.cine_frames, 1.0},
      {"cine_time_s", 1e6, &x.cine_time, nullptr, 1.0},
      {"dap_proxy_mGy_cm2", 1e12, &x.dap_proxy, nullptr, 1.0},
      {"air_kerma_proxy_mGy", 1e9, &x.air_kerma_proxy, nullptr, 1.0},
      {"contrast_volume_mL", 1e6, &x.contrast_volume, nullptr, 1e-6},  // mL -> m^3
      {"contrast_injections", 1e6, nullptr, &x.contrast_injections, 1.0},
  };
  // exactly these keys
  for (const auto& item : j.items()) {
    const std::string& key = item.key();
    const bool known = key == "type" || key == "generation" ||
                       std::any_of(std::begin(fields), std::end(fields),
                                   [&](const Field& f) { return key == f.name; });
    if (!known) {
      error = "\"imaging\" message has an unexpected field \"" + echo(key, 32) + "\"";
      return false;
    }
  }
  const auto g = j.find("generation");
  if (g == j.end() || !g->is_number_unsigned()) {
    error = "\"imaging\" message needs a non-negative integer field \"generation\"";
    return false;
  }
  c.generation = g->get<std::uint64_t>();
  for (const Field& f : fields) {
    const auto it = j.find(f.name);
    char bound[32];
    std::snprintf(bound, sizeof bound, "%g", f.max);
    if (f.count) {
      if (it == j.end() || !(it->is_number_unsigned() || it->is_number_integer())) {
        error = std::string("\"imaging\" message needs an integer field \"") + f.name + "\"";
        return false;
      }
      const std::int64_t v = it->is_number_unsigned()
                                 ? static_cast<std::int64_t>(std::min<std::uint64_t>(
                                       it->get<std::uint64_t>(), std::uint64_t{1} << 62))
                                 : it->get<std::int64_t>();
      if (v < 0 || static_cast<double>(v) > f.max) {
        error = std::string("\"imaging\" field \"") + f.name + "\" must be in [0, " + bound + "]";
        return false;
      }
      *f.count = static_cast<std::uint64_t>(v);
    } else {
      if (it == j.end() || !it->is_number()) {
        error = std::string("\"imaging\" message needs a number field \"") + f.name + "\"";
        return false;
      }
      const double v = it->get<double>();
      if (!(v >= 0.0 && v <= f.max)) {
        error = std::string("\"imaging\" field \"") + f.name + "\" must be in [0, " + bound + "]";
        return false;
      }
      *f.real = v * f.scale;
    }
  }
  return true;
}

}  // namespace

const std::vector<std::string>& state_scalar_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& f : scalar_fields()) n.emplace_back(f.name);
    return n;
  }();
  return names;
}

const std::vector<std::string>& instrument_scalar_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& f : instrument_fields()) n.emplace_back(f.name);
    return n;
  }();
  return names;
}

std::string encode_state(const Snapshot& s) {
  const int n = std::clamp(s.n_nodes, 0, kMaxSnapshotNodes);
  const auto un = static_cast<std::size_t>(n);
  const int n_set = s.n_instruments > 1 ? std::min(s.n_instruments, kMaxSnapshotInstruments) : 0;
  std::string b(kStateHeaderBytes + 16 * un + (n_set > 0 ? instrument_part_bytes(n_set) : 0), '\0');

  // fixed header
  put_u32(b, 0, kStateMagic);
  put_u16(b, 4, static_cast<std::uint16_t>(kProtocolVersion));
  b[6] = static_cast<char>(s.link);
  b[7] = static_cast<char>(s.run);
  put_u32(b, 8, static_cast<std::uint32_t>(n));
  std::uint32_t flags = 0;
  if (s.force_warning) flags |= kFlagForceWarning;
  if (s.report.events & kEventExcessiveDeformation) flags |= kFlagExcessiveDeformation;
  if (s.report.events & kEventNonFinite) flags |= kFlagNonFinite;
  if (s.report.events & kEventInputRejected) flags |= kFlagInputRejected;
  if (n_set > 0) flags |= kFlagInstrumentSet;
  put_u32(b, 12, flags);
  put_u64(b, 16, s.tick);
  put_u64(b, 24, s.scene_generation);
  put_u64(b, 32, s.frames_dropped);
  put_u64(b, 40, s.excessive_deformation_events);
  put_u64(b, 48, s.telemetry.ticks);
  put_u64(b, 56, s.telemetry.overruns);
  put_u32(b, 64, static_cast<std::uint32_t>(s.report.contacts));
  put_u32(b, 68, static_cast<std::uint32_t>(s.tip_branch_index));

  // scalars in table order
  std::size_t at = 72;
  for (const auto& f : scalar_fields()) {
    put_f64(b, at, scalar_value(s, f));
    at += 8;
  }

  // node positions, then per-node contact force
  for (std::size_t i = 0; i < un; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      put_f32(b, at, s.x[i][k]);
      at += 4;
    }
  }
  for (std::size_t i = 0; i < un; ++i) {
    put_f32(b, at, s.contact_force[i]);
    at += 4;
  }

  // an instrument set: every instrument's nodes, numbers and command
  if (n_set > 0) {
    put_u32(b, at, static_cast<std::uint32_t>(n_set));
    put_u32(b, at + 4, static_cast<std::uint32_t>(std::clamp(s.driven, 0, n_set - 1)));
    at += 8;
    for (int k = 0; k < n_set; ++k) {
      const InstrumentSnapshot& is = s.instruments[static_cast<std::size_t>(k)];
      const int first = std::clamp(is.first_node, 0, n);
      put_u32(b, at, static_cast<std::uint32_t>(first));
      put_u32(b, at + 4, static_cast<std::uint32_t>(std::clamp(is.n_nodes, 0, n - first)));
      put_u32(b, at + 8, static_cast<std::uint32_t>(is.report.contacts));
      put_u32(b, at + 12, static_cast<std::uint32_t>(is.tip_branch_index));
      at += 16;
      for (const auto& f : instrument_fields()) {
        put_f64(b, at, instrument_ref(const_cast<InstrumentSnapshot&>(is), f));
        at += 8;
      }
    }
  }
  return b;
}

std::optional<Snapshot> decode_state(std::string_view b) {
  if (b.size() < kStateHeaderBytes) return std::nullopt;
  if (get_u32(b, 0) != kStateMagic || get_u16(b, 4) != kProtocolVersion) return std::nullopt;
  const std::uint32_t n = get_u32(b, 8);
  if (n > static_cast<std::uint32_t>(kMaxSnapshotNodes)) return std::nullopt;
  const bool set = (get_u32(b, 12) & kFlagInstrumentSet) != 0;
  const std::size_t nodes_end = kStateHeaderBytes + 16 * static_cast<std::size_t>(n);
  int n_set = 0;
  if (set) {
    if (b.size() < nodes_end + 8) return std::nullopt;
    n_set = static_cast<int>(std::min<std::uint32_t>(get_u32(b, nodes_end), 1000));
    if (n_set < 2 || n_set > kMaxSnapshotInstruments) return std::nullopt;
    if (b.size() != nodes_end + instrument_part_bytes(n_set)) return std::nullopt;
  } else if (b.size() != nodes_end) {
    return std::nullopt;
  }
  const auto link = static_cast<unsigned char>(b[6]);
  const auto run = static_cast<unsigned char>(b[7]);
  if (link > static_cast<unsigned char>(LinkState::kLinkLost) ||
      run > static_cast<unsigned char>(RunState::kStopped))
    return std::nullopt;

  // fixed header
  Snapshot s;
  s.link = static_cast<LinkState>(link);
  s.run = static_cast<RunState>(run);
  s.n_nodes = static_cast<int>(n);
  const std::uint32_t flags = get_u32(b, 12);
  s.force_warning = (flags & kFlagForceWarning) != 0;
  if (flags & kFlagExcessiveDeformation) s.report.events |= kEventExcessiveDeformation;
  if (flags & kFlagNonFinite) s.report.events |= kEventNonFinite;
  if (flags & kFlagInputRejected) s.report.events |= kEventInputRejected;
  s.tick = get_u64(b, 16);
  s.scene_generation = get_u64(b, 24);
  s.frames_dropped = get_u64(b, 32);
  s.excessive_deformation_events = get_u64(b, 40);
  s.telemetry.ticks = get_u64(b, 48);
  s.telemetry.overruns = get_u64(b, 56);
  s.report.contacts = static_cast<int>(get_u32(b, 64));
  s.tip_branch_index = static_cast<int>(get_u32(b, 68));

  // scalars, nodes, contact forces
  std::size_t at = 72;
  for (const auto& f : scalar_fields()) {
    scalar_ref(s, f) = get_f64(b, at);
    at += 8;
  }
  s.report.t = s.t;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      s.x[i][k] = get_f32(b, at);
      at += 4;
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    s.contact_force[i] = get_f32(b, at);
    at += 4;
  }
  s.n_instruments = 1;
  s.instruments[0].n_nodes = static_cast<int>(n);
  if (n_set > 0) {
    s.n_instruments = n_set;
    s.driven = static_cast<int>(get_u32(b, at + 4));
    if (s.driven >= n_set) return std::nullopt;
    at += 8;
    for (int k = 0; k < n_set; ++k) {
      InstrumentSnapshot& is = s.instruments[static_cast<std::size_t>(k)];
      is.first_node = static_cast<int>(get_u32(b, at));
      is.n_nodes = static_cast<int>(get_u32(b, at + 4));
      if (static_cast<std::uint32_t>(is.first_node) > n ||
          static_cast<std::uint32_t>(is.n_nodes) > n - static_cast<std::uint32_t>(is.first_node))
        return std::nullopt;
      is.report.contacts = static_cast<int>(get_u32(b, at + 8));
      is.tip_branch_index = static_cast<int>(get_u32(b, at + 12));
      at += 16;
      for (const auto& f : instrument_fields()) {
        instrument_ref(is, f) = get_f64(b, at);
        at += 8;
      }
    }
  }
  return s;
}

std::string encode_hello(const std::vector<std::string>& scenarios, double stream_hz) {
  return json{{"type", "hello"},
              {"version", kProtocolVersion},
              {"scenarios", scenarios},
              {"stream_hz", stream_hz},
              {"max_message_bytes", kMaxClientMessageBytes},
              {"state_scalars", state_scalar_names()},
              {"instrument_scalars", instrument_scalar_names()}}
      .dump();
}

// the task as the page shows it: spec, and the path of branch indices from the access
static json task_object(const SceneInfo& scene) {
  if (!scene.task) return nullptr;
  const TaskSpec& t = *scene.task;
  json path = json::array();
  const auto& bs = scene.centerline.branches;
  for (int k = t.target_branch_index, n = 0;
       k >= 0 && k < static_cast<int>(bs.size()) && n <= static_cast<int>(bs.size());
       k = bs[static_cast<std::size_t>(k)].parent_index, ++n)
    path.insert(path.begin(), k);
  return json{{"name", t.name},
              {"description", t.description},
              {"target_branch", t.target_branch},
              {"target_branch_index", t.target_branch_index},
              {"target_depth", finite_or_null(t.target_depth)},
              {"tolerance", finite_or_null(t.tolerance)},
              {"time_allowed", finite_or_null(t.time_allowed)},
              {"wall_force_limit", finite_or_null(t.wall_force_limit)},
              {"hold_time", finite_or_null(t.hold_time)},
              {"path", std::move(path)}};
}

// the instruments as the page draws them (docs/training-view.md "Instrument sets")
static json instruments_array(const SceneInfo& scene) {
  json out = json::array();
  for (const InstrumentInfo& i : scene.instruments)
    out.push_back(json{{"name", i.name},
                       {"kind", i.catheter ? "catheter" : "guidewire"},
                       {"radius", finite_or_null(i.radius)},
                       {"inner_radius", finite_or_null(i.inner_radius)},
                       {"length", finite_or_null(i.length)},
                       {"n_nodes", i.n_nodes}});
  return out;
}

std::string encode_scene(const SceneInfo& scene) {
  // centerline branches: flat xyz lists [m]
  json branches = json::array();
  for (const auto& br : scene.centerline.branches) {
    json pts = json::array();
    for (const auto& p : br.points) {
      pts.push_back(round_um(p.x()));
      pts.push_back(round_um(p.y()));
      pts.push_back(round_um(p.z()));
    }
    json radius = json::array();
    for (double r : br.radius) radius.push_back(round_um(r));
    double length = 0.0;
    for (std::size_t i = 1; i < br.points.size(); ++i)
      length += (br.points[i] - br.points[i - 1]).norm();
    branches.push_back(json{{"name", br.name},
                            {"points", std::move(pts)},
                            {"radius", std::move(radius)},
                            {"parent", br.parent_index},
                            {"parent_arc_length", finite_or_null(br.parent_arc_length)},
                            {"length", finite_or_null(length)},
                            // the blood flow the page's contrast transport follows
                            {"flow_rate", finite_or_null(br.flow_rate)},
                            {"flow_direction", br.flow_direction}});
  }

  // lumen surface: only complete triangles whose indices exist
  json vertices = json::array();
  for (float v : scene.surface_vertices) vertices.push_back(round_um(v));
  const std::size_t n_vertices = scene.surface_vertices.size() / 3;
  json triangles = json::array();
  const std::size_t n_tri = scene.surface_triangles.size() / 3;
  for (std::size_t t = 0; t < n_tri; ++t) {
    const auto* idx = &scene.surface_triangles[3 * t];
    if (idx[0] >= n_vertices || idx[1] >= n_vertices || idx[2] >= n_vertices) continue;
    triangles.push_back(idx[0]);
    triangles.push_back(idx[1]);
    triangles.push_back(idx[2]);
  }
  return json{
      {"type", "scene"},
      {"generation", scene.generation},
      {"scenario", scene.scenario_name},
      {"device", scene.device_name},
      {"instrument_radius", finite_or_null(scene.instrument_radius)},
      {"max_deformation", finite_or_null(scene.max_deformation)},
      {"branches", std::move(branches)},
      {"task", task_object(scene)},
      {"instruments", instruments_array(scene)},
      {"surface", json{{"vertices", std::move(vertices)}, {"triangles", std::move(triangles)}}}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string encode_metrics(const SessionMetrics& m, RunState run) {
  return json{{"type", "metrics"}, {"run", run_state_name(run)}, {"metrics", metrics_object(m)}}
      .dump();
}

std::string metrics_json(const SessionMetrics& m, const std::string& scenario) {
  json j = metrics_object(m);
  j["scenario"] = scenario;
  return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

std::string metrics_csv(const SessionMetrics& m, const std::string& scenario) {
  const json o = metrics_object(m);
  // (appends only: GCC 12 reports a false -Wrestrict on "," + std::string)
  std::string head = "scenario", row = csv_field(json(scenario));
  for (const char* k : kMetricColumns) {
    head.append(",").append(k);
    row.append(",").append(csv_field(o[k]));
  }
  head.append("\n").append(row).append("\n");
  return head;
}

std::string encode_error(std::string_view message, std::uint64_t count) {
  return json{{"type", "error"}, {"message", std::string(message)}, {"count", count}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}

std::string encode_ack(std::string_view command, bool queued) {
  return json{{"type", "ack"}, {"command", std::string(command)}, {"queued", queued}}.dump();
}

std::string state_summary_json(const Snapshot& s) {
  json j{{"tick", s.tick},
         {"t", finite_or_null(s.t)},
         {"scene_generation", s.scene_generation},
         {"run", run_state_name(s.run)},
         {"link", link_state_name(s.link)},
         {"insertion", finite_or_null(s.report.insertion)},
         {"rotation", finite_or_null(s.report.rotation)},
         {"insertion_speed", finite_or_null(s.insertion_speed)},
         {"f_proximal", finite_or_null(s.report.f_proximal)},
         {"f_fused", finite_or_null(s.report.f_fused)},
         {"contacts", s.report.contacts},
         {"tip_branch_index", s.tip_branch_index},
         {"tip_arc_length", finite_or_null(s.tip_arc_length)},
         {"force_warning", s.force_warning},
         {"n_nodes", s.n_nodes},
         {"telemetry", json{{"ticks", s.telemetry.ticks},
                            {"overruns", s.telemetry.overruns},
                            {"period_p50", finite_or_null(s.telemetry.period_p50)},
                            {"period_p99", finite_or_null(s.telemetry.period_p99)},
                            {"period_p999", finite_or_null(s.telemetry.period_p999)},
                            {"period_max", finite_or_null(s.telemetry.period_max)},
                            {"compute_p50", finite_or_null(s.telemetry.compute_p50)},
                            {"compute_p99", finite_or_null(s.telemetry.compute_p99)},
                            {"compute_p999", finite_or_null(s.telemetry.compute_p999)},
                            {"compute_max", finite_or_null(s.telemetry.compute_max)}}}};
  // an instrument set: the driven one (the fields above) and every instrument
  if (s.n_instruments > 1) {
    j["driven"] = s.driven;
    json list = json::array();
    for (int k = 0; k < std::min(s.n_instruments, kMaxSnapshotInstruments); ++k) {
      const InstrumentSnapshot& is = s.instruments[static_cast<std::size_t>(k)];
      list.push_back(json{{"insertion", finite_or_null(is.report.insertion)},
                          {"rotation", finite_or_null(is.report.rotation)},
                          {"f_proximal", finite_or_null(is.report.f_proximal)},
                          {"force_command", finite_or_null(is.force_command)},
                          {"contacts", is.report.contacts},
                          {"tip_branch_index", is.tip_branch_index},
                          {"n_nodes", is.n_nodes}});
    }
    j["instruments"] = std::move(list);
  }
  return j.dump();
}

std::optional<ClientMessage> decode_client_message(std::string_view text,
                                                   const std::vector<std::string>& scenarios,
                                                   std::string& error) {
  // size and syntax
  if (text.size() > kMaxClientMessageBytes) {
    error = "message of " + std::to_string(text.size()) + " bytes exceeds the limit of " +
            std::to_string(kMaxClientMessageBytes);
    return std::nullopt;
  }
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    error = "message is not valid JSON";
    return std::nullopt;
  }
  if (!j.is_object()) {
    error = "message must be a JSON object";
    return std::nullopt;
  }
  const auto type_it = j.find("type");
  if (type_it == j.end() || !type_it->is_string()) {
    error = "message needs a string field \"type\"";
    return std::nullopt;
  }
  const std::string type = type_it->get<std::string>();
  // (echoed in errors through `echo`: at most 32 bytes, control characters as '?')
  // the type is echoed in error messages: keep them short
  if (type.size() > 32) {
    error = "unknown message type (" + std::to_string(type.size()) + " bytes long)";
    return std::nullopt;
  }

  // every key must be one this type expects
  auto only_keys = [&](std::initializer_list<const char*> allowed) {
    for (const auto& item : j.items()) {
      // a named copy: clang 14 cannot capture a structured binding in a lambda
      const std::string& key = item.key();
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; })) {
        error = "\"" + type + "\" message has an unexpected field \"" + echo(key, 32) + "\"";
        return false;
      }
    }
    return true;
  };

  ClientMessage out;
  out.name = type;
  using T = UiCommand::Type;
  if (type == "start" || type == "pause" || type == "reset" || type == "stop" || type == "ping") {
    if (!only_keys({"type"})) return std::nullopt;
    if (type == "ping") {
      out.kind = ClientMessage::Kind::kPing;
      return out;
    }
    out.command.type = type == "start"   ? T::kStart
                       : type == "pause" ? T::kPause
                       : type == "reset" ? T::kReset
                                         : T::kStop;
    return out;
  }
  if (type == "scenario") {
    if (!only_keys({"type", "name"})) return std::nullopt;
    const auto it = j.find("name");
    if (it == j.end() || !it->is_string()) {
      error = "\"scenario\" message needs a string field \"name\"";
      return std::nullopt;
    }
    const std::string name = it->get<std::string>();
    if (name.size() >= out.command.scenario.size()) {
      error =
          "scenario name longer than " + std::to_string(out.command.scenario.size() - 1) + " bytes";
      return std::nullopt;
    }
    if (std::find(scenarios.begin(), scenarios.end(), name) == scenarios.end()) {
      error = "unknown scenario \"" + echo(name, 64) + "\"";
      return std::nullopt;
    }
    out.command.type = T::kScenario;
    std::memcpy(out.command.scenario.data(), name.data(), name.size());
    out.command.scenario[name.size()] = '\0';
    return out;
  }
  if (type == "keys") {
    if (!only_keys({"type", "push", "pull", "ccw", "cw"})) return std::nullopt;
    bool* targets[] = {&out.command.push, &out.command.pull, &out.command.rotate_ccw,
                       &out.command.rotate_cw};
    const char* names[] = {"push", "pull", "ccw", "cw"};
    for (int k = 0; k < 4; ++k) {
      const auto it = j.find(names[k]);
      if (it == j.end() || !it->is_boolean()) {
        error = std::string("\"keys\" message needs a boolean field \"") + names[k] + "\"";
        return std::nullopt;
      }
      *targets[k] = it->get<bool>();
    }
    out.command.type = T::kKeys;
    return out;
  }
  if (type == "imaging") {
    if (!decode_imaging(j, out.command, error)) return std::nullopt;
    out.command.type = T::kImaging;
    return out;
  }
  if (type == "instrument") {
    // which instrument of a set the keys drive (docs/training-view.md "Instrument sets")
    if (!only_keys({"type", "index"})) return std::nullopt;
    const auto it = j.find("index");
    if (it == j.end() || !it->is_number_integer() || it->get<std::int64_t>() < 0 ||
        it->get<std::int64_t>() >= kMaxSnapshotInstruments) {
      error = "\"instrument\" message needs an integer field \"index\" in [0, " +
              std::to_string(kMaxSnapshotInstruments - 1) + "]";
      return std::nullopt;
    }
    out.command.type = T::kInstrument;
    out.command.instrument = static_cast<int>(it->get<std::int64_t>());
    return out;
  }
  error = "unknown message type \"" + echo(type, 32) + "\"";
  return std::nullopt;
}

const char* run_state_name(RunState r) noexcept {
  switch (r) {
    case RunState::kRunning:
      return "running";
    case RunState::kPaused:
      return "paused";
    case RunState::kStopped:
      return "stopped";
  }
  return "unknown";
}

const char* link_state_name(LinkState l) noexcept {
  switch (l) {
    case LinkState::kVirtual:
      return "virtual";
    case LinkState::kHandshake:
      return "handshake";
    case LinkState::kConnected:
      return "connected";
    case LinkState::kLinkLost:
      return "link-lost";
  }
  return "unknown";
}

}  // namespace af::web
