#include "angioforce/calib/calibrate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "angioforce/io/scenario.hpp"

namespace af::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// a reference row with collision and friction, NaN for blood/viscous/f_sum/f_proximal
StepReport ref_row(double t, double fc, double ff) {
  StepReport r;
  r.t = t;
  r.insertion = 0.01 * t;
  r.rotation = 0.0;
  r.f_collision = fc;
  r.f_friction = ff;
  r.f_blood = r.f_viscous = r.f_sum = r.f_fused = r.f_proximal = r.torque_proximal = kNaN;
  return r;
}

// synthetic "truth": a smooth contact bump like the paper's 6-18 s window
double truth_c(double t) { return t > 6 && t < 18 ? 0.05 * std::sin(kPi * (t - 6) / 12) : 0.0; }
double truth_f(double t) { return 0.1 * truth_c(t); }

// builds an aligned trace directly: reference = truth, ours = truth + Gaussian noise
AlignedTrace noisy_trace(int n, double sd_c, double sd_f, std::mt19937_64& rng, bool held_out) {
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<StepReport> ref, ours;
  for (int k = 0; k < n; ++k) {
    const double t = 24.0 * k / (n - 1);
    ref.push_back(ref_row(t, truth_c(t), truth_f(t)));
    const double ec = sd_c * unit(rng), ef = sd_f * unit(rng);
    StepReport o = ref_row(t, truth_c(t) + ec, truth_f(t) + ef);
    o.f_blood = o.f_viscous = o.f_proximal = 0.0;
    ours.push_back(o);
  }
  return align_trace(ref, ours, held_out ? "test.csv" : "train.csv", held_out);
}

TEST(Calibrate, RecoversWeightsFromKnownNoiseVariancesWithin2Percent) {
  // noise variances in ratio 0.144 : 0.856 must give weights 0.856 : 0.144 (paper §V); with
  // N = 200 000 samples the MSE estimate has relative sd sqrt(2/N) = 0.3 %
  std::mt19937_64 rng(4242);
  const double sd_c = std::sqrt(0.144) * 1e-2, sd_f = std::sqrt(0.856) * 1e-2;
  std::vector<AlignedTrace> traces{noisy_trace(100000, sd_c, sd_f, rng, false),
                                   noisy_trace(100000, sd_c, sd_f, rng, false)};
  const CalibResult r = calibrate(traces);
  EXPECT_TRUE(r.used[0] && r.used[1] && !r.used[2] && !r.used[3]);
  EXPECT_NEAR(r.variance[0], sd_c * sd_c, 0.02 * sd_c * sd_c);
  EXPECT_NEAR(r.variance[1], sd_f * sd_f, 0.02 * sd_f * sd_f);
  EXPECT_NEAR(r.weights.w[0], 0.856, 0.02 * 0.856);
  EXPECT_NEAR(r.weights.w[1], 0.144, 0.02 * 0.144);
  EXPECT_NEAR(*r.weights.sigma2_min, 1.0 / (1 / (sd_c * sd_c) + 1 / (sd_f * sd_f)),
              0.02 * *r.weights.sigma2_min);
  EXPECT_FALSE(r.test.has_value());
}

// ours = truth (1 + e) with the same relative noise on both components: friction is a tenth of
// collision, so eq. 16 on absolute variances gives friction ~99 % of the weight (variance ratio
// 100), while the relative variances are equal and give 0.5 / 0.5
AlignedTrace relative_noise_trace(int n, double rel_sd, std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<StepReport> ref, ours;
  for (int k = 0; k < n; ++k) {
    const double t = 24.0 * k / (n - 1);
    ref.push_back(ref_row(t, truth_c(t), truth_f(t)));
    StepReport o = ref_row(t, truth_c(t) * (1.0 + rel_sd * unit(rng)),
                           truth_f(t) * (1.0 + rel_sd * unit(rng)));
    o.f_blood = o.f_viscous = o.f_proximal = 0.0;
    ours.push_back(o);
  }
  return align_trace(ref, ours, "train.csv", false);
}

