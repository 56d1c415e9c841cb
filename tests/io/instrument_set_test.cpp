// Scenario instrument sets (docs/scenario.md "Instrument sets"): the shipped example loads, old
// single-instrument scenarios are unchanged, and bad sets fail with one line naming the key.
#include <gtest/gtest.h>

#include <string>

#include "angioforce/io/scenario.hpp"

namespace af {
namespace {

TEST(InstrumentSet, TheShippedExampleLoads) {
  const Scenario sc =
      load_scenario(std::string(AF_SOURCE_DIR) + "/scenarios/arch-cobra-over-wire.json");
  ASSERT_TRUE(sc.coaxial_set());
  ASSERT_EQ(sc.instruments.size(), 2u);
  EXPECT_EQ(sc.instruments[0].name, "catheter-5fr-cobra2");
  EXPECT_EQ(sc.instruments[1].name, "guidewire-035-angled");
  EXPECT_EQ(sc.coaxial.mu, 0.05);
  ASSERT_EQ(sc.trajectories.size(), 2u);
  EXPECT_DOUBLE_EQ(sc.trajectories[1].at(18.0).insertion, 0.62);
  EXPECT_DOUBLE_EQ(sc.trajectories[0].at(30.0).insertion, 0.62);
  EXPECT_EQ(sc.spec.instrument.name, "catheter-5fr-cobra2");
  (void)build_coaxial_model(make_coaxial_spec(sc.spec, sc.instruments, sc.coaxial));
}

TEST(InstrumentSet, OneInstrumentLoadsAsBefore) {
  const Scenario sc = load_scenario("aortic-arch");
  EXPECT_FALSE(sc.coaxial_set());
  EXPECT_TRUE(sc.trajectories.empty());
  EXPECT_TRUE(sc.trajectory.has_value());
}

std::string error_of(const std::string& text) {
  try {
    (void)load_scenario_text(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(InstrumentSet, BadSetsNameTheKey) {
  const std::string v = R"("vessel": {"type": "straight"})";
  EXPECT_NE(error_of("{" + v + R"(, "instrument": {}, "instruments": [{}, {}]})")
                .find("give instrument or instruments, not both"),
            std::string::npos);
  EXPECT_NE(error_of("{" + v + R"(, "instruments": [{}]})").find("2 or 3 instruments"),
            std::string::npos);
  EXPECT_NE(error_of("{" + v + R"(, "coaxial": {"mu": 0.1}})").find("only for an instrument set"),
            std::string::npos);
  // a 5 F catheter cannot go inside a 0.035" wire
  EXPECT_NE(
      error_of("{" + v +
               R"(, "instruments": [{"preset": "guidewire-035"}, {"preset": "catheter-5fr"}]})")
          .find("does not fit in the lumen"),
      std::string::npos);
  const std::string set =
      R"(, "instruments": [{"preset": "catheter-5fr"}, {"preset": "guidewire-035"}])";
  EXPECT_NE(error_of("{" + v + set + R"(, "trajectory": {"points": [[0, 0, 0]]}})")
                .find("trajectory.points[0]"),
            std::string::npos);
  EXPECT_NE(error_of("{" + v + set + R"(, "coaxial": {"mu": -1}})").find("coaxial.mu"),
            std::string::npos);
  EXPECT_EQ(error_of("{" + v + set +
                     R"(, "trajectory": {"points": [[0, 0, 0, 0, 0], [1, 0.1, 0, 0.2, 0]]}})"),
            "(no error)");
}

TEST(InstrumentSet, EachInstrumentMayHaveItsOwnFusionWeights) {
  const std::string head = R"({"vessel": {"type": "straight"}, "instruments": [)";
  const Scenario sc = load_scenario_text(head + R"({"preset": "catheter-5fr"},
        {"preset": "guidewire-035", "fusion": {"weights": {"collision": 0.3, "friction": 0.7}}}],
      "fusion": {"weights": {"collision": 0.6, "friction": 0.4}}})");
  ASSERT_EQ(sc.instrument_fusion.size(), 2u);
  EXPECT_EQ(sc.instrument_fusion[0].w[0], 0.6);  // the scenario's
  EXPECT_EQ(sc.instrument_fusion[1].w[0], 0.3);  // its own
  EXPECT_EQ(sc.instrument_fusion[1].w[1], 0.7);
  const CoaxialSpec cs = coaxial_spec_of(sc);
  EXPECT_EQ(cs.instruments[0].fusion.w[1], 0.4);
  EXPECT_EQ(cs.instruments[1].fusion.w[1], 0.7);
  // the resolved scenario says which instrument has which
  EXPECT_EQ(sc.json["instruments"][1]["fusion"]["weights"]["collision"], 0.3);
  EXPECT_FALSE(sc.json["instruments"][0].contains("fusion"));
  // errors name the entry
  const std::string bad = error_of(head + R"({"preset": "catheter-5fr"},
        {"preset": "guidewire-035", "fusion": {"weights": {"collision": 0.3, "friction": 0.3}}}]})");
  EXPECT_NE(bad.find("instruments[1].fusion"), std::string::npos) << bad;
  EXPECT_NE(bad.find("sum"), std::string::npos) << bad;
  // a single instrument has no per-instrument fusion: the key is unknown there
  EXPECT_NE(error_of(R"({"vessel": {"type": "straight"}, "instrument": {"fusion": {}}})")
                .find("instrument.fusion"),
            std::string::npos);
}

TEST(InstrumentSet, AnInstrumentsEngineErrorNamesItsEntry) {
  // the grading check of the engine says instrument.n_nodes; in a set it names the entry
  const std::string m = error_of(
      R"({"vessel": {"type": "straight"}, "instruments": [{"preset": "catheter-5fr"},
          {"preset": "guidewire-035-angled", "n_nodes": 40}]})");
  EXPECT_NE(m.find("instruments[1].n_nodes = 40 is too few"), std::string::npos) << m;
}

}  // namespace
}  // namespace af
