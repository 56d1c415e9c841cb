#pragma once
// A LiveSession for the web tests and the demo server: a 1 kHz thread that moves a rod along a
// procedural aortic-arch centreline as the keys say, publishes snapshots and accumulates
// metrics, and counts every call the server makes. It is test scaffolding, not physics: forces
// are simple functions of the geometry so that the page has something plausible to show.
//
// Publication uses a mutex (the real runtime is lock-free); the loop records its worst tick
// gap, so a test can check that the server never held it up.
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <thread>

#include "angioforce/runtime/live.hpp"

namespace af::test {

inline Branch make_branch(std::string name, std::vector<Vec3> pts, double radius, int parent,
                          double parent_arc) {
  Branch b;
  b.name = std::move(name);
  b.points = std::move(pts);
  b.radius.assign(b.points.size(), radius);
  b.wall_thickness.assign(b.points.size(), 0.4e-3);
  b.parent_index = parent;
  b.parent_arc_length = parent_arc;
  b.flow_rate = 1e-5;
  return b;
}

/// Procedural arch in the patient frame x = left, y = posterior, z = superior [m].
inline CenterlineTree make_fake_arch() {
  CenterlineTree t;
  std::vector<Vec3> trunk;
  for (int i = 0; i <= 20; ++i) {  // right femoral / iliac up to the bifurcation
    const double u = i / 20.0;
    trunk.emplace_back(-0.045 * (1 - u) * (1 - u), 0.01 * u, -0.34 + 0.20 * u);
  }
  for (int i = 1; i <= 26; ++i) {  // abdominal and descending thoracic aorta
    const double u = i / 26.0;
    trunk.emplace_back(0.012 * u, 0.01 + 0.02 * u, -0.14 + 0.26 * u);
  }
  const Vec3 top = trunk.back();
  t.branches.push_back(make_branch("iliac-descending-aorta", trunk, 6e-3, -1, 0));
  // arch: half circle from the descending aorta (left, posterior) over to the ascending aorta
  std::vector<Vec3> arch;
  const Vec3 c = top + Vec3(-0.022, -0.022, 0.0);
  const Vec3 u = (top - c).normalized();
  for (int i = 0; i <= 24; ++i) {
    const double th = M_PI * i / 24.0;
    arch.push_back(c + 0.031 * (std::cos(th) * u + std::sin(th) * Vec3::UnitZ()));
  }
  for (int i = 1; i <= 6; ++i) arch.push_back(arch.back() + Vec3(0.0, -0.002, -0.008));
  double trunk_len = 0;
  for (std::size_t i = 1; i < trunk.size(); ++i) trunk_len += (trunk[i] - trunk[i - 1]).norm();
  t.branches.push_back(make_branch("aortic-arch", arch, 12e-3, 0, trunk_len));
  const char* names[] = {"left-subclavian", "left-common-carotid", "brachiocephalic"};
  const int at[] = {6, 9, 13};
  for (int k = 0; k < 3; ++k) {
    std::vector<Vec3> v;
    const Vec3 s = arch[static_cast<std::size_t>(at[k])];
    for (int i = 0; i <= 10; ++i)
      v.push_back(s + Vec3((k == 0 ? 0.004 : k == 2 ? -0.004 : 0.0) * i, 0.0, 0.007 * i));
    t.branches.push_back(make_branch(names[k], v, k == 1 ? 3.5e-3 : 4.5e-3, 1, 0.01 * at[k]));
  }
  return t;
}

inline CenterlineTree make_fake_straight() {
  CenterlineTree t;
  std::vector<Vec3> v;
  for (int i = 0; i <= 20; ++i) v.emplace_back(0.0, 0.0, -0.1 + 0.01 * i);
  t.branches.push_back(make_branch("straight", v, 4e-3, -1, 0));
  return t;
}

class FakeLiveSession final : public LiveSession {
 public:
  mutable std::atomic<std::uint64_t> n_read_snapshot{0}, n_scene{0}, n_post{0}, n_metrics{0},
      n_scenario_names{0};
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<double> worst_gap_s{0.0};  // [s] longest interval between two loop ticks

  explicit FakeLiveSession(bool run_loop = true) {
    load("aortic-arch");
    if (run_loop) loop_ = std::thread([this] { run(); });
  }
  ~FakeLiveSession() override {
    quit_ = true;
    if (loop_.joinable()) loop_.join();
  }

