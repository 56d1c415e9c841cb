#pragma once
/// The C++ side of the Python package (docs/embedding.md, "Python"): one simulation (Engine), the
/// navigation task on it (NavTask) and K tasks stepped by a thread pool (NavBatch). No Python
/// types here, so that the batch runs with the GIL released.

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/motion.hpp"
#include "angioforce/sim/model.hpp"

namespace af::python {

/// One engine instance: the scenario as loaded, its model, the dynamic state and the scratch
/// workspace. Node buffers are allocated once, so a view of `state().x` stays valid for the
/// Engine's life (reset copies into them).
class Engine {
 public:
  /// Loads a built-in scenario or a file with `key.path=value` overrides (throws InputError).
  Engine(const std::string& scenario, const std::vector<std::string>& overrides);

  /// Back to the initial state (tip at the access point, t = 0), buffers kept.
  void reset();
  /// Copies `s` into the state buffers (same model; sizes checked by the caller).
  void assign_state(const State& s);
  /// One step of dt with the input [m], [rad]; noexcept like af::step.
  void step(double insertion, double rotation) noexcept;
  /// Plays `traj` and returns every step's report. From the initial state this is exactly
  /// af::simulate (the rod is fed to a non-zero start first, time starts at traj.t.front());
  /// otherwise it continues from the current time up to the trajectory's end. Throws
  /// InputError for an empty or malformed trajectory, or one that ends before the current time.
  std::vector<StepReport> run(const Trajectory& traj);

  const Scenario& scenario() const noexcept { return scenario_; }
  const Model& model() const noexcept { return model_; }
  const State& state() const noexcept { return state_; }
  State& state() noexcept { return state_; }
  Workspace& workspace() noexcept { return ws_; }

 private:
  Scenario scenario_;
  Model model_;
  State state_;
  Workspace ws_;
};

/// Settings of the navigation task (SI units; defaults in docs/embedding.md).
struct NavConfig {
  std::string target_branch = "brachiocephalic-trunk";  ///< branch name of the lumen's tree
  double target_depth = 0.02;           ///< [m] target point: this far into the target branch
  double target_tolerance = 0.005;      ///< [m] success: path distance to the target below this
  double control_dt = 0.012;            ///< [s] one env step (CathSim: 4 ms x 3 substeps = 83 Hz)
  double max_insertion_speed = 0.05;    ///< [m/s] action bound |v|
  double max_rotation_speed = kPi;      ///< [rad/s] action bound |w|
  double start_insertion = 0.0;         ///< [m] insertion at the start of an episode
  double start_insertion_jitter = 0.0;  ///< [m] + uniform [0, jitter) per reset
  double start_rotation_jitter = 0.0;   ///< [rad] uniform [-jitter, jitter) per reset
  double safe_force = 1.0;         ///< [N] wall force (f_collision) above which penalties apply
  double progress_reward = 100.0;  ///< [1/m] reward per metre of path progress
  double force_penalty = 1.0;      ///< [1/N] penalty per newton of peak wall force above safe
  double success_reward = 10.0;    ///< [-] bonus on reaching the target
  int max_episode_steps = 2000;    ///< truncation after this many env steps
};

/// Number of observation entries (see NavTask::observe).
constexpr int kObsSize = 15;
/// Number of per-step info values (see NavTask::info_values and kInfoNames).
constexpr int kInfoSize = 14;
/// Names of the info values, in order.
extern const char* const kInfoNames[kInfoSize];

/// Result of one env step.
struct NavStep {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
};

/// The navigation task on one Engine: the action is (insertion speed [m/s], rotation speed
/// [rad/s]); each env step holds it for control_dt (inputs ramp linearly over the substeps);
/// the reward is progress along the centerline path to the target minus penalties for wall
/// force above the safe limit (docs/embedding.md).
class NavTask {
 public:
  NavTask(const std::string& scenario, const std::vector<std::string>& overrides,
          const NavConfig& config);

  /// Starts an episode; `seed` >= 0 reseeds the task's generator first.
  void reset(std::int64_t seed);
  /// Applies `action` (clipped to the bounds) for control_dt.
  NavStep step(double insertion_speed, double rotation_speed) noexcept;
  /// Fills kObsSize values: tip - access (3) [m], tip direction (3), target - tip (3) [m],
  /// insertion [m], rotation [rad], path distance to the target [m], f_collision [N],
  /// f_proximal [N], torque_proximal [N m].
  void observe(double* obs) const noexcept;
  /// Fills kInfoSize values named by kInfoNames.
  void info_values(double* out) const noexcept;

  /// Path distance [m] along the centerline tree from (branch, arc) to the target point.
  double path_distance(int branch, double arc) const noexcept;
  double distance() const noexcept { return distance_; }
  int tip_branch() const noexcept { return tip_branch_; }
  int target_index() const noexcept { return target_; }
  int episode_steps() const noexcept { return episode_steps_; }
  const NavConfig& config() const noexcept { return config_; }
  const Engine& engine() const noexcept { return engine_; }
  Engine& engine() noexcept { return engine_; }
  /// Observation bounds (kObsSize each).
  void observation_bounds(double* lo, double* hi) const noexcept;

 private:
  void locate_tip() noexcept;
  double uniform() noexcept;  // [0, 1)

  Engine engine_;
  NavConfig config_;
  State start_state_;  // after feeding to start_insertion, computed once
  int target_ = -1;
  Vec3 target_point_ = Vec3::Zero();
  double max_insertion_ = 0.0;  // [m]
  std::mt19937_64 rng_;
  std::int32_t tip_hint_ = -1;
  int tip_branch_ = 0;
  double tip_arc_ = 0.0;
  double distance_ = 0.0;         // [m]
  double peak_wall_force_ = 0.0;  // [N] over the last env step
  double last_reward_ = 0.0;
  bool success_ = false;
  int episode_steps_ = 0;
};

/// A fixed pool of worker threads running an index loop; the caller's thread takes part. Not for
/// the haptic path (it uses a mutex and condition variables).
class ThreadPool {
 public:
  explicit ThreadPool(int n_threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  /// Calls fn(i) for i in [0, n), spread over the threads; returns when all are done.
  void parallel_for(int n, const std::function<void(int)>& fn);
  int n_threads() const noexcept { return static_cast<int>(workers_.size()) + 1; }

 private:
  void work();
  void drain();
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(int)>* fn_ = nullptr;
  int n_ = 0;
  int next_ = 0;
  int busy_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
};

/// K copies of one task (built once, then copied), stepped together by a ThreadPool. Episodes
/// that end are reset in the same step (the final observation is kept, gymnasium's vector
/// convention).
class NavBatch {
 public:
  NavBatch(const std::string& scenario, const std::vector<std::string>& overrides,
           const NavConfig& config, int k, int n_threads);
  int size() const noexcept { return static_cast<int>(tasks_.size()); }
  int n_threads() const noexcept { return pool_.n_threads(); }
  /// Resets all; task i is seeded with seed + i when seed >= 0. obs: size() * kObsSize.
  void reset(std::int64_t seed, double* obs);
  /// actions: size() * 2; writes obs (size() * kObsSize), final_obs (same, valid where done),
  /// reward, terminated, truncated (size() each) and info (size() * kInfoSize).
  void step(const double* actions, double* obs, double* final_obs, double* reward, bool* terminated,
            bool* truncated, double* info);
  const NavTask& task(int i) const { return tasks_.at(static_cast<std::size_t>(i)); }

 private:
  std::vector<NavTask> tasks_;
  ThreadPool pool_;
};

}  // namespace af::python
