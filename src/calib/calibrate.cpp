// Calibration of the fusion weights against reference traces: alignment, sigma_i^2 (the input of
// eq. 14), weights (eq. 16), sigma^2_min (eq. 15), least-squares gains and error statistics.
#include "angioforce/calib/calibrate.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "angioforce/io/scenario.hpp"

namespace af::calib {

namespace {

std::string fmt_num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

// the reference's value of component i in one row
double ref_component(const StepReport& r, int i) { return r.components()[i]; }

// linear interpolation of ys(ts) at time t; ts strictly increasing, t inside [ts0, tsN]
double interp(const std::vector<double>& ts, const std::vector<double>& ys, double t) {
  if (t <= ts.front()) return ys.front();
  if (t >= ts.back()) return ys.back();
  const auto it = std::upper_bound(ts.begin(), ts.end(), t);
  const auto j = static_cast<std::size_t>(it - ts.begin());  // ts[j-1] <= t < ts[j]
  const double a = (t - ts[j - 1]) / (ts[j] - ts[j - 1]);
  return ys[j - 1] + a * (ys[j] - ys[j - 1]);
}

}  // namespace

AlignedTrace align_trace(const std::vector<StepReport>& reference,
                         const std::vector<StepReport>& ours, const std::string& name,
                         bool held_out, const AlignOptions& opt) {
  // the reference's time base: finite, strictly increasing, at least two samples
  if (reference.size() < 2)
    throw InputError(name + ": reference has " + std::to_string(reference.size()) +
                     " rows, need at least 2");
  for (std::size_t k = 0; k < reference.size(); ++k) {
    const double t = reference[k].t;
    if (!std::isfinite(t))
      throw InputError(name + ": row " + std::to_string(k + 1) + ": t is not finite");
    if (k > 0 && !(t > reference[k - 1].t))
      throw InputError(name + ": row " + std::to_string(k + 1) + ": t = " + fmt_num(t) +
                       " s is not after the previous t = " + fmt_num(reference[k - 1].t) +
                       " s (time must increase strictly)");
  }

  AlignedTrace a;
  a.name = name;
  a.held_out = held_out;
  const std::size_t n = reference.size();
  a.t.resize(n);
  for (std::size_t k = 0; k < n; ++k) a.t[k] = reference[k].t;

  // which reference columns are present: finite in every row, or absent (NaN in every row);
  // a column that is finite in some rows and NaN in others is a broken file
  auto column_presence = [&](auto get, const char* col) {
    std::size_t n_finite = 0;
    std::size_t first_nan = n;
    for (std::size_t k = 0; k < n; ++k) {
      if (std::isfinite(get(reference[k])))
        ++n_finite;
      else if (first_nan == n)
        first_nan = k;
    }
    if (n_finite != 0 && n_finite != n)
      throw InputError(name + ": row " + std::to_string(first_nan + 1) +
                       " (t = " + fmt_num(reference[first_nan].t) + " s): " + col +
                       " is empty or NaN while other rows have it (a column is present in "
                       "every row or in none)");
    return n_finite == n;
  };
  static const char* kColumns[kNumComponents] = {"f_collision", "f_friction", "f_blood",
                                                 "f_viscous"};
  for (int i = 0; i < kNumComponents; ++i) {
    a.has_ref[i] =
        column_presence([i](const StepReport& r) { return ref_component(r, i); }, kColumns[i]);
    a.ref[i].resize(n);
    for (std::size_t k = 0; k < n; ++k) a.ref[i][k] = ref_component(reference[k], i);
  }
  if (!a.has_ref[0] && !a.has_ref[1])
    throw InputError(name + ": reference has neither f_collision nor f_friction values");
  const bool has_sum = column_presence([](const StepReport& r) { return r.f_sum; }, "f_sum");
  const bool has_prox =
      column_presence([](const StepReport& r) { return r.f_proximal; }, "f_proximal");
  const bool has_ins =
      column_presence([](const StepReport& r) { return r.insertion; }, "insertion");

  // the reference total: its f_sum when present, else the sum of its component columns
  a.ref_total.resize(n);
  a.ref_total_is_f_sum = has_sum;
  for (std::size_t k = 0; k < n; ++k) {
    double s = 0.0;
    if (has_sum) {
      s = reference[k].f_sum;
    } else {
      for (int i = 0; i < kNumComponents; ++i)
        if (a.has_ref[i]) s += a.ref[i][k];
    }
    a.ref_total[k] = s;
  }
  a.ref_proximal.resize(n);
  a.insertion.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    a.ref_proximal[k] = has_prox ? reference[k].f_proximal : std::nan("");
    a.insertion[k] = has_ins ? reference[k].insertion : std::nan("");
  }