  bool read_snapshot(Snapshot& out) const override {
    ++n_read_snapshot;
    std::lock_guard lock(mu_);
    if (!published_) return false;
    out = snap_;
    return true;
  }
  std::shared_ptr<const SceneInfo> scene() const override {
    ++n_scene;
    std::lock_guard lock(mu_);
    return scene_;
  }
  bool post(const UiCommand& command) override {
    ++n_post;
    std::lock_guard lock(mu_);
    if (queue_.size() >= 64) return false;
    queue_.push_back(command);
    posted_.push_back(command);
    return true;
  }
  SessionMetrics metrics() const override {
    ++n_metrics;
    std::lock_guard lock(mu_);
    return metrics_;
  }
  std::vector<std::string> scenario_names() const override {
    ++n_scenario_names;
    return {"aortic-arch", "straight"};
  }
  /// Every command posted so far (for tests).
  std::vector<UiCommand> posted() const {
    std::lock_guard lock(mu_);
    return {posted_.begin(), posted_.end()};
  }
  /// Runs `n` ticks synchronously (for tests without the loop thread).
  void tick_n(int n) {
    for (int i = 0; i < n; ++i) tick(1e-3);
  }

 private:
  void load(const std::string& name) {
    auto s = std::make_shared<SceneInfo>();
    s->generation = ++generation_;
    s->scenario_name = name;
    s->device_name = "virtual";
    s->instrument_radius = 0.45e-3;
    s->centerline = name == "straight" ? make_fake_straight() : make_fake_arch();
    // the rod's path: the root branch then (for the arch) the arch
    path_.clear();
    path_branch_.clear();
    path_arc_.clear();
    const auto& br = s->centerline.branches;
    for (std::size_t b = 0; b < std::min<std::size_t>(br.size(), 2); ++b) {
      double arc = 0;
      for (std::size_t i = (b == 0 ? 0 : 1); i < br[b].points.size(); ++i) {
        if (i > 0) arc += (br[b].points[i] - br[b].points[i - 1]).norm();
        path_.push_back(br[b].points[i]);
        path_branch_.push_back(static_cast<int>(b));
        path_arc_.push_back(arc);
      }
    }
    scene_ = std::move(s);
    insertion_ = 0.0;
    rotation_ = 0.0;
    t_ = 0.0;
    metrics_ = {};
    prev_tip_ = path_.front();
    prev_contacts_ = 0;
  }

  // position at arc length `s` along the path (straight extension before its start)
  Vec3 along(double s, int& branch, double& arc) const {
    if (s <= 0) {
      const Vec3 d = (path_[1] - path_[0]).normalized();
      branch = -1;
      arc = 0;
      return path_[0] + s * d;
    }
    for (std::size_t i = 1; i < path_.size(); ++i) {
      const double seg = (path_[i] - path_[i - 1]).norm();
      if (s <= seg) {
        branch = path_branch_[i];
        arc = (path_branch_[i - 1] == branch ? path_arc_[i - 1] : 0.0) + s;
        return path_[i - 1] + (s / seg) * (path_[i] - path_[i - 1]);
      }
      s -= seg;
    }
    branch = path_branch_.back();
    arc = path_arc_.back();
    return path_.back();
  }

  void tick(double dt) {
    std::lock_guard lock(mu_);
    // commands
    while (!queue_.empty()) {
      const UiCommand c = queue_.front();
      queue_.pop_front();
      using T = UiCommand::Type;
      if (c.type == T::kKeys) keys_ = c;
      if (c.type == T::kPause && run_ == RunState::kRunning) run_ = RunState::kPaused;
      if (c.type == T::kStart && run_ == RunState::kPaused) run_ = RunState::kRunning;
      if (c.type == T::kStop) run_ = RunState::kStopped;
      if (c.type == T::kReset) load(scene_->scenario_name);
      if (c.type == T::kScenario) load(c.scenario.data());
      // as the runtime: the view's imaging totals for the current scene only
      if (c.type == T::kImaging && c.generation == scene_->generation) metrics_.imaging = c.imaging;
    }
    if (run_ != RunState::kRunning) {
      // paused or stopped: still publish what changed (run state, a new scene)
      snap_.run = run_;
      snap_.scene_generation = scene_->generation;
      snap_.tick = ++tick_count_;
      return;
    }

    // motion from the held keys: 20 mm/s, 1 rad/s
    const double speed = (keys_.push ? 0.02 : 0.0) - (keys_.pull ? 0.02 : 0.0);
    insertion_ = std::max(0.0, insertion_ + speed * dt);
    rotation_ += ((keys_.rotate_ccw ? 1.0 : 0.0) - (keys_.rotate_cw ? 1.0 : 0.0)) * dt;
    t_ += dt;

    // nodes along the path; contact where the path bends
    const int n = 120;
    const double h = 0.9 / (n - 1);
    int contacts = 0;
    double fc_sum = 0;
    int tip_branch = -1;
    double tip_arc = 0;
    for (int i = 0; i < n; ++i) {
      int b = -1;
      double arc = 0;
      const Vec3 p = along(insertion_ - (n - 1 - i) * h, b, arc);
      snap_.x[static_cast<std::size_t>(i)] = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                                              static_cast<float>(p.z())};
      float f = 0.0f;
      if (b == 1) f = static_cast<float>(0.04 + 0.4 * std::abs(std::sin(arc * 40.0)) * insertion_);
      snap_.contact_force[static_cast<std::size_t>(i)] = f;
      if (f > 0) {
        ++contacts;
        fc_sum += f;
      }
      if (i == n - 1) {
        tip_branch = b;
        tip_arc = arc;
      }
    }
    snap_.n_nodes = n;
    const Vec3 tip(snap_.x[n - 1][0], snap_.x[n - 1][1], snap_.x[n - 1][2]);