TEST(Calibrate, RelativeVariancesWeighEachComponentAgainstItsOwnSize) {
  std::mt19937_64 rng(77);
  const std::vector<AlignedTrace> traces{relative_noise_trace(200000, 0.1, rng)};
  const CalibResult r = calibrate(traces);
  // absolute: variance ratio (0.1)^2 -> W_friction = 1 / (1 + 0.01) = 0.990
  EXPECT_NEAR(r.weights.w[1], 1.0 / 1.01, 0.002);
  // relative: sigma_i^2 / mean(F_ref^2) = 0.01 for both -> 0.5 / 0.5
  EXPECT_NEAR(r.variance_relative[0], 0.01, 0.0005);
  EXPECT_NEAR(r.variance_relative[1], 0.01, 0.0005);
  EXPECT_NEAR(r.weights_relative.w[0], 0.5, 0.01);
  EXPECT_NEAR(r.weights_relative.w[1], 0.5, 0.01);
  // unbiased noise: each component's own gain is 1 / (1 + rel_sd^2) = 0.990
  EXPECT_NEAR(r.component_gains[0], 1.0 / 1.01, 0.005);
  EXPECT_NEAR(r.component_gains[1], 1.0 / 1.01, 0.005);
}

// ours = 0.8 truth_c and 1.25 truth_f: the component gains undo each scale (1.25 and 0.8) and
// are handed to the hand feedback through weights.component_gains
TEST(Calibrate, ComponentGainsUndoAScaleOfEachComponent) {
  std::vector<StepReport> ref, ours;
  for (int k = 0; k < 2401; ++k) {
    const double t = 0.01 * k;
    ref.push_back(ref_row(t, truth_c(t), truth_f(t)));
    StepReport o = ref_row(t, 0.8 * truth_c(t), 1.25 * truth_f(t));
    o.f_blood = o.f_viscous = o.f_proximal = 0.0;
    ours.push_back(o);
  }
  const CalibResult r = calibrate({align_trace(ref, ours, "train.csv", false)});
  EXPECT_NEAR(r.component_gains[0], 1.25, 1e-9);
  EXPECT_NEAR(r.component_gains[1], 0.8, 1e-9);
  EXPECT_EQ(r.weights.component_gains[0], r.component_gains[0]);
  EXPECT_EQ(r.weights.component_gains[1], r.component_gains[1]);
}

TEST(Calibrate, RecoversWeightsForThreeComponents) {
  // collision, friction and blood with noise sd 1, 2, 4 mN: weights 16:4:1 / 21
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n1(0, 1e-3), n2(0, 2e-3), n4(0, 4e-3);
  std::vector<StepReport> ref, ours;
  for (int k = 0; k < 150000; ++k) {
    const double t = 1e-3 * k;
    StepReport r = ref_row(t, truth_c(t), truth_f(t));
    r.f_blood = 1e-3;
    StepReport o = r;
    o.f_collision += n1(rng);
    o.f_friction += n2(rng);
    o.f_blood += n4(rng);
    o.f_viscous = o.f_proximal = 0.0;
    ref.push_back(r);
    ours.push_back(o);
  }
  const CalibResult res = calibrate({align_trace(ref, ours, "three.csv", false)});
  ASSERT_TRUE(res.used[2]);
  EXPECT_NEAR(res.weights.w[0], 16.0 / 21, 0.02 * 16.0 / 21);
  EXPECT_NEAR(res.weights.w[1], 4.0 / 21, 0.02 * 4.0 / 21);
  EXPECT_NEAR(res.weights.w[2], 1.0 / 21, 0.02 * 1.0 / 21);
}