  // our run must cover the reference's time range (within the edge tolerance)
  if (ours.size() < 2)
    throw InputError(name + ": our engine produced " + std::to_string(ours.size()) +
                     " samples, need at least 2");
  std::vector<double> ts(ours.size());
  for (std::size_t k = 0; k < ours.size(); ++k) {
    ts[k] = ours[k].t;
    if (!std::isfinite(ts[k]) || (k > 0 && !(ts[k] > ts[k - 1])))
      throw InputError(name + ": our engine's time base is not strictly increasing at sample " +
                       std::to_string(k + 1));
  }
  const double tol_lo = opt.edge_tolerance_samples * (ts[1] - ts[0]);
  const double tol_hi = opt.edge_tolerance_samples * (ts.back() - ts[ts.size() - 2]);
  if (a.t.front() < ts.front() - tol_lo || a.t.back() > ts.back() + tol_hi)
    throw InputError(name + ": reference time range [" + fmt_num(a.t.front()) + ", " +
                     fmt_num(a.t.back()) + "] s is not covered by our run [" + fmt_num(ts.front()) +
                     ", " + fmt_num(ts.back()) + "] s (mismatched time bases)");

  // resample ours onto the reference's t by linear interpolation
  std::vector<double> ys(ours.size());
  auto resample = [&](auto get, const char* what) {
    for (std::size_t k = 0; k < ours.size(); ++k) {
      ys[k] = get(ours[k]);
      if (!std::isfinite(ys[k]))
        throw InputError(name + ": our engine's " + what +
                         " is not finite at t = " + fmt_num(ts[k]) + " s");
    }
    std::vector<double> out(n);
    for (std::size_t k = 0; k < n; ++k) out[k] = interp(ts, ys, a.t[k]);
    return out;
  };
  for (int i = 0; i < kNumComponents; ++i)
    a.ours[i] = resample([i](const StepReport& r) { return r.components()[i]; }, kColumns[i]);
  a.ours_proximal = resample([](const StepReport& r) { return r.f_proximal; }, "f_proximal");
  for (int i = 0; i < kNumComponents; ++i)
    a.ours_motion[i] = resample([i](const StepReport& r) { return r.proximal_motion_parts[i]; },
                                "proximal_motion_parts");
  return a;
}

ErrorStats calc_errors(const std::vector<double>& f, const std::vector<double>& ref) {
  ErrorStats e;
  const std::size_t n = std::min(f.size(), ref.size());
  double sum_abs = 0.0, sum_sq = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double d = std::abs(f[k] - ref[k]);
    sum_abs += d;
    sum_sq += d * d;
    e.max_abs = std::max(e.max_abs, d);
  }
  e.n_samples = static_cast<long>(n);
  if (n > 0) {
    e.mean_abs = sum_abs / static_cast<double>(n);
    e.rms = std::sqrt(sum_sq / static_cast<double>(n));
  }
  return e;
}

CombinedSignals combine(const AlignedTrace& trace, const CalibResult& r) {
  const std::size_t n = trace.t.size();
  CombinedSignals c;
  c.fused.assign(n, 0.0);
  c.unfused.assign(n, 0.0);
  c.least_squares.assign(n, 0.0);
  c.fused_relative.assign(n, 0.0);
  c.hand.assign(n, 0.0);
  const bool has_motion = trace.ours_motion[0].size() == n;
  for (std::size_t k = 0; k < n; ++k) {
    std::array<double, kNumComponents> motion{};
    for (int i = 0; i < kNumComponents; ++i) {
      if (has_motion) motion[i] = trace.ours_motion[i][k];
      if (!r.used[i]) continue;
      const double f = trace.ours[i][k];
      c.fused[k] += r.weights.w[i] * f;
      c.unfused[k] += f;
      c.least_squares[k] += r.gains[i] * f;
      c.fused_relative[k] += r.weights_relative.w[i] * f;
    }
    c.hand[k] = k < trace.ours_proximal.size()
                    ? calc_hand_force(trace.ours_proximal[k], motion, r.weights)
                    : 0.0;
  }
  return c;
}

namespace {

// errors of the three combinations over a set of traces, samples pooled
SetErrors set_errors(const std::vector<const AlignedTrace*>& set, const CalibResult& r) {
  std::vector<double> fused, unfused, ls, ref, prox, ref_prox, fused_rel, hand;
  bool all_prox = true;
  for (const AlignedTrace* a : set) {
    const CombinedSignals c = combine(*a, r);
    fused.insert(fused.end(), c.fused.begin(), c.fused.end());
    fused_rel.insert(fused_rel.end(), c.fused_relative.begin(), c.fused_relative.end());
    unfused.insert(unfused.end(), c.unfused.begin(), c.unfused.end());
    ls.insert(ls.end(), c.least_squares.begin(), c.least_squares.end());
    ref.insert(ref.end(), a->ref_total.begin(), a->ref_total.end());
    const bool has_prox = !a->ref_proximal.empty() && std::isfinite(a->ref_proximal.front());
    all_prox = all_prox && has_prox;
    if (has_prox) {
      prox.insert(prox.end(), a->ours_proximal.begin(), a->ours_proximal.end());
      hand.insert(hand.end(), c.hand.begin(), c.hand.end());
      ref_prox.insert(ref_prox.end(), a->ref_proximal.begin(), a->ref_proximal.end());
    }
  }
  SetErrors e;
  e.fused = calc_errors(fused, ref);
  e.unfused = calc_errors(unfused, ref);
  e.least_squares = calc_errors(ls, ref);
  e.fused_relative = calc_errors(fused_rel, ref);
  if (all_prox && !set.empty()) {
    e.proximal = calc_errors(prox, ref_prox);
    e.hand = calc_errors(hand, ref_prox);
  }
  return e;
}

}  // namespace

