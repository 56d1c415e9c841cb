// Engine, navigation task and batch behind the Python package (docs/embedding.md, "Python").
#include "engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace af::python {

namespace {

// copies element by element so that the destination's buffers (and numpy views of them) stay
template <class T>
void copy_into(std::vector<T>& dst, const std::vector<T>& src) {
  if (dst.size() != src.size()) {
    dst = src;
    return;
  }
  std::copy(src.begin(), src.end(), dst.begin());
}

// every field of State (angioforce/sim/model.hpp): a field left out survives a reset
void copy_state(State& dst, const State& src) {
  dst.t = src.t;
  dst.t_origin = src.t_origin;
  dst.n_origin = src.n_origin;
  dst.input = src.input;
  copy_into(dst.x, src.x);
  copy_into(dst.v, src.v);
  copy_into(dst.twist, src.twist);
  copy_into(dst.twist_rate, src.twist_rate);
  copy_into(dst.ref_dir, src.ref_dir);
  copy_into(dst.hints, src.hints);
  copy_into(dst.hints_mid, src.hints_mid);
  copy_into(dst.contact, src.contact);
  copy_into(dst.f_applied, src.f_applied);
  dst.report = src.report;
  dst.n_steps = src.n_steps;
  dst.n_faults = src.n_faults;
}

std::string format_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

// ---- Engine -------------------------------------------------------------------------------

Engine::Engine(const std::string& scenario, const std::vector<std::string>& overrides)
    : scenario_(load_scenario(scenario, overrides)), model_(build_model(scenario_.spec)) {
  state_ = make_state(model_);
  ws_ = make_workspace(model_);
}

void Engine::reset() {
  copy_state(state_, make_state(model_));
  ws_ = make_workspace(model_);
}

void Engine::assign_state(const State& s) { copy_state(state_, s); }

void Engine::step(double insertion, double rotation) noexcept {
  af::step(model_, state_, ws_, DeviceInput{insertion, rotation});
}

std::vector<StepReport> Engine::run(const Trajectory& traj) {
  try {
    validate(traj);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  const double dt = model_.spec.dt;
  double t0 = state_.t;
  // from the initial state: the same sequence as af::simulate (feed to the start, not recorded)
  if (state_.n_steps == 0) {
    t0 = traj.t.front();
    const DeviceInput first = traj.at(t0);
    if (first.insertion > 0.0 || first.rotation != 0.0) {
      const double feed_speed = 0.02;  // [m/s] as in af::simulate
      feed_to(model_, state_, ws_, first, std::max(0.1, first.insertion / feed_speed));
      feed_to(model_, state_, ws_, first, 0.2);
    }
  }
  set_time(state_, t0);
  const double duration = traj.t.back() - t0;
  if (!(duration > -0.5 * dt)) {
    throw InputError("trajectory: ends at t = " + format_num(traj.t.back()) +
                     " s, before the simulation time " + format_num(t0) + " s");
  }
  const auto n_steps = static_cast<long long>(std::llround(duration / dt));
  std::vector<StepReport> out;
  out.reserve(static_cast<std::size_t>(std::max<long long>(n_steps, 0)));
  for (long long j = 1; j <= n_steps; ++j) {
    const double t = t0 + static_cast<double>(j) * dt;
    af::step(model_, state_, ws_, traj.at(t));  // state_.t = t: from the step count
    out.push_back(state_.report);
  }
  return out;
}

// ---- NavTask ------------------------------------------------------------------------------

const char* const kInfoNames[kInfoSize] = {
    "f_collision",   "f_friction", "f_blood",         "f_viscous", "f_sum",
    "f_fused",       "f_proximal", "torque_proximal", "contacts",  "peak_wall_force",
    "path_distance", "tip_branch", "success",         "events"};

NavTask::NavTask(const std::string& scenario, const std::vector<std::string>& overrides,
                 const NavConfig& config)
    : engine_(scenario, overrides), config_(config) {
  const NavConfig& c = config_;
  auto require = [](bool ok, const char* key, double v, const char* rule) {
    if (!ok) {
      throw InputError(std::string("navigation env: ") + key + " = " + format_num(v) + " " + rule);
    }
  };
  require(std::isfinite(c.target_depth) && c.target_depth >= 0.0, "target_depth", c.target_depth,
          "must be >= 0 [m]");
  require(std::isfinite(c.target_tolerance) && c.target_tolerance > 0.0, "target_tolerance",
          c.target_tolerance, "must be > 0 [m]");
  require(std::isfinite(c.control_dt) && c.control_dt >= engine_.model().spec.dt &&
              c.control_dt <= 10.0,
          "control_dt", c.control_dt, "must be in [sim.dt_s, 10] [s]");
  require(std::isfinite(c.max_insertion_speed) && c.max_insertion_speed > 0.0 &&
              c.max_insertion_speed <= 1.0,
          "max_insertion_speed", c.max_insertion_speed, "must be in (0, 1] [m/s]");
  require(std::isfinite(c.max_rotation_speed) && c.max_rotation_speed > 0.0 &&
              c.max_rotation_speed <= 100.0,
          "max_rotation_speed", c.max_rotation_speed, "must be in (0, 100] [rad/s]");
  require(std::isfinite(c.safe_force) && c.safe_force > 0.0, "safe_force", c.safe_force,
          "must be > 0 [N]");
  require(std::isfinite(c.progress_reward), "progress_reward", c.progress_reward, "must be finite");
  require(std::isfinite(c.force_penalty), "force_penalty", c.force_penalty, "must be finite");
  require(std::isfinite(c.success_reward), "success_reward", c.success_reward, "must be finite");
  require(c.max_episode_steps > 0, "max_episode_steps", c.max_episode_steps, "must be > 0");
  require(std::isfinite(c.start_rotation_jitter) && c.start_rotation_jitter >= 0.0,
          "start_rotation_jitter", c.start_rotation_jitter, "must be >= 0 [rad]");

  const Model& m = engine_.model();
  max_insertion_ = m.spec.instrument.length;
  require(std::isfinite(c.start_insertion) && c.start_insertion >= 0.0 &&
              c.start_insertion < max_insertion_,
          "start_insertion", c.start_insertion, "must be in [0, instrument length) [m]");
  require(std::isfinite(c.start_insertion_jitter) && c.start_insertion_jitter >= 0.0 &&
              c.start_insertion + c.start_insertion_jitter <= max_insertion_,
          "start_insertion_jitter", c.start_insertion_jitter,
          "must be >= 0 and start_insertion + jitter <= instrument length [m]");

  // the target branch, by name
  const CenterlineTree& tree = m.spec.lumen->centerline();
  std::string names;
  for (std::size_t i = 0; i < tree.branches.size(); ++i) {
    if (tree.branches[i].name == c.target_branch) target_ = static_cast<int>(i);
    names += (i ? ", " : "") + tree.branches[i].name;
  }
  if (target_ < 0) {
    throw InputError("navigation env: target_branch '" + c.target_branch + "' is not a branch of " +
                     engine_.scenario().name + " (branches: " + names + ")");
  }
  // the target point: target_depth along the branch (its end if shorter)
  const Branch& tb = tree.branches[static_cast<std::size_t>(target_)];
  const double len = branch_length(tb);
  const double depth = std::min(c.target_depth, len);
  target_point_ = tb.points.back();
  double s = 0.0;
  for (std::size_t i = 1; i < tb.points.size(); ++i) {
    const double seg = (tb.points[i] - tb.points[i - 1]).norm();
    if (s + seg >= depth) {
      const double a = seg > 0.0 ? (depth - s) / seg : 0.0;
      target_point_ = tb.points[i - 1] + a * (tb.points[i] - tb.points[i - 1]);
      break;
    }
    s += seg;
  }

  // the episode's start: fed once to start_insertion (0.1 m/s, then 0.2 s to settle)
  if (c.start_insertion > 0.0) {
    Engine& e = engine_;
    const DeviceInput to{c.start_insertion, 0.0};
    feed_to(e.model(), e.state(), e.workspace(), to, c.start_insertion / 0.1);
    feed_to(e.model(), e.state(), e.workspace(), to, 0.2);
  }
  start_state_ = engine_.state();
  start_state_.n_steps = 0;
  set_time(start_state_, 0.0);
  reset(0);
}

double NavTask::uniform() noexcept { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

void NavTask::reset(std::int64_t seed) {
  if (seed >= 0) rng_.seed(static_cast<std::uint64_t>(seed));
  engine_.assign_state(start_state_);
  engine_.workspace() = make_workspace(engine_.model());
  const double di = config_.start_insertion_jitter * uniform();
  const double dr = config_.start_rotation_jitter * (2.0 * uniform() - 1.0);
  if (di != 0.0 || dr != 0.0) {
    Engine& e = engine_;
    const DeviceInput to{config_.start_insertion + di, dr};
    feed_to(e.model(), e.state(), e.workspace(), to, std::max(0.05, di / 0.1));
    e.state().n_steps = 0;
    set_time(e.state(), 0.0);
  }
  tip_hint_ = -1;
  episode_steps_ = 0;
  peak_wall_force_ = engine_.state().report.f_collision;
  last_reward_ = 0.0;
  locate_tip();
  success_ = distance_ <= config_.target_tolerance;
}

void NavTask::locate_tip() noexcept {
  const Lumen& lumen = *engine_.model().spec.lumen;
  const Vec3 tip = engine_.state().x.back();
  LumenSample s;
  lumen.query_batch(std::span<const Vec3>(&tip, 1), std::span<LumenSample>(&s, 1),
                    std::span<std::int32_t>(&tip_hint_, 1));
  tip_branch_ = s.branch_index;
  tip_arc_ = s.arc_length;
  distance_ = path_distance(tip_branch_, tip_arc_);
}

double NavTask::path_distance(int branch, double arc) const noexcept {
  const auto& br = engine_.model().spec.lumen->centerline().branches;
  const int nb = static_cast<int>(br.size());
  if (branch < 0 || branch >= nb) return std::numeric_limits<double>::infinity();
  const double target_arc =
      std::min(config_.target_depth, branch_length(br[static_cast<std::size_t>(target_)]));
  // climb from the target to the root, recording the cost to reach each ancestor's junction
  std::vector<double> up_cost(static_cast<std::size_t>(nb), -1.0);  // small tree, not real time
  std::vector<double> up_arc(static_cast<std::size_t>(nb), 0.0);
  {
    int b = target_;
    double cost = 0.0, a = target_arc;
    for (int guard = 0; b >= 0 && guard < nb; ++guard) {
      up_cost[static_cast<std::size_t>(b)] = cost;
      up_arc[static_cast<std::size_t>(b)] = a;
      const Branch& B = br[static_cast<std::size_t>(b)];
      cost += std::max(a, 0.0);
      a = B.parent_arc_length;
      b = B.parent_index;
    }
  }
  // climb from the tip until a branch on the target's chain
  int b = branch;
  double cost = 0.0, a = arc;
  for (int guard = 0; b >= 0 && guard < nb; ++guard) {
    const auto bi = static_cast<std::size_t>(b);
    if (up_cost[bi] >= 0.0) return cost + std::abs(a - up_arc[bi]) + up_cost[bi];
    cost += std::max(a, 0.0);
    a = br[bi].parent_arc_length;
    b = br[bi].parent_index;
  }
  return std::numeric_limits<double>::infinity();  // different trees (no common root)
}

NavStep NavTask::step(double insertion_speed, double rotation_speed) noexcept {
  const NavConfig& c = config_;
  // a non-finite action is a zero action
  double v = std::isfinite(insertion_speed) ? insertion_speed : 0.0;
  double w = std::isfinite(rotation_speed) ? rotation_speed : 0.0;
  v = std::clamp(v, -c.max_insertion_speed, c.max_insertion_speed);
  w = std::clamp(w, -c.max_rotation_speed, c.max_rotation_speed);

  Engine& e = engine_;
  const double dt = e.model().spec.dt;
  const int substeps = std::max(1, static_cast<int>(std::llround(c.control_dt / dt)));
  const DeviceInput start = e.state().input;
  const double d_before = distance_;
  peak_wall_force_ = 0.0;
  for (int j = 1; j <= substeps; ++j) {
    const double tj = static_cast<double>(j) * dt;
    const double ins = std::clamp(start.insertion + v * tj, 0.0, max_insertion_);
    e.step(ins, start.rotation + w * tj);
    peak_wall_force_ = std::max(peak_wall_force_, e.state().report.f_collision);
  }
  ++episode_steps_;
  locate_tip();

  NavStep r;
  const double progress =
      std::isfinite(d_before) && std::isfinite(distance_) ? d_before - distance_ : 0.0;
  r.reward = c.progress_reward * progress -
             c.force_penalty * std::max(0.0, peak_wall_force_ - c.safe_force);
  success_ = distance_ <= c.target_tolerance;
  if (success_) r.reward += c.success_reward;
  r.terminated = success_;
  r.truncated = !r.terminated && episode_steps_ >= c.max_episode_steps;
  last_reward_ = r.reward;
  return r;
}

void NavTask::observe(double* obs) const noexcept {
  const State& s = engine_.state();
  const Vec3 access = engine_.model().spec.access.point;
  const Vec3 tip = s.x.back();
  const std::size_t n = s.x.size();
  Vec3 dir = tip - s.x[n - 2];
  const double len = dir.norm();
  dir = len > 0.0 ? Vec3(dir / len) : engine_.model().spec.access.direction;
  const Vec3 rel = tip - access;
  const Vec3 to_target = target_point_ - tip;
  const StepReport& r = s.report;
  const double values[kObsSize] = {rel.x(),       rel.y(),      rel.z(),          dir.x(),
                                   dir.y(),       dir.z(),      to_target.x(),    to_target.y(),
                                   to_target.z(), r.insertion,  r.rotation,       distance_,
                                   r.f_collision, r.f_proximal, r.torque_proximal};
  std::copy(values, values + kObsSize, obs);
}

void NavTask::observation_bounds(double* lo, double* hi) const noexcept {
  const double inf = std::numeric_limits<double>::infinity();
  const double L = max_insertion_;
  // tip and target offsets lie within the instrument's length of the access / tip
  for (int i = 0; i < 3; ++i) {
    lo[i] = -L, hi[i] = L;
    lo[3 + i] = -1.0, hi[3 + i] = 1.0;
    lo[6 + i] = -inf, hi[6 + i] = inf;
  }
  lo[9] = 0.0, hi[9] = L;
  lo[10] = -inf, hi[10] = inf;
  lo[11] = 0.0, hi[11] = inf;
  lo[12] = 0.0, hi[12] = inf;
  lo[13] = -inf, hi[13] = inf;
  lo[14] = -inf, hi[14] = inf;
}

void NavTask::info_values(double* out) const noexcept {
  const StepReport& r = engine_.state().report;
  const double values[kInfoSize] = {r.f_collision,
                                    r.f_friction,
                                    r.f_blood,
                                    r.f_viscous,
                                    r.f_sum,
                                    r.f_fused,
                                    r.f_proximal,
                                    r.torque_proximal,
                                    static_cast<double>(r.contacts),
                                    peak_wall_force_,
                                    distance_,
                                    static_cast<double>(tip_branch_),
                                    success_ ? 1.0 : 0.0,
                                    static_cast<double>(r.events)};
  std::copy(values, values + kInfoSize, out);
}

// ---- ThreadPool ---------------------------------------------------------------------------

ThreadPool::ThreadPool(int n_threads) {
  const int extra = std::max(1, n_threads) - 1;
  workers_.reserve(static_cast<std::size_t>(extra));
  for (int i = 0; i < extra; ++i) workers_.emplace_back([this] { work(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::drain() {
  // take indices until none are left (called with the mutex not held)
  for (;;) {
    int i;
    const std::function<void(int)>* fn;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (next_ >= n_) return;
      i = next_++;
      fn = fn_;
    }
    (*fn)(i);
  }
}

void ThreadPool::work() {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      ++busy_;
    }
    drain();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --busy_;
    }
    done_cv_.notify_all();
  }
}

void ThreadPool::parallel_for(int n, const std::function<void(int)>& fn) {
  if (workers_.empty() || n <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    n_ = n;
    next_ = 0;
    ++generation_;
  }
  start_cv_.notify_all();
  drain();
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [&] { return busy_ == 0 && next_ >= n_; });
  fn_ = nullptr;
}

// ---- NavBatch -----------------------------------------------------------------------------

NavBatch::NavBatch(const std::string& scenario, const std::vector<std::string>& overrides,
                   const NavConfig& config, int k, int n_threads)
    : pool_(n_threads) {
  if (k < 1 || k > 100000) {
    throw InputError("vector env: num_envs = " + std::to_string(k) + " must be in [1, 100000]");
  }
  // one task is built (and fed to its start) once; the others are copies
  NavTask first(scenario, overrides, config);
  tasks_.assign(static_cast<std::size_t>(k), first);
}

void NavBatch::reset(std::int64_t seed, double* obs) {
  pool_.parallel_for(size(), [&](int i) {
    NavTask& t = tasks_[static_cast<std::size_t>(i)];
    t.reset(seed >= 0 ? seed + i : -1);
    t.observe(obs + static_cast<std::ptrdiff_t>(i) * kObsSize);
  });
}

void NavBatch::step(const double* actions, double* obs, double* final_obs, double* reward,
                    bool* terminated, bool* truncated, double* info) {
  pool_.parallel_for(size(), [&](int i) {
    NavTask& t = tasks_[static_cast<std::size_t>(i)];
    const auto ii = static_cast<std::ptrdiff_t>(i);
    const NavStep r = t.step(actions[2 * ii], actions[2 * ii + 1]);
    reward[ii] = r.reward;
    terminated[ii] = r.terminated;
    truncated[ii] = r.truncated;
    t.info_values(info + ii * kInfoSize);
    t.observe(obs + ii * kObsSize);
    if (r.terminated || r.truncated) {
      std::copy(obs + ii * kObsSize, obs + (ii + 1) * kObsSize, final_obs + ii * kObsSize);
      t.reset(-1);
      t.observe(obs + ii * kObsSize);
    }
  });
}

}  // namespace af::python
