// Message encoding and decoding of the training view (docs/training-view.md, "Messages").
#include "angioforce/web/protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

namespace af::web {
namespace {

using nlohmann::json;

Snapshot sample_snapshot(int n) {
  Snapshot s;
  s.tick = 123456789012ull;
  s.scene_generation = 7;
  s.t = 12.345;
  s.report.insertion = 0.0421;
  s.report.rotation = -1.25;
  s.report.p_tip = Vec3(0.01, -0.02, 0.03);
  s.report.f_collision = 0.11;
  s.report.f_friction = 0.022;
  s.report.f_blood = 0.0033;
  s.report.f_viscous = -0.00044;
  s.report.f_sum = 0.13486;
  s.report.f_fused = 0.097;
  s.report.f_proximal = 0.61;
  s.report.torque_proximal = 2.5e-4;
  s.report.contacts = 9;
  s.report.max_deformation = 3.5e-3;
  s.report.events = kEventExcessiveDeformation;
  s.insertion_speed = 0.02;
  s.tip_branch_index = 3;
  s.tip_arc_length = 0.0125;
  s.weights = {0.856, 0.144, 0.0, 0.0};
  s.force_command = 0.6;
  s.torque_command = 2e-4;
  s.link = LinkState::kConnected;
  s.run = RunState::kPaused;
  s.force_warning = true;
  s.force_threshold = 0.5;
  s.frames_dropped = 5;
  s.excessive_deformation_events = 2;
  s.telemetry.period_p50 = 1e-3;
  s.telemetry.period_p99 = 1.01e-3;
  s.telemetry.period_p999 = 1.05e-3;
  s.telemetry.period_max = 1.2e-3;
  s.telemetry.compute_p50 = 1e-4;
  s.telemetry.compute_p99 = 2e-4;
  s.telemetry.compute_p999 = 3e-4;
  s.telemetry.compute_max = 4e-4;
  s.telemetry.ticks = 12345;
  s.telemetry.overruns = 1;
  s.n_nodes = n;
  for (int i = 0; i < n; ++i) {
    s.x[static_cast<std::size_t>(i)] = {0.001f * i, -0.002f * i, 0.5f};
    s.contact_force[static_cast<std::size_t>(i)] = i % 3 == 0 ? 0.01f * i : 0.0f;
  }
  return s;
}

TEST(StateFrame, RoundTripsEveryField) {
  const Snapshot s = sample_snapshot(200);
  const std::string frame = encode_state(s);
  const auto d = decode_state(frame);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->tick, s.tick);
  EXPECT_EQ(d->scene_generation, s.scene_generation);
  EXPECT_EQ(d->t, s.t);
  EXPECT_EQ(d->report.insertion, s.report.insertion);
  EXPECT_EQ(d->report.rotation, s.report.rotation);
  EXPECT_EQ(d->report.p_tip, s.report.p_tip);
  EXPECT_EQ(d->report.components(), s.report.components());
  EXPECT_EQ(d->report.f_sum, s.report.f_sum);
  EXPECT_EQ(d->report.f_fused, s.report.f_fused);
  EXPECT_EQ(d->report.f_proximal, s.report.f_proximal);
  EXPECT_EQ(d->report.torque_proximal, s.report.torque_proximal);
  EXPECT_EQ(d->report.contacts, s.report.contacts);
  EXPECT_EQ(d->report.max_deformation, s.report.max_deformation);
  EXPECT_EQ(d->report.events, s.report.events);
  EXPECT_EQ(d->insertion_speed, s.insertion_speed);
  EXPECT_EQ(d->tip_branch_index, s.tip_branch_index);
  EXPECT_EQ(d->tip_arc_length, s.tip_arc_length);
  EXPECT_EQ(d->weights, s.weights);
  EXPECT_EQ(d->force_command, s.force_command);
  EXPECT_EQ(d->torque_command, s.torque_command);
  EXPECT_EQ(d->link, s.link);
  EXPECT_EQ(d->run, s.run);
  EXPECT_EQ(d->force_warning, s.force_warning);
  EXPECT_EQ(d->force_threshold, s.force_threshold);
  EXPECT_EQ(d->frames_dropped, s.frames_dropped);
  EXPECT_EQ(d->excessive_deformation_events, s.excessive_deformation_events);
  EXPECT_EQ(d->telemetry.period_p999, s.telemetry.period_p999);
  EXPECT_EQ(d->telemetry.compute_max, s.telemetry.compute_max);
  EXPECT_EQ(d->telemetry.ticks, s.telemetry.ticks);
  EXPECT_EQ(d->telemetry.overruns, s.telemetry.overruns);
  ASSERT_EQ(d->n_nodes, 200);
  for (std::size_t i = 0; i < 200; ++i) {
    EXPECT_EQ(d->x[i], s.x[i]) << i;
    EXPECT_EQ(d->contact_force[i], s.contact_force[i]) << i;
  }
}

// the byte layout documented in protocol.hpp and docs/training-view.md, checked at its offsets
TEST(StateFrame, LayoutMatchesTheDocumentedOffsets) {
  const Snapshot s = sample_snapshot(3);
  const std::string f = encode_state(s);
  ASSERT_EQ(f.size(), 328u + 16u * 3u);
  EXPECT_EQ(kStateHeaderBytes, 328u);
  EXPECT_EQ(f.substr(0, 4), "AFS1");
  EXPECT_EQ(static_cast<unsigned char>(f[4]), 1);  // version, little-endian u16
  EXPECT_EQ(static_cast<unsigned char>(f[5]), 0);
  EXPECT_EQ(static_cast<unsigned char>(f[6]), static_cast<unsigned char>(LinkState::kConnected));
  EXPECT_EQ(static_cast<unsigned char>(f[7]), static_cast<unsigned char>(RunState::kPaused));
  EXPECT_EQ(static_cast<unsigned char>(f[8]), 3);  // n_nodes
  EXPECT_EQ(static_cast<unsigned char>(f[12]), kFlagForceWarning | kFlagExcessiveDeformation);
  double t = 0, insertion = 0, proximal = 0;
  std::memcpy(&t, f.data() + 72, 8);  // x86 is little-endian like the frame
  std::memcpy(&insertion, f.data() + 80, 8);
  std::memcpy(&proximal, f.data() + 72 + 8 * 12, 8);
  EXPECT_EQ(t, s.t);
  EXPECT_EQ(insertion, s.report.insertion);
  EXPECT_EQ(proximal, s.report.f_proximal);
  float x1 = 0, fc0 = 0;
  std::memcpy(&x1, f.data() + 328 + 12, 4);  // node 1, x
  std::memcpy(&fc0, f.data() + 328 + 36 + 0, 4);
  EXPECT_EQ(x1, s.x[1][0]);
  EXPECT_EQ(fc0, s.contact_force[0]);
  const auto& names = state_scalar_names();
  ASSERT_EQ(names.size(), static_cast<std::size_t>(kStateScalars));
  EXPECT_EQ(names[0], "t");
  EXPECT_EQ(names[12], "f_proximal");
  EXPECT_EQ(names[23], "force_threshold");
  EXPECT_EQ(names[31], "compute_max");
}

TEST(StateFrame, NodeCountIsClampedToTheSnapshotCapacity) {
  Snapshot s = sample_snapshot(0);
  s.n_nodes = kMaxSnapshotNodes + 500;
  EXPECT_EQ(encode_state(s).size(), kStateHeaderBytes + 16u * kMaxSnapshotNodes);
  s.n_nodes = -4;
  EXPECT_EQ(encode_state(s).size(), kStateHeaderBytes);
}

TEST(StateFrame, DecoderRejectsDamagedFrames) {
  const std::string good = encode_state(sample_snapshot(10));
  EXPECT_FALSE(decode_state(good.substr(0, good.size() - 1)));
  EXPECT_FALSE(decode_state(good.substr(0, 100)));
  EXPECT_FALSE(decode_state(good + "x"));
  std::string bad = good;
  bad[0] = 'X';
  EXPECT_FALSE(decode_state(bad));
  bad = good;
  bad[4] = 2;  // version 2
  EXPECT_FALSE(decode_state(bad));
  bad = good;
  bad[6] = 9;  // link state out of range
  EXPECT_FALSE(decode_state(bad));
  bad = good;
  bad[9] = 0x7f;  // n_nodes far beyond the capacity
  EXPECT_FALSE(decode_state(bad));
}

TEST(StateSummary, NonFiniteValuesBecomeNullInJson) {
  Snapshot s = sample_snapshot(0);
  s.report.f_proximal = std::nan("");
  s.report.insertion = INFINITY;
  const json j = json::parse(state_summary_json(s));
  EXPECT_TRUE(j["f_proximal"].is_null());
  EXPECT_TRUE(j["insertion"].is_null());
  EXPECT_EQ(j["run"], "paused");
  EXPECT_EQ(j["link"], "connected");
  EXPECT_EQ(j["contacts"], 9);
}

const std::vector<std::string> kScenarios{"aortic-arch", "straight"};

UiCommand accept(const std::string& text) {
  std::string error;
  const auto m = decode_client_message(text, kScenarios, error);
  EXPECT_TRUE(m.has_value()) << text << ": " << error;
  return m ? m->command : UiCommand{};
}

TEST(ClientMessage, AcceptsEveryDocumentedCommand) {
  EXPECT_EQ(accept(R"({"type":"start"})").type, UiCommand::Type::kStart);
  EXPECT_EQ(accept(R"({"type":"pause"})").type, UiCommand::Type::kPause);
  EXPECT_EQ(accept(R"({"type":"reset"})").type, UiCommand::Type::kReset);
  EXPECT_EQ(accept(R"( { "type" : "stop" } )").type, UiCommand::Type::kStop);
  const UiCommand sc = accept(R"({"type":"scenario","name":"straight"})");
  EXPECT_EQ(sc.type, UiCommand::Type::kScenario);
  EXPECT_STREQ(sc.scenario.data(), "straight");
  const UiCommand k = accept(R"({"type":"keys","push":true,"pull":false,"ccw":false,"cw":true})");
  EXPECT_EQ(k.type, UiCommand::Type::kKeys);
  EXPECT_TRUE(k.push);
  EXPECT_FALSE(k.pull);
  EXPECT_FALSE(k.rotate_ccw);
  EXPECT_TRUE(k.rotate_cw);
  const UiCommand im =
      accept(R"({"type":"imaging","generation":3,"fluoro_time_s":42.5,"fluoro_pulses":638,)"
             R"("cine_runs":2,"cine_frames":31,"cine_time_s":2.0625,"dap_proxy_mGy_cm2":4096.5,)"
             R"("air_kerma_proxy_mGy":16.25,"contrast_volume_mL":12.5,"contrast_injections":3})");
  EXPECT_EQ(im.type, UiCommand::Type::kImaging);
  EXPECT_EQ(im.generation, 3u);
  EXPECT_EQ(im.imaging.fluoro_time, 42.5);
  EXPECT_EQ(im.imaging.fluoro_pulses, 638u);
  EXPECT_EQ(im.imaging.cine_runs, 2u);
  EXPECT_EQ(im.imaging.cine_frames, 31u);
  EXPECT_EQ(im.imaging.cine_time, 2.0625);
  EXPECT_EQ(im.imaging.dap_proxy, 4096.5);
  EXPECT_EQ(im.imaging.air_kerma_proxy, 16.25);
  EXPECT_NEAR(im.imaging.contrast_volume, 12.5e-6, 1e-18);  // [m^3]
  EXPECT_EQ(im.imaging.contrast_injections, 3u);
  std::string error;
  const auto ping = decode_client_message(R"({"type":"ping"})", kScenarios, error);
  ASSERT_TRUE(ping);
  EXPECT_EQ(ping->kind, ClientMessage::Kind::kPing);
}

TEST(ClientMessage, RefusesMalformedMessagesWithAReason) {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"", "not valid JSON"},
      {"start", "not valid JSON"},
      {R"({"type":"start")", "not valid JSON"},
      {R"(["start"])", "JSON object"},
      {R"("start")", "JSON object"},
      {R"({})", "\"type\""},
      {R"({"type":7})", "\"type\""},
      {R"({"type":"launch"})", "unknown message type"},
      {R"({"type":"start","force":1})", "unexpected field \"force\""},
      {R"({"type":"scenario"})", "string field \"name\""},
      {R"({"type":"scenario","name":3})", "string field \"name\""},
      {R"({"type":"scenario","name":"../../etc/passwd"})", "unknown scenario"},
      {R"({"type":"scenario","name":")" + std::string(200, 'a') + "\"}", "longer than 127"},
      {R"({"type":"keys","push":true,"pull":false,"ccw":false})", "boolean field \"cw\""},
      {R"({"type":"keys","push":1,"pull":false,"ccw":false,"cw":false})", "boolean field \"push\""},
      {R"({"type":"keys","push":"true","pull":false,"ccw":false,"cw":false})", "\"push\""},
      {R"({"type":"keys","push":true,"pull":false,"ccw":false,"cw":false,"x":1})", "unexpected"},
      {std::string(300, '[') + std::string(300, ']'), "JSON object"},
      {R"({"type":")" + std::string(40, 'z') + "\"}", "unknown message type"},
      {std::string(kMaxClientMessageBytes + 1, ' '), "exceeds the limit"},
  };
  // the imaging report: every field, each of its type and in its range
  const std::string ok_fields =
      R"("fluoro_time_s":1,"fluoro_pulses":15,"cine_runs":0,"cine_frames":0,"cine_time_s":0,)"
      R"("dap_proxy_mGy_cm2":2.5,"air_kerma_proxy_mGy":0.25,"contrast_volume_mL":0,)"
      R"("contrast_injections":0)";
  auto imaging = [&](const std::string& head, const std::string& replace_from = "",
                     const std::string& replace_to = "") {
    std::string f = ok_fields;
    if (!replace_from.empty()) f.replace(f.find(replace_from), replace_from.size(), replace_to);
    return R"({"type":"imaging",)" + head + f + "}";
  };
  std::string error;
  ASSERT_TRUE(decode_client_message(imaging(R"("generation":1,)"), kScenarios, error)) << error;
  const std::vector<std::pair<std::string, std::string>> imaging_cases{
      {imaging(""), "integer field \"generation\""},
      {imaging(R"("generation":-1,)"), "integer field \"generation\""},
      {imaging(R"("generation":1.5,)"), "integer field \"generation\""},
      {imaging(R"("generation":1,"extra":0,)"), "unexpected field \"extra\""},
      // the client's strings are quoted on one line
      {imaging(R"("generation":1,"a\nb":0,)"), "unexpected field \"a?b\""},
      {R"({"type":"one\nline"})", "unknown message type \"one?line\""},
      {imaging(R"("generation":1,)", R"("fluoro_pulses":15,)", ""), "field \"fluoro_pulses\""},
      {imaging(R"("generation":1,)", R"("fluoro_pulses":15)", R"("fluoro_pulses":1.5)"),
       "integer field \"fluoro_pulses\""},
      {imaging(R"("generation":1,)", R"("fluoro_pulses":15)", R"("fluoro_pulses":-2)"),
       "\"fluoro_pulses\" must be in [0, 1e+09]"},
      {imaging(R"("generation":1,)", R"("fluoro_pulses":15)",
               R"("fluoro_pulses":99999999999999999999999)"),
       "\"fluoro_pulses\""},
      {imaging(R"("generation":1,)", R"("fluoro_time_s":1)", R"("fluoro_time_s":"1")"),
       "number field \"fluoro_time_s\""},
      {imaging(R"("generation":1,)", R"("fluoro_time_s":1)", R"("fluoro_time_s":-0.5)"),
       "\"fluoro_time_s\" must be in [0, 1e+06]"},
      {imaging(R"("generation":1,)", R"("fluoro_time_s":1)", R"("fluoro_time_s":1e400)"),
       "not valid JSON"},
      {imaging(R"("generation":1,)", R"("contrast_volume_mL":0)", R"("contrast_volume_mL":1e7)"),
       "\"contrast_volume_mL\" must be in [0, 1e+06]"},
      {imaging(R"("generation":1,)", R"("dap_proxy_mGy_cm2":2.5)", R"("dap_proxy_mGy_cm2":null)"),
       "number field \"dap_proxy_mGy_cm2\""},
  };
  for (const auto& [text, reason] : imaging_cases) {
    error.clear();
    EXPECT_FALSE(decode_client_message(text, kScenarios, error)) << text;
    EXPECT_NE(error.find(reason), std::string::npos) << text << " -> " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;  // one line
  }
  for (const auto& [text, reason] : cases) {
    error.clear();
    EXPECT_FALSE(decode_client_message(text, kScenarios, error)) << text;
    EXPECT_NE(error.find(reason), std::string::npos) << text << " -> " << error;
  }
}