TEST(Calibrate, LeastSquaresRecoversKnownGains) {
  // reference total = 1.3 F_c + 0.4 F_f exactly (F_c, F_f independent signals): gains 1.3, 0.4
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 0.1);
  std::vector<StepReport> ref, ours;
  for (int k = 0; k < 2000; ++k) {
    const double t = 1e-3 * k, fc = u(rng), ff = u(rng);
    StepReport o = ref_row(t, fc, ff);
    o.f_blood = o.f_viscous = o.f_proximal = 0.0;
    StepReport r = ref_row(t, 0.9 * fc, 0.5 * ff);
    r.f_sum = 1.3 * fc + 0.4 * ff;
    ref.push_back(r);
    ours.push_back(o);
  }
  const CalibResult res = calibrate({align_trace(ref, ours, "ls.csv", false)});
  EXPECT_TRUE(res.ref_total_is_f_sum);
  EXPECT_NEAR(res.gains[0], 1.3, 1e-9);
  EXPECT_NEAR(res.gains[1], 0.4, 1e-9);
  EXPECT_LT(res.train.least_squares.max_abs, 1e-10);
  // the plain sum overestimates 1.3 fc + 0.4 ff by |-0.3 fc + 0.6 ff| on average > 0
  EXPECT_GT(res.train.unfused.mean_abs, 1e-3);
}

TEST(Calibrate, ErrorsAreMeanAndMaxOfTheAbsoluteDifference) {
  // ours = ref + (2 mN, 0) on half the samples, (-1 mN, 0) on the other: fused and unfused known
  std::vector<StepReport> ref, ours;
  for (int k = 0; k < 100; ++k) {
    const double t = 0.01 * k;
    ref.push_back(ref_row(t, 0.01, 0.001));
    StepReport o = ref_row(t, 0.01 + (k % 2 == 0 ? 2e-3 : -1e-3), 0.001 + 1e-4 * (k % 2 ? 1 : -1));
    o.f_blood = o.f_viscous = o.f_proximal = 0.0;
    ours.push_back(o);
  }
  const CalibResult r = calibrate({align_trace(ref, ours, "e.csv", false)});
  // unfused error = collision error + friction error: +1.9 mN / -0.9 mN, mean 1.4, max 1.9
  EXPECT_NEAR(r.train.unfused.mean_abs, 1.4e-3, 1e-12);
  EXPECT_NEAR(r.train.unfused.max_abs, 1.9e-3, 1e-12);
  // sigma^2: collision (4 + 1)/2 mN^2 = 2.5e-6 N^2, friction 1e-8 N^2
  EXPECT_NEAR(r.variance[0], 2.5e-6, 1e-15);
  EXPECT_NEAR(r.variance[1], 1e-8, 1e-18);
  ASSERT_EQ(r.per_trace.size(), 1u);
  EXPECT_DOUBLE_EQ(r.per_trace[0].all.fused.mean_abs, r.train.fused.mean_abs);
}

TEST(Calibrate, HeldOutSetEvaluatedSeparately) {
  std::mt19937_64 rng(3);
  std::vector<AlignedTrace> traces{noisy_trace(5000, 1e-3, 2e-3, rng, false),
                                   noisy_trace(5000, 4e-3, 4e-3, rng, true)};
  const CalibResult r = calibrate(traces);
  ASSERT_TRUE(r.test.has_value());
  EXPECT_EQ(r.test->fused.n_samples, 5000);
  EXPECT_EQ(r.train.fused.n_samples, 5000);
  // the held-out traces are noisier: larger error there
  EXPECT_GT(r.test->unfused.mean_abs, 1.5 * r.train.unfused.mean_abs);
  EXPECT_TRUE(r.per_trace[1].held_out);
}

