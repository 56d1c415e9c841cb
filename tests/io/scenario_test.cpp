#include "angioforce/io/scenario.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <set>

#include "angioforce/sim/simulate.hpp"
#include "io_test_util.hpp"

namespace af {
namespace {

using nlohmann::json;
using test::error_of;
using test::TempDir;
using test::write_file;

constexpr const char* kBuiltins[] = {"aortic-arch",
                                     "arch-descending-aorta",
                                     "arch-left-common-carotid",
                                     "arch-left-subclavian",
                                     "bend",
                                     "stenosis",
                                     "straight",
                                     "straight-flow"};

TEST(BuiltinScenarios, AreListedSortedWithDescriptions) {
  const auto list = builtin_scenarios();
  ASSERT_EQ(list.size(), std::size(kBuiltins));
  for (std::size_t i = 0; i < list.size(); ++i) {
    EXPECT_EQ(list[i].first, kBuiltins[i]);
    EXPECT_GT(list[i].second.size(), 20u) << list[i].first;
    EXPECT_EQ(list[i].second.find('\n'), std::string::npos) << list[i].first;
  }
}

TEST(BuiltinScenarios, AllLoadAndBuildAModel) {
  for (const char* name : kBuiltins) {
    SCOPED_TRACE(name);
    const Scenario sc = load_scenario(name);
    EXPECT_EQ(sc.name, name);
    EXPECT_EQ(sc.source, "built-in");
    ASSERT_TRUE(sc.spec.lumen);
    ASSERT_TRUE(sc.trajectory.has_value());
    EXPECT_GT(sc.trajectory->duration(), 0.0);
    const Model m = build_model(sc.spec);
    EXPECT_EQ(m.n_nodes, sc.spec.instrument.n_nodes);
  }
}

TEST(BuiltinScenarios, MatchTheirDocumentedSetups) {
  const Scenario bend = load_scenario("bend");
  EXPECT_EQ(bend.spec.instrument.name, "paper-catheter");
  EXPECT_DOUBLE_EQ(bend.spec.instrument.radius, 2.4e-3);
  EXPECT_EQ(bend.spec.fusion.w[0], 0.856);
  EXPECT_EQ(bend.spec.fusion.w[1], 0.144);

  const Scenario arch = load_scenario("aortic-arch");
  EXPECT_EQ(arch.spec.instrument.name, "guidewire-035");
  EXPECT_GE(arch.spec.lumen->centerline().branches.size(), 4u);

  // 1 L/min = 1e-3 / 60 m^3/s on the single branch of straight-flow
  const Scenario flow = load_scenario("straight-flow");
  ASSERT_EQ(flow.spec.lumen->centerline().branches.size(), 1u);
  EXPECT_NEAR(flow.spec.lumen->centerline().branches[0].flow_rate, 1.0e-3 / 60.0, 1e-18);

  // straight: the instrument enters on the tube's axis
  const Scenario straight = load_scenario("straight");
  const LumenSample s = straight.spec.lumen->query(straight.spec.access.point +
                                                   0.05 * straight.spec.access.direction);
  EXPECT_NEAR(s.clearance, s.radius, 1e-12);
}

TEST(Scenario, MissingKeysTakeTheStructDefaults) {
  TempDir dir;
  const std::string path = write_file(dir.file("min.json"), R"({"vessel": {"type": "straight"}})");
  const Scenario sc = load_scenario(path);
  const ForceParams f;
  const ModelSpec spec;
  const InstrumentParams in;
  EXPECT_EQ(sc.name, "min");
  EXPECT_EQ(sc.spec.forces.collision.wall_modulus, f.collision.wall_modulus);
  EXPECT_EQ(sc.spec.forces.collision.max_deformation, f.collision.max_deformation);
  EXPECT_EQ(sc.spec.forces.friction.mu, f.friction.mu);
  EXPECT_EQ(sc.spec.forces.blood.viscosity, f.blood.viscosity);
  EXPECT_EQ(sc.spec.forces.viscous.stokes_k, f.viscous.stokes_k);
  EXPECT_EQ(sc.spec.dt, spec.dt);
  EXPECT_EQ(sc.spec.mass_damping, spec.mass_damping);
  EXPECT_EQ(sc.spec.instrument.radius, in.radius);
  EXPECT_EQ(sc.spec.fusion.w, FusionWeights{}.w);
  EXPECT_FALSE(sc.trajectory.has_value());
  // the resolved JSON spells the defaults out
  EXPECT_EQ(sc.json["forces"]["friction"]["mu"], 0.1);
  EXPECT_EQ(sc.json["sim"]["dt_s"], 1e-3);
  EXPECT_EQ(sc.json["vessel"]["radius_m"], 4e-3);
}

TEST(Scenario, ResolvedJsonLoadsToTheSameSpec) {
  TempDir dir;
  const Scenario a = load_scenario("bend", {"forces.friction.mu=0.25", "instrument.n_nodes=50"});
  const std::string path = write_file(dir.file("resolved.json"), a.json.dump(2));
  const Scenario b = load_scenario(path);
  EXPECT_EQ(b.spec.forces.friction.mu, 0.25);
  EXPECT_EQ(b.spec.instrument.n_nodes, 50);
  EXPECT_EQ(b.spec.instrument.radius, a.spec.instrument.radius);
  EXPECT_EQ(b.trajectory->insertion, a.trajectory->insertion);
  EXPECT_EQ(b.json, a.json);
}

TEST(Scenario, SectionedInstrumentsLoadAndRoundTrip) {
  // a shaped preset on an old scenario: its sections are written out and load back the same
  TempDir dir;
  const Scenario a = load_scenario("aortic-arch", {"instrument.preset=guidewire-035-angled"});
  ASSERT_EQ(a.spec.instrument.sections.size(), 2u);
  EXPECT_EQ(a.spec.instrument.sections[0].shape, RestShape::kAngled);
  EXPECT_DOUBLE_EQ(a.spec.instrument.length, 0.9);  // the scenario's length, the preset's tip
  EXPECT_DOUBLE_EQ(a.spec.instrument.fine_spacing, 1e-3);
  const Scenario b = load_scenario(write_file(dir.file("arch.json"), a.json.dump(2)));
  EXPECT_EQ(b.json, a.json);
  EXPECT_EQ(b.spec.instrument.sections[0].angle, a.spec.instrument.sections[0].angle);
  // sections given in the file, with a curvature profile
  const Scenario c = load_scenario(
      "bend", {"instrument={\"sections\": [{\"length_m\": 0.02, \"shape\": \"profile\", "
               "\"profile\": [[0, 10], [0.01, 0]]}, {\"young_modulus_pa\": 1e9}]}"});
  ASSERT_EQ(c.spec.instrument.sections.size(), 2u);
  EXPECT_DOUBLE_EQ(c.spec.instrument.rest_kappa(0.005), 5.0);
  EXPECT_NO_THROW(build_model(c.spec));
}

TEST(Scenario, BadSectionsNameTheKey) {
  auto err = [](std::string o) { return error_of([&] { load_scenario("bend", {o}); }); };
  EXPECT_EQ(err("instrument={\"sections\": [{\"shape\": \"hook\"}]}"),
            "bend.json: instrument.sections[0].shape = \"hook\" is not one of straight, angled, j, "
            "profile");
  EXPECT_EQ(err("instrument={\"sections\": [{\"length_m\": -1}]}"),
            "bend.json: instrument.sections[0].length_m = -1 must be > 0");
  EXPECT_EQ(
      err("instrument={\"sections\": [{\"shape\": \"profile\", \"profile\": [[0, 1], [0, 2]]}]}"),
      "bend.json: instrument.sections[0].profile[1][0] = 0 must be > the previous s");
  EXPECT_EQ(err("instrument={\"preset\": \"guidewire-035-j\", \"radius_m\": 0.001}"),
            "bend.json: instrument.radius_m cannot be set on a sectioned instrument; set it on "
            "instrument.sections[i]");
}

TEST(Scenario, SetOverridesReachTheModelSpec) {
  const Scenario sc = load_scenario(
      "bend", {"forces.friction.mu=0.25", "sim.dt_s=5e-4", "instrument.preset=paper-guidewire",
               "instrument.n_nodes=64", "forces.collision.wall_modulus_pa=7500",
               "fusion={\"variances_n2\": {\"collision\": 0.144, \"friction\": 0.856}}",
               "vessel.flow_rate_l_per_min=2", "sim.apply_flow_forces=false",
               "trajectory={\"points\": [[0, 0, 0], [1, 0.01, 0.5]]}"});
  EXPECT_EQ(sc.spec.forces.friction.mu, 0.25);
  EXPECT_EQ(sc.spec.dt, 5e-4);
  EXPECT_EQ(sc.spec.instrument.name, "paper-guidewire");
  EXPECT_DOUBLE_EQ(sc.spec.instrument.radius, 1e-3);
  EXPECT_EQ(sc.spec.instrument.n_nodes, 64);
  EXPECT_EQ(sc.spec.forces.collision.wall_modulus, 7500.0);
  EXPECT_FALSE(sc.spec.apply_flow_forces);
  // variances in the ratio 0.144 : 0.856 give weights 0.856 : 0.144 (eq. 16)
  EXPECT_NEAR(sc.spec.fusion.w[0], 0.856, 1e-12);
  EXPECT_NEAR(sc.spec.fusion.w[1], 0.144, 1e-12);
  EXPECT_NEAR(sc.spec.lumen->centerline().branches[0].flow_rate, 2.0e-3 / 60.0, 1e-18);
  ASSERT_TRUE(sc.trajectory);
  EXPECT_EQ(sc.trajectory->t, (std::vector<double>{0.0, 1.0}));
  EXPECT_EQ(sc.trajectory->rotation.back(), 0.5);
}

TEST(Scenario, OutOfRangeValuesNameKeyValueAndRule) {
  auto err = [](std::vector<std::string> o) { return error_of([&] { load_scenario("bend", o); }); };
  EXPECT_EQ(err({"instrument.radius_m=-0.001"}),
            "bend.json: instrument.radius_m = -0.001 must be > 0");
  EXPECT_EQ(err({"forces.friction.mu=-1"}), "bend.json: forces.friction.mu = -1 must be >= 0");
  EXPECT_EQ(err({"instrument.poisson_ratio=0.5"}),
            "bend.json: instrument.poisson_ratio = 0.5 must be in (-1, 0.5)");
  EXPECT_EQ(err({"instrument.n_nodes=2.5"}),
            "bend.json: instrument.n_nodes = 2.5 must be an integer");
  EXPECT_EQ(err({"instrument.n_nodes=2"}),
            "bend.json: instrument.n_nodes = 2 must be in [3, 100000]");
  EXPECT_EQ(err({"vessel.radius_m=0.05"}),
            "bend.json: vessel.radius_m = 0.05 must be in (0, 0.03)");
  EXPECT_EQ(err({"sim.dt_s=0"}), "bend.json: sim.dt_s = 0 must be in [0.000001, 0.01]");
  EXPECT_EQ(
      err({"instrument.preset=wire"}).rfind("bend.json: instrument.preset = \"wire\": unknown", 0),
      0u);
  EXPECT_EQ(err({"sim.apply_flow_forces=1"}),
            "bend.json: sim.apply_flow_forces = 1 must be true or false");
  EXPECT_EQ(err({"fusion.weights.collision=0.5"}),
            "bend.json: fusion: used weights sum to 0.644, must sum to 1 (eq. 13) within 1e-9");
}

TEST(Scenario, AbsurdMagnitudesGetARangeNamingKeyValueAndRule) {
  auto err = [](std::vector<std::string> o) { return error_of([&] { load_scenario("bend", o); }); };
  EXPECT_EQ(err({"instrument.length_m=1e300"}),
            "bend.json: instrument.length_m = 1e+300 must be in (0, 10]");
  EXPECT_EQ(err({"sim.dt_s=1e-9"}), "bend.json: sim.dt_s = 1e-09 must be in [0.000001, 0.01]");
  EXPECT_EQ(err({"sim.dt_s=0.05"}), "bend.json: sim.dt_s = 0.05 must be in [0.000001, 0.01]");
  EXPECT_EQ(err({"trajectory.speed_m_s=1e300"}),
            "bend.json: trajectory.speed_m_s = 1e+300 must be in [-1, 1]");
  EXPECT_EQ(err({"trajectory.duration_s=1e300"}),
            "bend.json: trajectory.duration_s = 1e+300 must be in (0, 3600]");
  EXPECT_EQ(err({"trajectory={\"points\": [[0, 0, 0], [1, 1e308, 0]]}"}),
            "bend.json: trajectory.points[1]: insertion = 1e+308 m must be in [-10, 10]");
  EXPECT_EQ(err({"trajectory={\"points\": [[0, 0, 0], [1e9, 0, 0]]}"}),
            "bend.json: trajectory.points[1]: t = 1000000000 s must be in [0, 3600]");
  EXPECT_EQ(err({"trajectory={\"points\": [[0, 0, 0], [1, 0, -1e7]]}"}),
            "bend.json: trajectory.points[1]: rotation = -10000000 rad must be in "
            "[-6283.185307179586, 6283.185307179586]");
  EXPECT_EQ(err({"trajectory.start_insertion_m=-1e308"}),
            "bend.json: trajectory.start_insertion_m = -1e+308 must be in [-10, 10]");
  // in range for the key, but the 0.2 m catheter cannot go 0.5 m deep
  EXPECT_EQ(err({"trajectory.speed_m_s=0.1", "trajectory.duration_s=5"}),
            "bend.json: trajectory: insertion = 0.5 m at t = 5 s must be within "
            "+-instrument.length_m = 0.2 m");
  // the limits themselves are accepted
  EXPECT_NO_THROW(load_scenario("bend", {"sim.dt_s=1e-6", "trajectory.duration_s=0.001"}));
  EXPECT_NO_THROW(load_scenario("bend", {"sim.dt_s=0.01"}));
  EXPECT_NO_THROW(load_scenario("bend", {"trajectory.speed_m_s=-1", "trajectory.duration_s=0.2"}));
  EXPECT_NO_THROW(load_scenario(
      "aortic-arch",
      {"instrument.length_m=10", "trajectory.duration_s=3600", "trajectory.speed_m_s=0.001"}));
}

TEST(Scenario, TrajectoryCsvMagnitudesAreCheckedWithTheLine) {
  TempDir dir;
  const std::string path =
      write_file(dir.file("t.csv"), "t,insertion,rotation\n0,0,0\n1,1e308,0\n");
  EXPECT_EQ(error_of([&] { load_trajectory_csv(path); }),
            path + ":3: insertion = 1e+308 m must be in [-10, 10]");
  write_file(path, "t,insertion,rotation\n0,0,0\n1e300,0.1,0\n");
  EXPECT_EQ(error_of([&] { load_trajectory_csv(path); }),
            path + ":3: t = 1e+300 s must be in [0, 3600]");
  write_file(path, "t,insertion,rotation\n0,0,0\n1,0.5,0\n");
  EXPECT_EQ(error_of([&] {
              load_scenario("bend", {"trajectory={}", "trajectory.file=\"" + path + "\""});
            }),
            "bend.json: trajectory: insertion = 0.5 m at t = 1 s must be within "
            "+-instrument.length_m = 0.2 m");
}

TEST(Simulate, StepCountIsCappedBeforeAllocating) {
  // 3600 s at 1 us would be 3.6e9 reports (about 600 GB): refused with the numbers, at once
  const Scenario sc = load_scenario(
      "bend", {"sim.dt_s=1e-6", "trajectory.duration_s=3600", "trajectory.speed_m_s=1e-5"});
  const Model m = build_model(sc.spec);
  const std::string msg = error_of([&] { simulate(m, *sc.trajectory); });
  EXPECT_EQ(msg,
            "simulate: a trajectory of 3600 s with sim.dt_s = 1e-06 s is 3.6e+09 steps, more than "
            "the limit of 5000000 steps; shorten the trajectory or raise sim.dt_s");
  EXPECT_EQ(simulate_step_count(2.5e6, 0.5), kMaxSimulateSteps);
  EXPECT_THROW(simulate_step_count(2.5e6 + 1.0, 0.5), std::invalid_argument);
  EXPECT_THROW(simulate_step_count(1.0, 0.0), std::invalid_argument);
}

// every numeric bound that docs/scenario.schema.json states outside the vessel section is what
// the reader enforces: a value just past it is refused with a message naming the key
void collect_properties(const json& schema, const json& node, std::vector<const json*>& out);
void collect_bounded(const json& schema, const json& node, const json& value,
                     const std::string& path, std::vector<std::pair<std::string, json>>& out);

TEST(ScenarioSchema, BoundsAgreeWithTheReader) {
  const json schema = json::parse(test::read_file(AF_SOURCE_DIR "/docs/scenario.schema.json"));
  int checked = 0;
  for (const char* name : {"bend", "aortic-arch"}) {
    const json resolved = load_scenario(name).json;
    std::vector<std::pair<std::string, json>> bounded;
    for (const char* section : {"instrument", "forces", "fusion", "sim", "trajectory"}) {
      if (!resolved.contains(section)) continue;
      collect_bounded(schema, schema["properties"][section], resolved[section], section, bounded);
    }
    for (const auto& [key, s] : bounded) {
      std::vector<double> outside;
      if (s.contains("minimum"))
        outside.push_back(std::nextafter(s["minimum"].get<double>(), -1e300));
      if (s.contains("exclusiveMinimum")) outside.push_back(s["exclusiveMinimum"].get<double>());
      if (s.contains("maximum"))
        outside.push_back(std::nextafter(s["maximum"].get<double>(), 1e300));
      if (s.contains("exclusiveMaximum")) outside.push_back(s["exclusiveMaximum"].get<double>());
      for (double v : outside) {
        const std::string set = key + "=" + json(v).dump();
        SCOPED_TRACE(std::string(name) + " --set " + set);
        const std::string msg = error_of([&] { load_scenario(name, {set}); });
        EXPECT_NE(msg.find(key), std::string::npos) << msg;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 30);
}

// the model's own ranges (angioforce/sim/model.hpp) are the schema's, the reader's and
// validate(ModelSpec)'s: each bound is stated by the schema, refused by the reader just past it
// and by validate on a spec built in code
TEST(ScenarioSchema, ModelRangesAreOneDefinition) {
  const json schema = json::parse(test::read_file(AF_SOURCE_DIR "/docs/scenario.schema.json"));
  const json& dt = schema.at(json::json_pointer("/$defs/sim/properties/dt_s"));
  EXPECT_EQ(dt.at("minimum").get<double>(), kDtRange.lo);
  EXPECT_EQ(dt.at("maximum").get<double>(), kDtRange.hi);
  EXPECT_FALSE(kDtRange.lo_open || kDtRange.hi_open);
  const json& sv = schema.at(
      json::json_pointer("/$defs/forces/properties/friction/properties/stick_velocity_m_s"));
  EXPECT_EQ(sv.at("exclusiveMinimum").get<double>(), kStickVelocityRange.lo);
  EXPECT_TRUE(kStickVelocityRange.lo_open);
  EXPECT_FALSE(sv.contains("minimum"));

  // the reader refuses the bound itself, by the same rule
  EXPECT_EQ(error_of([] { load_scenario("bend", {"forces.friction.stick_velocity_m_s=0"}); }),
            "bend.json: forces.friction.stick_velocity_m_s = 0 must be > 0");
  EXPECT_NO_THROW(load_scenario("bend", {"sim.dt_s=1e-6"}));
  EXPECT_NO_THROW(load_scenario("bend", {"sim.dt_s=0.01"}));

  // validate(ModelSpec) on the same bounds, without the reader
  ModelSpec spec = load_scenario("bend").spec;
  EXPECT_NO_THROW(validate(spec));
  for (double bad : {std::nextafter(kDtRange.lo, 0.0), std::nextafter(kDtRange.hi, 1.0)}) {
    ModelSpec s = spec;
    s.dt = bad;
    EXPECT_THROW(validate(s), std::invalid_argument) << bad;
    EXPECT_THROW((void)build_model(s), std::invalid_argument) << bad;
  }
  ModelSpec s = spec;
  s.forces.friction.stick_velocity = 0.0;
  EXPECT_THROW(validate(s), std::invalid_argument);
  s.dt = 1e-6;
  s.forces.friction.stick_velocity = 1e-4;
  EXPECT_NO_THROW((void)build_model(s));
}

void collect_bounded(const json& schema, const json& node, const json& value,
                     const std::string& path, std::vector<std::pair<std::string, json>>& out) {
  if (value.is_number()) {
    if (node.contains("minimum") || node.contains("maximum") || node.contains("exclusiveMinimum") ||
        node.contains("exclusiveMaximum"))
      out.emplace_back(path, node);
    return;
  }
  if (!value.is_object()) return;
  std::vector<const json*> props;
  collect_properties(schema, node, props);
  for (const auto& [key, v] : value.items()) {
    for (const json* p : props) {
      if (p->contains(key)) collect_bounded(schema, (*p)[key], v, path + "." + key, out);
    }
  }
}

TEST(Scenario, NonFiniteValuesAreErrors) {
  EXPECT_EQ(error_of([] { load_scenario("bend", {"forces.friction.mu=NaN"}); }),
            "bend.json: forces.friction.mu = \"NaN\" is not a finite number");
  EXPECT_EQ(error_of([] { load_scenario("bend", {"sim.dt_s=-inf"}); }),
            "bend.json: sim.dt_s = \"-inf\" is not a finite number");
  TempDir dir;
  const std::string path =
      write_file(dir.file("huge.json"),
                 "{\n  \"vessel\": {\"type\": \"straight\",\n    \"radius_m\": 1e999}\n}\n");
  EXPECT_EQ(error_of([&] { load_scenario(path); }),
            path + ":3:17: number 1e999 is out of range (not a finite double)");
}

TEST(Scenario, UnknownKeysNameTheDottedPath) {
  EXPECT_EQ(error_of([] { load_scenario("bend", {"forces.friction.muu=0.3"}); }),
            "bend.json: unknown key forces.friction.muu (from --set forces.friction.muu=0.3); "
            "known keys here: mu, stick_velocity_m_s");
  EXPECT_EQ(error_of([] {
              load_scenario("bend", {"vesel.radius_m=1"});
            }).rfind("bend.json: unknown key vesel (from --set vesel.radius_m=1); known keys", 0),
            0u);
  TempDir dir;
  const std::string path =
      write_file(dir.file("typo.json"), R"({"vessel": {"type": "straight", "radius_mm": 4}})");
  EXPECT_EQ(error_of([&] { load_scenario(path); }),
            path +
                ": unknown key vessel.radius_mm; known keys here: access, flow_rate_l_per_min, "
                "flow_rate_m3_s, length_m, radius_m, type, wall_thickness_m");
}

TEST(Scenario, MalformedJsonNamesLineAndColumn) {
  TempDir dir;
  const std::string path = write_file(dir.file("bad.json"),
                                      "{\n  \"vessel\": {\"type\": \"straight\"},\n"
                                      "  \"sim\": {\"dt_s\": 0.001,}\n}\n");
  EXPECT_EQ(error_of([&] { load_scenario(path); }),
            path +
                ":3:25: syntax error while parsing object key - unexpected '}'; expected "
                "string literal");
}

TEST(Scenario, MissingFileAndUnknownBuiltinAreClear) {
  EXPECT_EQ(error_of([] { load_scenario("/nonexistent/s.json"); }),
            "/nonexistent/s.json: cannot open: No such file or directory");
  EXPECT_EQ(error_of([] { load_scenario("bendd"); }),
            "unknown scenario 'bendd' (built-in: aortic-arch, arch-descending-aorta, "
            "arch-left-common-carotid, arch-left-subclavian, bend, stenosis, straight, "
            "straight-flow; a scenario file needs a '/' in its path or the .json suffix)");
}

TEST(Scenario, BadOverridesAreClear) {
  EXPECT_EQ(error_of([] { load_scenario("bend", {"forces.friction.mu"}); }),
            "--set forces.friction.mu: expected key.path=value");
  EXPECT_EQ(error_of([] { load_scenario("bend", {"forces..mu=1"}); }),
            "--set forces..mu=1: empty key in the path forces..mu");
  EXPECT_EQ(error_of([] { load_scenario("bend", {"vessel.radius_m.x=1"}); }),
            "bend.json: --set vessel.radius_m.x=1: vessel.radius_m = 0.004 is not an object");
}

TEST(Scenario, RelativePathsResolveAgainstTheScenarioDirectory) {
  TempDir dir;
  std::filesystem::create_directories(dir.path() / "sub");
  write_file(dir.file("sub/push.csv"), "t,insertion,rotation\n0,0,0\n2,0.01,0.2\n");
  write_file(dir.file("sub/w.json"), R"({"weights": {"collision": 0.75, "friction": 0.25}})");
  const std::string path = write_file(dir.file("sub/s.json"), R"({
    "vessel": {"type": "straight"},
    "fusion": {"weights_file": "w.json"},
    "trajectory": {"file": "push.csv"}})");
  const Scenario sc = load_scenario(path);
  ASSERT_TRUE(sc.trajectory);
  EXPECT_EQ(sc.trajectory->t.back(), 2.0);
  EXPECT_EQ(sc.trajectory->rotation.back(), 0.2);
  EXPECT_EQ(sc.spec.fusion.w[0], 0.75);
  EXPECT_EQ(sc.spec.fusion.source, (dir.path() / "sub" / "w.json").string());
}

TEST(Scenario, TrajectoryPointsMustIncreaseInTime) {
  EXPECT_EQ(error_of([] {
              load_scenario("bend",
                            {"trajectory={\"points\": [[0,0,0],[0.6,0.01,0],[0.5,0.02,0]]}"});
            }),
            "bend.json: trajectory.points[2]: t = 0.5 s is not after the previous 0.6 s");
  EXPECT_EQ(error_of([] { load_scenario("bend", {"trajectory.file=x.csv"}); }),
            "bend.json: trajectory: give one of {speed_m_s, duration_s[, start_insertion_m]}, "
            "{file}, {points}");
}

TEST(Scenario, ExplicitCenterlineBuildsABranchedTree) {
  TempDir dir;
  const std::string path = write_file(dir.file("y.json"), R"({
    "name": "y-branch",
    "vessel": {"type": "centerline", "branches": [
      {"name": "trunk", "points_m": [[0,0,0],[0.05,0,0],[0.1,0,0]], "radius_m": [0.005, 0.005, 0.004],
       "flow_rate_l_per_min": 1.0},
      {"name": "side", "points_m": [[0.05,0.004,0],[0.08,0.03,0]], "radius_m": 0.002,
       "wall_thickness_m": 0.0003, "parent": "trunk", "flow_direction": 1}
    ]},
    "instrument": {"preset": "guidewire-035", "n_nodes": 20, "length_m": 0.1}})");
  const Scenario sc = load_scenario(path);
  const auto& tree = sc.spec.lumen->centerline();
  ASSERT_EQ(tree.branches.size(), 2u);
  EXPECT_EQ(tree.branches[1].parent_index, 0);
  // the side branch leaves the trunk where its first point is nearest: arc length 0.05 m
  EXPECT_NEAR(tree.branches[1].parent_arc_length, 0.05, 1e-15);
  EXPECT_EQ(tree.branches[1].radius, (std::vector<double>{0.002, 0.002}));
  EXPECT_EQ(tree.branches[0].radius[2], 0.004);
  EXPECT_NEAR(tree.branches[0].flow_rate, 1.0e-3 / 60.0, 1e-18);
  // access defaults to the root's first point, along its first segment
  EXPECT_EQ(sc.spec.access.point, Vec3::Zero());
  EXPECT_EQ(sc.spec.access.direction, Vec3::UnitX());

  const std::string bad = write_file(dir.file("bad.json"), R"({
    "vessel": {"type": "centerline", "branches": [
      {"points_m": [[0,0,0],[0.05,0,0]], "radius_m": [0.005, -0.005]}]}})");
  EXPECT_EQ(error_of([&] { load_scenario(bad); }),
            bad + ": vessel.branches[0].radius_m[1] = -0.005 must be > 0");
}

TEST(Scenario, FlowIsGivenInOneUnitOnly) {
  EXPECT_EQ(
      error_of([] { load_scenario("straight-flow", {"vessel.flow_rate_m3_s=1e-5"}); }),
      "straight-flow.json: give vessel.flow_rate_m3_s or vessel.flow_rate_l_per_min, not both");
}

// every key that a scenario can hold is declared in docs/scenario.schema.json: walk each
// resolved built-in (every key spelled out) against the schema's properties
void collect_properties(const json& schema, const json& node, std::vector<const json*>& out) {
  if (node.contains("$ref")) {
    const std::string ref = node["$ref"];  // "#/$defs/name"
    collect_properties(schema, schema.at(json::json_pointer(ref.substr(1))), out);
  }
  if (node.contains("properties")) out.push_back(&node["properties"]);
  for (const char* k : {"allOf", "oneOf", "anyOf"}) {
    if (node.contains(k)) {
      for (const auto& sub : node[k]) collect_properties(schema, sub, out);
    }
  }
  for (const char* k : {"then", "else"}) {
    if (node.contains(k)) collect_properties(schema, node[k], out);
  }
}

void expect_declared(const json& schema, const json& node, const json& value,
                     const std::string& path) {
  if (value.is_array()) {
    if (node.contains("items") && node["items"].is_object()) {
      for (const auto& v : value) expect_declared(schema, node["items"], v, path + "[]");
    }
    return;
  }
  if (!value.is_object()) return;
  std::vector<const json*> props;
  collect_properties(schema, node, props);
  for (const auto& [key, v] : value.items()) {
    bool found = false;
    for (const json* p : props) {
      if (p->contains(key)) {
        found = true;
        expect_declared(schema, (*p)[key], v, path + "." + key);
      }
    }
    EXPECT_TRUE(found) << "key " << path << "." << key << " is not in docs/scenario.schema.json";
  }
}

TEST(ScenarioSchema, DeclaresEveryKeyTheLoaderWrites) {
  const std::string text = test::read_file(AF_SOURCE_DIR "/docs/scenario.schema.json");
  ASSERT_FALSE(text.empty());
  const json schema = json::parse(text);
  EXPECT_EQ(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
  for (const char* name : kBuiltins) {
    SCOPED_TRACE(name);
    expect_declared(schema, schema, load_scenario(name).json, "");
  }
  expect_declared(schema, schema,
                  load_scenario("bend", {"fusion={\"variances_n2\": {\"collision\": 1}}",
                                         "vessel.access={\"point_m\": [0,0,0]}"})
                      .json,
                  "");
}

TEST(ScenarioFiles, ShippedFilesStartWithTheSchemaAndLoad) {
  for (const char* name : kBuiltins) {
    SCOPED_TRACE(name);
    const std::string path = std::string(AF_SOURCE_DIR "/scenarios/") + name + ".json";
    const Scenario sc = load_scenario(path);
    EXPECT_EQ(sc.name, name);
    EXPECT_EQ(sc.json, load_scenario(name).json);
  }
}

TEST(Scenario, MeshVesselKeysGoToTheMeshModuleWithPathsFromTheScenarioDir) {
  TempDir dir;
  std::filesystem::create_symlink(AF_DATA_DIR "/vessels/carotid-bifurcation/carotids.stl",
                                  dir.path() / "carotids.stl");
  const std::string path = write_file(dir.file("carotid.json"), R"({
    "vessel": {"type": "mesh", "surface": "carotids.stl", "units": "mm"},
    "instrument": {"preset": "guidewire-035", "n_nodes": 20, "length_m": 0.05}})");
  const Scenario sc = load_scenario(path);
  ASSERT_TRUE(sc.spec.lumen);
  EXPECT_GE(sc.spec.lumen->centerline().branches.size(), 2u);
  EXPECT_EQ(sc.json["vessel"]["surface"], "carotids.stl");
  // the mesh module, not the scenario loader, judges its keys
  const std::string msg = error_of([&] { load_scenario(path, {"vessel.surfce=x"}); });
  EXPECT_EQ(msg.rfind(path + ": vessel.surfce is not a key of a mesh vessel", 0), 0u) << msg;
}

}  // namespace
}  // namespace af