    // forces and report
    StepReport& r = snap_.report;
    r.t = t_;
    r.insertion = insertion_;
    r.rotation = rotation_;
    r.p_tip = tip;
    r.f_collision = 0.3 * fc_sum;
    r.f_friction = 0.1 * fc_sum + 0.01 * std::abs(speed) * 10;
    r.f_blood = 0.004;
    r.f_viscous = 0.2 * speed;
    r.f_sum = r.f_collision + r.f_friction + r.f_blood + r.f_viscous;
    r.f_fused = 0.856 * r.f_collision + 0.144 * r.f_friction;
    r.f_proximal = r.f_fused + 0.02 * std::sin(t_ * 3.0);
    r.torque_proximal = 1e-4 * rotation_;
    r.contacts = contacts;
    r.max_deformation = 1e-4 * contacts;
    r.events = r.max_deformation > 3e-3 ? kEventExcessiveDeformation : 0u;
    snap_.tick = ++tick_count_;
    snap_.t = t_;
    snap_.scene_generation = scene_->generation;
    snap_.insertion_speed = speed;
    snap_.tip_branch_index = tip_branch;
    snap_.tip_arc_length = tip_arc;
    snap_.weights = {0.856, 0.144, 0.0, 0.0};
    snap_.force_command = r.f_proximal;
    snap_.link = LinkState::kVirtual;
    snap_.run = run_;
    snap_.force_threshold = 0.5;
    snap_.force_warning = std::abs(r.f_proximal) > snap_.force_threshold;
    snap_.telemetry.ticks = tick_count_;
    snap_.telemetry.period_p50 = 1e-3;
    snap_.telemetry.period_p99 = 1.02e-3;
    snap_.telemetry.compute_p99 = 0.12e-3;
    published_ = true;

    // metrics
    metrics_.procedure_time += dt;
    metrics_.tip_path_length += (tip - prev_tip_).norm();
    metrics_.max_proximal_force = std::max(metrics_.max_proximal_force, std::abs(r.f_proximal));
    const double k = metrics_.procedure_time > 0 ? dt / metrics_.procedure_time : 1.0;
    metrics_.mean_proximal_force += k * (std::abs(r.f_proximal) - metrics_.mean_proximal_force);
    if (snap_.force_warning) metrics_.time_above_threshold += dt;
    if (contacts > 0 && prev_contacts_ == 0) ++metrics_.wall_contacts;
    prev_tip_ = tip;
    prev_contacts_ = contacts;
  }

  void run() {
    using Clock = std::chrono::steady_clock;
    auto next = Clock::now();
    auto last = next;
    while (!quit_) {
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
      const auto now = Clock::now();
      const double gap = std::chrono::duration<double>(now - last).count();
      if (ticks > 0 && gap > worst_gap_s) worst_gap_s = gap;
      last = now;
      tick(1e-3);
      ++ticks;
    }
  }

  mutable std::mutex mu_;
  std::thread loop_;
  std::atomic<bool> quit_{false};
  Snapshot snap_;
  bool published_ = false;
  std::shared_ptr<const SceneInfo> scene_;
  SessionMetrics metrics_;
  std::deque<UiCommand> queue_;
  std::deque<UiCommand> posted_;
  UiCommand keys_{};
  RunState run_ = RunState::kRunning;
  std::uint64_t generation_ = 0;
  std::uint64_t tick_count_ = 0;
  std::vector<Vec3> path_;
  std::vector<int> path_branch_;
  std::vector<double> path_arc_;
  double insertion_ = 0, rotation_ = 0, t_ = 0;
  Vec3 prev_tip_ = Vec3::Zero();
  int prev_contacts_ = 0;
};

}  // namespace af::test
