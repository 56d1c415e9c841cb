#include "angioforce/instrument/instrument.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "angioforce/math.hpp"

namespace af {
namespace {

TEST(InstrumentSection, SolidRodAreaAndMomentsMatchClosedForm) {
  InstrumentParams p;
  p.radius = 1.0e-3;
  p.inner_radius = 0.0;
  p.young_modulus = 1.0e9;
  p.poisson_ratio = 0.25;
  // A = pi r^2, I = pi r^4 / 4, J = 2 I, G = E / (2 (1 + nu))
  EXPECT_NEAR(p.area(), kPi * 1e-6, 1e-18);
  EXPECT_NEAR(p.second_moment(), kPi / 4.0 * 1e-12, 1e-24);
  EXPECT_NEAR(p.polar_moment(), kPi / 2.0 * 1e-12, 1e-24);
  EXPECT_DOUBLE_EQ(p.shear_modulus(), 0.4e9);
  EXPECT_NEAR(p.bending_stiffness(), 1.0e9 * kPi / 4.0 * 1e-12, 1e-15);
  EXPECT_NEAR(p.torsional_stiffness(), 0.4e9 * kPi / 2.0 * 1e-12, 1e-15);
}

TEST(InstrumentSection, TubeOf5FrMatchesHandComputedValues) {
  const InstrumentParams p = instrument_preset("catheter-5fr");
  // OD 5/3 mm, ID 1.17 mm: A = pi (0.83333^2 - 0.585^2) mm^2 = 1.10653 mm^2,
  // I = pi/4 (0.83333^4 - 0.585^4) mm^4 = 0.286776 mm^4 (hand-computed)
  EXPECT_NEAR(p.radius, 0.833333e-3, 1e-9);
  EXPECT_NEAR(p.area(), 1.10653e-6, 1e-11);
  EXPECT_NEAR(p.second_moment(), 0.286776e-12, 1e-17);
}

TEST(InstrumentPresets, PaperRadiiAndClinicalSizes) {
  EXPECT_DOUBLE_EQ(instrument_preset("paper-catheter").radius, 2.4e-3);
  EXPECT_DOUBLE_EQ(instrument_preset("paper-guidewire").radius, 1.0e-3);
  // paper's S: catheter 0.0576 pi cm^2, guidewire 0.01 pi cm^2 (S = pi r^2)
  EXPECT_NEAR(instrument_preset("paper-catheter").area(), 0.0576 * kPi * 1e-4, 1e-15);
  EXPECT_NEAR(instrument_preset("paper-guidewire").area(), 0.01 * kPi * 1e-4, 1e-15);
  EXPECT_NEAR(2.0 * instrument_preset("guidewire-035").radius, 0.889e-3, 1e-6);
  EXPECT_NEAR(2.0 * instrument_preset("catheter-5fr").radius, 1.667e-3, 1e-6);
  EXPECT_DOUBLE_EQ(instrument_preset("guidewire-035").density, 6450.0);
}

TEST(InstrumentPresets, EveryPresetIsValidWithDefaultDiscretization) {
  const auto names = instrument_preset_names();
  EXPECT_EQ(names.size(), 15u);
  for (const auto& n : names) {
    const InstrumentParams p = instrument_preset(n);
    EXPECT_EQ(p.name, n);
    EXPECT_EQ(p.n_nodes, 200);
    EXPECT_NO_THROW(validate(p)) << n;
    EXPECT_NO_THROW((void)p.node_arc_lengths()) << n;
    EXPECT_GT(p.bending_stiffness(), 0.0);
    // the uniform presets keep their 0.3 m default; the real devices have their own length
    if (p.sections.empty()) {
      EXPECT_DOUBLE_EQ(p.length, 0.3) << n;
    }
  }
}

TEST(InstrumentPresets, PaperGuidewireHomogenizesNitinolCoreInPolymerJacket) {
  // E I of a 0.035" nitinol core (75 GPa) in a 20 MPa jacket to r = 1 mm: the preset's
  // homogenized E I must match within 2 %
  const double rc = 0.5 * 0.035 * 0.0254;
  const double ei_core = 75e9 * kPi / 4.0 * std::pow(rc, 4);
  const double ei_jacket = 20e6 * kPi / 4.0 * (std::pow(1e-3, 4) - std::pow(rc, 4));
  const InstrumentParams p = instrument_preset("paper-guidewire");
  EXPECT_NEAR(p.bending_stiffness() / (ei_core + ei_jacket), 1.0, 0.02);
  // same mass per length: 6450 kg/m^3 core + 1150 kg/m^3 jacket
  const double mu_mix = 6450.0 * kPi * rc * rc + 1150.0 * kPi * (1e-6 - rc * rc);
  EXPECT_NEAR(p.density * p.area() / mu_mix, 1.0, 0.02);
}

TEST(InstrumentPresets, UnknownNameListsKnownOnes) {
  try {
    instrument_preset("guidewire-018");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("guidewire-018"), std::string::npos) << m;
    EXPECT_NE(m.find("paper-catheter"), std::string::npos) << m;
    EXPECT_NE(m.find("catheter-5fr"), std::string::npos) << m;
  }
}

void expect_invalid(InstrumentParams p, const std::string& field, const std::string& value) {
  try {
    validate(p);
    FAIL() << "no throw for " << field;
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("instrument." + field), std::string::npos) << m;
    EXPECT_NE(m.find(value), std::string::npos) << m;
    EXPECT_NE(m.find("must"), std::string::npos) << m;
  }
}