TEST(ErrorMessage, EscapesInvalidUtf8) {
  const json j = json::parse(encode_error("bad \xff byte", 3));
  EXPECT_EQ(j["type"], "error");
  EXPECT_EQ(j["count"], 3);
}

TEST(MetricsMessage, JsonAndCsvCarryTheSameValues) {
  SessionMetrics m;
  m.procedure_time = 61.5;
  m.tip_path_length = 0.412;
  m.max_proximal_force = 0.73;
  m.mean_proximal_force = 0.21;
  m.time_above_threshold = 1.25;
  m.wall_contacts = 14;
  m.excessive_deformation_events = 2;
  const json j = json::parse(metrics_json(m, "aortic-arch"));
  EXPECT_EQ(j["scenario"], "aortic-arch");
  EXPECT_EQ(j["procedure_time_s"], 61.5);
  EXPECT_EQ(j["tip_path_length_m"], 0.412);
  EXPECT_EQ(j["max_proximal_force_N"], 0.73);
  EXPECT_EQ(j["mean_proximal_force_N"], 0.21);
  EXPECT_EQ(j["time_above_threshold_s"], 1.25);
  EXPECT_EQ(j["wall_contacts"], 14);
  EXPECT_EQ(j["excessive_deformation_events"], 2);
  // the task's fields (task.hpp): a completed task, one milestone not reached, one spot
  m.task.state = TaskState::kSucceeded;
  m.task.time_to_target = 12.5;
  m.task.completed_at = 13.5;
  m.task.wall_force_limit = 0.5;
  m.task.exceedances = 3;
  m.task.exceedance_time = 0.25;
  m.task.peak_wall_force = 0.875;
  m.task.buckling_events = 1;
  m.task.insertion_path_length = 0.625;
  m.task.total_rotation = 1.5;
  m.task.n_milestones = 2;
  m.task.milestones[0] = {0, 0.001, {'a', '\0'}};
  m.task.milestones[1] = {1, kTaskNaN, {'b', '\0'}};
  m.task.n_spots = 1;
  m.task.spots[0] = {1.0, 0.25, 0.875, {0.01, 0.02, 0.03}, 1, 0.015};
  // the page's imaging totals as the session holds them (contrast in m^3, written in mL)
  m.imaging.fluoro_time = 42.5;
  m.imaging.fluoro_pulses = 638;
  m.imaging.cine_runs = 2;
  m.imaging.cine_frames = 31;
  m.imaging.cine_time = 2.0625;
  m.imaging.dap_proxy = 4096.5;
  m.imaging.air_kerma_proxy = 16.25;
  m.imaging.contrast_volume = 12.5e-6;
  m.imaging.contrast_injections = 3;
  EXPECT_EQ(metrics_csv(m, "say \"hi\""),
            "scenario,procedure_time_s,tip_path_length_m,max_proximal_force_N,"
            "mean_proximal_force_N,time_above_threshold_s,wall_contacts,"
            "excessive_deformation_events,task_state,time_to_target_s,task_completed_s,"
            "wall_force_limit_N,wall_force_exceedances,wall_force_exceedance_time_s,"
            "peak_wall_force_N,buckling_events,prolapse_events,hand_path_length_m,"
            "total_rotation_rad,fluoro_time_s,fluoro_pulses,cine_runs,cine_frames,cine_time_s,"
            "dap_proxy_mGy_cm2,air_kerma_proxy_mGy,contrast_volume_mL,contrast_injections,"
            "milestones\n"
            "\"say \"\"hi\"\"\",61.5,0.412,0.73,0.21,1.25,14,2,\"succeeded\",12.5,13.5,0.5,3,0.25,"
            "0.875,1,0,0.625,1.5,42.5,638,2,31,2.0625,4096.5,16.25,12.5,3,\"a=0.001;b=\"\n");
  const json jt = json::parse(metrics_json(m, "x"));
  EXPECT_EQ(jt["task_state"], "succeeded");
  EXPECT_EQ(jt["milestones"][0]["branch"], "a");
  EXPECT_EQ(jt["milestones"][0]["time_s"], 0.001);
  EXPECT_TRUE(jt["milestones"][1]["time_s"].is_null());
  ASSERT_EQ(jt["exceedance_spots"].size(), 1u);
  EXPECT_EQ(jt["exceedance_spots"][0]["position_m"], json::array({0.01, 0.02, 0.03}));
  EXPECT_EQ(jt["exceedance_spots"][0]["peak_N"], 0.875);
  EXPECT_EQ(jt["exceedance_spots"][0]["branch_index"], 1);
  EXPECT_EQ(jt["fluoro_pulses"], 638);
  EXPECT_EQ(jt["dap_proxy_mGy_cm2"], 4096.5);
  EXPECT_NEAR(jt["contrast_volume_mL"].get<double>(), 12.5, 1e-12);
  EXPECT_EQ(jt["contrast_injections"], 3);
  EXPECT_TRUE(jt["tip_events"].empty());
  const json msg = json::parse(encode_metrics(m, RunState::kStopped));
  EXPECT_EQ(msg["type"], "metrics");
  EXPECT_EQ(msg["run"], "stopped");
  EXPECT_EQ(msg["metrics"]["wall_contacts"], 14);
}