namespace af {
namespace {

using test::error_of;
using test::TempDir;
using test::write_file;

TEST(Scenario, DeepNestingIsAnErrorNotACrash) {
  TempDir dir;
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  // nested at the top, and inside "$schema" (which is dumped when it is not a string)
  const std::string top = write_file(dir.file("deep.json"), deep);
  EXPECT_EQ(error_of([&] { load_scenario(top); }),
            top + ":1:65: JSON nested deeper than 64 levels");
  const std::string schema = write_file(dir.file("schema.json"), "{\n  \"$schema\": " + deep + "}");
  EXPECT_EQ(error_of([&] { load_scenario(schema); }),
            schema + ":2:77: JSON nested deeper than 64 levels");
  // brackets inside strings do not count; 64 levels are accepted by the reader
  const std::string ok = write_file(
      dir.file("ok.json"), "{\"$schema\": \"" + std::string(1000, '[') +
                               "\", \"x\": " + std::string(63, '[') + std::string(63, ']') + "}");
  EXPECT_EQ(error_of([&] { load_scenario(ok); }).find("nested"), std::string::npos);
  EXPECT_EQ(error_of([&] { load_scenario("bend", {"sim.dt_s=" + deep}); }),
            "--set sim.dt_s:1:65: JSON nested deeper than 64 levels");
}

TEST(Scenario, SpecialAndHugeFilesAreRefused) {
  TempDir dir;
  const std::string zero = dir.file("zero.json");
  std::filesystem::create_symlink("/dev/zero", zero);
  EXPECT_EQ(error_of([&] { load_scenario(zero); }),
            zero + ": cannot read: is a character device, not a regular file");
  const std::string fifo = dir.file("fifo.json");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(error_of([&] { load_scenario(fifo); }),
            fifo + ": cannot read: is a FIFO, not a regular file");
  const std::string big = write_file(dir.file("big.json"), "{}");
  std::filesystem::resize_file(big, (std::size_t(256) << 20) + 1);
  EXPECT_EQ(error_of([&] { load_scenario(big); }),
            big + ": file is larger than the limit of 256 MiB");
}

TEST(Scenario, MessagesQuoteAtMost60BytesOfAValue) {
  const std::string long_text(1 << 20, 'x');
  const std::string msg = error_of([&] { load_scenario("bend", {"sim.dt_s=" + long_text}); });
  EXPECT_NE(msg.find("sim.dt_s = \"" + std::string(59, 'x') + "... must be a number"),
            std::string::npos)
      << msg.substr(0, 300);
  EXPECT_LT(msg.size(), 300u) << msg.substr(0, 300);
}

}  // namespace
}  // namespace af