TEST(InstrumentValidate, BadFieldsThrowNamingFieldValueAndRule) {
  const InstrumentParams ok = instrument_preset("guidewire-035");
  InstrumentParams p = ok;
  p.radius = -0.001;
  expect_invalid(p, "radius", "-0.001");
  p = ok;
  p.radius = std::nan("");
  expect_invalid(p, "radius", "nan");
  p = ok;
  p.inner_radius = 0.001;  // > radius 0.4445 mm
  expect_invalid(p, "inner_radius", "0.001");
  p = ok;
  p.young_modulus = 0.0;
  expect_invalid(p, "young_modulus", "0");
  p = ok;
  p.poisson_ratio = 0.5;
  expect_invalid(p, "poisson_ratio", "0.5");
  p = ok;
  p.density = -1.0;
  expect_invalid(p, "density", "-1");
  p = ok;
  p.length = std::numeric_limits<double>::infinity();
  expect_invalid(p, "length", "inf");
  p = ok;
  p.n_nodes = 2;
  expect_invalid(p, "n_nodes", "2");
}

TEST(InstrumentSections, ShapedPresetsCarryTheirTipAngle) {
  // the integral of the rest curvature over the distal shaped part is the preset's angle
  const InstrumentParams a = instrument_preset("guidewire-035-angled");
  EXPECT_NEAR(a.rest_turn(0.0, 0.03, 3000), 45.0 * kPi / 180.0, 1e-3);
  const InstrumentParams j = instrument_preset("guidewire-035-j");
  EXPECT_NEAR(j.rest_turn(0.0, 0.06, 60000), kPi, 1e-3);
  EXPECT_NEAR(j.rest_kappa(0.001), 1.0 / 0.003, 1e-9);
  // 0.035" outer diameter and a soft distal part on a stiff shaft
  EXPECT_NEAR(2.0 * a.at(0.0).radius, 0.889e-3, 1e-6);
  EXPECT_LT(a.at(0.0).ei * 10.0, a.at(0.5).ei);
}

TEST(InstrumentSections, TransitionBlendsStiffnessLinearly) {
  InstrumentParams p;
  p.length = 1.0;
  Section soft;
  soft.length = 0.1;
  soft.radius = 1e-3;
  soft.young_modulus = 1e9;
  soft.transition = 0.02;
  Section stiff = soft;
  stiff.young_modulus = 3e9;
  stiff.transition = 0.0;
  p.sections = {soft, stiff};
  const double ei1 = p.at(0.0).ei;
  EXPECT_NEAR(p.at(0.05).ei, ei1, 1e-12);
  EXPECT_NEAR(p.at(0.1).ei, 2.0 * ei1, 1e-9 * ei1);  // half way through the blend
  EXPECT_NEAR(p.at(0.105).ei, 2.5 * ei1, 1e-9 * ei1);
  EXPECT_NEAR(p.at(0.5).ei, 3.0 * ei1, 1e-9 * ei1);
}

TEST(InstrumentSections, GradedNodesAreFineAtTheTipAndFillTheLength) {
  InstrumentParams p = instrument_preset("guidewire-035");
  p.length = 1.5;
  p.n_nodes = 200;
  p.fine_spacing = 1e-3;
  p.fine_length = 0.05;
  const auto u = p.node_arc_lengths();
  ASSERT_EQ(u.size(), 200u);
  EXPECT_DOUBLE_EQ(u.front(), 1.5);
  EXPECT_DOUBLE_EQ(u.back(), 0.0);
  for (std::size_t i = 0; i + 1 < u.size(); ++i) {
    const double h = u[i] - u[i + 1];
    EXPECT_GT(h, 0.0);
    if (u[i] <= 0.05 + 1e-12) {
      EXPECT_LE(h, 1e-3 + 1e-12) << i;
    }
  }
  p.n_nodes = 40;  // fewer than the fine part needs: a clear error
  EXPECT_THROW((void)p.node_arc_lengths(), std::invalid_argument);
}

TEST(InstrumentSections, BadSectionsNameTheField) {
  InstrumentParams p;
  Section c;
  c.length = -1.0;
  p.sections = {c};
  try {
    validate(p);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("instrument.sections[0].length"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace af