TEST(AlignTrace, ResamplesOursLinearlyOntoTheReferenceTime) {
  // ours at 1 ms with f_c = t; reference at t = 0.0105 ... : interpolated exactly
  std::vector<StepReport> ours, ref;
  for (int k = 1; k <= 100; ++k) {
    StepReport o = ref_row(1e-3 * k, 1e-3 * k, 2e-3 * k);
    o.f_blood = o.f_viscous = 0.0;
    o.f_proximal = 5e-3 * k;
    ours.push_back(o);
  }
  for (int k = 0; k < 30; ++k) ref.push_back(ref_row(0.0105 + 0.003 * k, 0.0, 0.0));
  const AlignedTrace a = align_trace(ref, ours, "r.csv", false);
  for (std::size_t k = 0; k < a.t.size(); ++k) {
    EXPECT_NEAR(a.ours[0][k], a.t[k], 1e-12);
    EXPECT_NEAR(a.ours[1][k], 2 * a.t[k], 1e-12);
    EXPECT_NEAR(a.ours_proximal[k], 5 * a.t[k], 1e-12);
  }
  EXPECT_TRUE(a.has_ref[0] && a.has_ref[1] && !a.has_ref[2] && !a.has_ref[3]);
  EXPECT_FALSE(a.ref_total_is_f_sum);
  // a reference starting at t = 0, one step before our first report, is accepted
  std::vector<StepReport> ref0{ref_row(0.0, 0, 0), ref_row(0.05, 0, 0)};
  EXPECT_NO_THROW(align_trace(ref0, ours, "r0.csv", false));
}

void expect_input_error(const std::vector<StepReport>& ref, const std::vector<StepReport>& ours,
                        const std::string& needle) {
  try {
    align_trace(ref, ours, "bad.csv", false);
    FAIL() << "no throw, expected: " << needle;
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("bad.csv: ", 0), 0u) << m;
    EXPECT_NE(m.find(needle), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

TEST(AlignTrace, BadReferencesGiveClearErrors) {
  std::vector<StepReport> ours;
  for (int k = 1; k <= 1000; ++k) {
    StepReport o = ref_row(1e-3 * k, 0.0, 0.0);
    o.f_blood = o.f_viscous = o.f_proximal = 0.0;
    ours.push_back(o);
  }
  std::vector<StepReport> ref;
  for (int k = 0; k < 10; ++k) ref.push_back(ref_row(0.1 * k, 0.01, 0.001));

  // mismatched time bases: the reference runs past our run
  auto late = ref;
  late.push_back(ref_row(2.0, 0.01, 0.001));
  expect_input_error(late, ours, "not covered by our run");
  // NaN in some rows of a present column
  auto holes = ref;
  holes[4].f_friction = kNaN;
  expect_input_error(holes, ours, "row 5 (t = 0.4 s): f_friction is empty or NaN");
  // time not increasing
  auto back = ref;
  back[3].t = 0.15;
  expect_input_error(back, ours, "row 4: t = 0.15 s is not after");
  // neither collision nor friction
  auto none = ref;
  for (auto& r : none) r.f_collision = r.f_friction = kNaN;
  expect_input_error(none, ours, "neither f_collision nor f_friction");
  // too short
  expect_input_error({ref[0]}, ours, "need at least 2");
  // our engine went non-finite
  auto bad_ours = ours;
  bad_ours[10].f_collision = kNaN;
  expect_input_error(ref, bad_ours, "not finite");
}

TEST(Calibrate, BadSetsGiveClearErrors) {
  std::mt19937_64 rng(5);
  AlignedTrace test = noisy_trace(100, 1e-3, 1e-3, rng, true);
  EXPECT_THROW(calibrate({test}), InputError);  // no training trace
  // a held-out trace without the friction reference the training traces have
  AlignedTrace train = noisy_trace(100, 1e-3, 1e-3, rng, false);
  AlignedTrace no_friction = test;
  no_friction.has_ref[1] = false;
  EXPECT_THROW(calibrate({train, no_friction}), InputError);
  // ours equal to the reference: sigma^2 = 0, weight undefined
  AlignedTrace exact = noisy_trace(100, 0.0, 1e-3, rng, false);
  try {
    calibrate({exact});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("collision matches the reference exactly"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace af::calib
