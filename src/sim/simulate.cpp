#include "angioforce/sim/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace af {

long long simulate_step_count(double duration, double dt) {
  const double n = duration / dt;
  if (!(n <= static_cast<double>(kMaxSimulateSteps))) {
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "simulate: a trajectory of %.6g s with sim.dt_s = %.6g s is %.6g steps, more "
                  "than the limit of %lld steps; shorten the trajectory or raise sim.dt_s",
                  duration, dt, n, kMaxSimulateSteps);
    throw std::invalid_argument(msg);
  }
  return std::llround(n);
}

std::vector<StepReport> simulate(const Model& m, const Trajectory& traj,
                                 const SimulateOptions& opt) {
  validate(traj);
  (void)simulate_step_count(traj.t.back() - traj.t.front(), m.spec.dt);  // before any work
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double t0 = traj.t.front();
  // a trajectory that starts inside the body: feed the rod there first (not recorded)
  const DeviceInput first = traj.at(t0);
  if (first.insertion > 0.0 || first.rotation != 0.0) {
    const double feed_speed = 0.02;  // [m/s] slow enough to stay quasi-static
    feed_to(m, s, w, first, std::max(0.1, first.insertion / feed_speed));
    // let it settle for 0.2 s
    feed_to(m, s, w, first, 0.2);
  }
  set_time(s, t0);
  const double duration = traj.t.back() - t0;
  const long long n_steps = simulate_step_count(duration, m.spec.dt);
  const int every = std::max(1, opt.record_every);
  std::vector<StepReport> out;
  out.reserve(static_cast<std::size_t>(n_steps / every + 1));
  const long long progress_every = std::max<long long>(1, n_steps / 200);
  for (long long j = 1; j <= n_steps; ++j) {
    const double t = t0 + static_cast<double>(j) * m.spec.dt;
    step(m, s, w, traj.at(t));  // s.t = t: from the step count
    if (j % every == 0) out.push_back(s.report);
    if (opt.progress && j % progress_every == 0) opt.progress(static_cast<double>(j) / n_steps);
  }
  if (opt.progress) opt.progress(1.0);
  return out;
}

}  // namespace af