TEST(SceneMessage, CarriesBranchesAndOnlyValidTriangles) {
  SceneInfo s;
  s.generation = 4;
  s.scenario_name = "aortic-arch";
  s.instrument_radius = 0.45e-3;
  Branch b;
  b.name = "descending-aorta";
  b.points = {Vec3(0, 0, 0), Vec3(0, 0, 0.1), Vec3(0.0000004, 0, 0.2)};
  b.radius = {0.012, 0.011, 0.010};
  b.wall_thickness = {4e-4, 4e-4, 4e-4};
  b.parent_index = -1;
  b.flow_rate = 5.8e-5;
  b.flow_direction = -1;
  s.centerline.branches.push_back(b);
  s.surface_vertices = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  s.surface_triangles = {0, 1, 2, 0, 1, 9};  // the second one points past the vertices
  const json j = json::parse(encode_scene(s));
  EXPECT_EQ(j["type"], "scene");
  EXPECT_EQ(j["generation"], 4);
  ASSERT_EQ(j["branches"].size(), 1u);
  EXPECT_EQ(j["branches"][0]["name"], "descending-aorta");
  EXPECT_EQ(j["branches"][0]["points"].size(), 9u);
  EXPECT_EQ(j["branches"][0]["points"][6], 0.0);  // 0.4 um rounds to 0 at the 1 um grid
  EXPECT_NEAR(j["branches"][0]["length"].get<double>(), 0.2, 1e-9);
  // the flow the page's contrast bolus follows, as the tree has it (not rounded)
  EXPECT_EQ(j["branches"][0]["flow_rate"].get<double>(), 5.8e-5);
  EXPECT_EQ(j["branches"][0]["flow_direction"], -1);
  EXPECT_EQ(j["surface"]["triangles"].size(), 3u);
  EXPECT_EQ(j["instrument_radius"], 0.45e-3);
  EXPECT_TRUE(j["task"].is_null());
  // with a task: its spec and the path of branch indices from the root
  Branch c = b;
  c.name = "side";
  c.parent_index = 0;
  c.parent_arc_length = 0.1;
  s.centerline.branches.push_back(c);
  TaskSpec t;
  t.name = "Reach side";
  t.target_branch = "side";
  t.target_branch_index = 1;
  t.target_depth = 0.02;
  s.task = t;
  const json jt = json::parse(encode_scene(s));
  EXPECT_EQ(jt["task"]["name"], "Reach side");
  EXPECT_EQ(jt["task"]["target_branch_index"], 1);
  EXPECT_EQ(jt["task"]["target_depth"], 0.02);
  EXPECT_EQ(jt["task"]["hold_time"], 1.0);
  EXPECT_EQ(jt["task"]["path"], json::array({0, 1}));
}

TEST(HelloMessage, ListsScenariosAndTheStateFields) {
  const json j = json::parse(encode_hello(kScenarios, 50.0));
  EXPECT_EQ(j["type"], "hello");
  EXPECT_EQ(j["version"], kProtocolVersion);
  EXPECT_EQ(j["scenarios"], json(kScenarios));
  EXPECT_EQ(j["state_scalars"].size(), static_cast<std::size_t>(kStateScalars));
}

}  // namespace
}  // namespace af::web