CalibResult calibrate(const std::vector<AlignedTrace>& traces) {
  std::vector<const AlignedTrace*> train, test;
  for (const AlignedTrace& a : traces) (a.held_out ? test : train).push_back(&a);
  if (train.empty()) throw InputError("calibrate: no training trace");

  // the used components: those every training trace has a reference for; held-out traces must
  // have them too
  CalibResult r;
  for (int i = 0; i < kNumComponents; ++i) {
    r.used[i] = true;
    for (const AlignedTrace* a : train) r.used[i] = r.used[i] && a->has_ref[i];
  }
  for (const AlignedTrace* a : test)
    for (int i = 0; i < kNumComponents; ++i)
      if (r.used[i] && !a->has_ref[i])
        throw InputError(a->name + ": held-out reference lacks " + component_name(i) +
                         ", which the training references have");
  r.ref_total_is_f_sum = true;
  for (const AlignedTrace& a : traces) r.ref_total_is_f_sum &= a.ref_total_is_f_sum;

  // sigma_i^2: mean squared error of each used component over all training samples
  long n_train = 0;
  for (const AlignedTrace* a : train) n_train += static_cast<long>(a->t.size());
  for (int i = 0; i < kNumComponents; ++i) {
    if (!r.used[i]) continue;
    double sum_sq = 0.0;
    for (const AlignedTrace* a : train)
      for (std::size_t k = 0; k < a->t.size(); ++k) {
        const double d = a->ours[i][k] - a->ref[i][k];
        sum_sq += d * d;
      }
    r.variance[i] = sum_sq / static_cast<double>(n_train);
    if (!(r.variance[i] > 0.0))
      throw InputError(std::string("calibrate: ") + component_name(i) +
                       " matches the reference exactly on the training traces (sigma^2 = 0); "
                       "its weight is undefined");
  }

  // weights (eq. 16) and sigma^2_min (eq. 15)
  r.weights = weights_from_variances(r.variance, r.used);
  r.weights.source = "calibration";

  // the same from the variances of the relative error, sigma_i^2 / mean(F_i,ref^2): each
  // component's error measured against its own size (docs/calibration.md, "Relative variances");
  // and each component's own scale against its reference (for the hand feedback)
  for (int i = 0; i < kNumComponents; ++i) {
    if (!r.used[i]) continue;
    double sum_ref2 = 0.0, sum_or = 0.0, sum_o2 = 0.0;
    for (const AlignedTrace* a : train)
      for (std::size_t k = 0; k < a->t.size(); ++k) {
        sum_ref2 += a->ref[i][k] * a->ref[i][k];
        sum_or += a->ours[i][k] * a->ref[i][k];
        sum_o2 += a->ours[i][k] * a->ours[i][k];
      }
    if (!(sum_ref2 > 0.0))
      throw InputError(std::string("calibrate: the reference's ") + component_name(i) +
                       " force is zero on every training sample; its relative error is undefined");
    r.variance_relative[i] = r.variance[i] / (sum_ref2 / static_cast<double>(n_train));
    r.component_gains[i] = sum_o2 > 0.0 ? std::max(0.0, sum_or / sum_o2) : 1.0;
  }
  r.weights_relative = weights_from_variances(r.variance_relative, r.used);
  r.weights_relative.source = "calibration (relative variances)";
  r.weights.component_gains = r.component_gains;
  r.weights_relative.component_gains = r.component_gains;

  // least-squares gains of our used components to the reference total, no sum-to-one
  std::vector<int> cols;
  for (int i = 0; i < kNumComponents; ++i)
    if (r.used[i]) cols.push_back(i);
  Eigen::MatrixXd A(n_train, static_cast<Eigen::Index>(cols.size()));
  Eigen::VectorXd b(n_train);
  Eigen::Index row = 0;
  for (const AlignedTrace* a : train)
    for (std::size_t k = 0; k < a->t.size(); ++k, ++row) {
      for (std::size_t j = 0; j < cols.size(); ++j)
        A(row, static_cast<Eigen::Index>(j)) = a->ours[cols[j]][k];
      b(row) = a->ref_total[k];
    }
  const Eigen::VectorXd g = A.completeOrthogonalDecomposition().solve(b);
  for (std::size_t j = 0; j < cols.size(); ++j) r.gains[cols[j]] = g(static_cast<Eigen::Index>(j));

  // errors on the training set, the held-out set and per trace
  r.train = set_errors(train, r);
  if (!test.empty()) r.test = set_errors(test, r);
  for (const AlignedTrace& a : traces)
    r.per_trace.push_back(TraceErrors{a.name, a.held_out, set_errors({&a}, r)});
  return r;
}

}  // namespace af::calib
