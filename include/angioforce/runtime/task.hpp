#pragma once
/// Task tracking and the procedure metrics of a training session (docs/training-view.md
/// "Session metrics", docs/scenario.md "task"): success (the tip held in the target), time-out,
/// milestones on the path from the access to the target, wall-force exceedances with where they
/// happened, tip buckling and prolapse events, the hand's path length and total rotation.
///
/// Driven by one TaskSample per running step, built from what the engine reports (the trace's
/// tip position and branch, the tip's arc length on that branch, the hand's input, the largest
/// contact force on the wall), so that it works the same for a live session and a recording.
///
///   af::TaskTracker tracker(scenario.task, lumen->centerline(), 0.5);  // off the haptic path
///   tracker.update(sample);            // every running step: no allocation, no exception
///   const af::TaskMetrics& m = tracker.metrics();

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "angioforce/math.hpp"
#include "angioforce/task_spec.hpp"
#include "angioforce/vessel/centerline.hpp"

namespace af {

/// "not yet" / "not available" of the task metrics
inline constexpr double kTaskNaN = std::numeric_limits<double>::quiet_NaN();

enum class TaskState : std::uint8_t {
  kNone = 0,        ///< the scenario has no task
  kInProgress = 1,  ///< running, the tip not in the target
  kInTarget = 2,    ///< the tip in the target, not yet for hold_time
  kSucceeded = 3,   ///< the tip stayed in the target for hold_time (final)
  kTimedOut = 4,    ///< time_allowed passed first (final)
};
/// "none", "in-progress", "in-target", "succeeded", "timed-out". Inline: the web layer names
/// the state without linking the runtime.
constexpr const char* task_state_name(TaskState s) noexcept {
  switch (s) {
    case TaskState::kNone:
      return "none";
    case TaskState::kInProgress:
      return "in-progress";
    case TaskState::kInTarget:
      return "in-target";
    case TaskState::kSucceeded:
      return "succeeded";
    case TaskState::kTimedOut:
      return "timed-out";
  }
  return "none";
}

constexpr int kMaxMilestones = 24;
constexpr int kMaxExceedanceSpots = 64;
constexpr int kMaxTipEvents = 32;
constexpr int kMaxNameBytes = 48;  ///< branch names are cut to 47 bytes

/// The first time the tip reached one branch of the path from the access to the target.
struct Milestone {
  int branch_index = -1;
  double time = kTaskNaN;  ///< [s] of running time; NaN: not reached yet
  std::array<char, kMaxNameBytes> name{};
};

/// One wall-force exceedance: an interval with the largest contact force above the limit.
struct ExceedanceSpot {
  double start_time = 0.0;           ///< [s] of running time at the onset
  double duration = 0.0;             ///< [s] so far (the spot may still be open)
  double peak_force = 0.0;           ///< [N] largest contact force during it
  std::array<double, 3> position{};  ///< [m] the wall contact at the peak (node position)
  int branch_index = -1;             ///< centerline branch of that contact
  double arc_length = 0.0;           ///< [m] along that branch
};

enum class TipEventKind : std::uint8_t { kBuckling = 0, kProlapse = 1 };

/// A buckling or prolapse onset (docs/training-view.md "Buckling and prolapse").
struct TipEvent {
  TipEventKind kind = TipEventKind::kBuckling;
  double time = 0.0;                 ///< [s] of running time
  std::array<double, 3> position{};  ///< [m] tip position
  int branch_index = -1;
  double arc_length = 0.0;  ///< [m]
  /// [m] buckling: insertion gained over the detection window (0 for a prolapse)
  double hand_advance = 0.0;
  /// [m] buckling: tip progress along the centerline over the same window; prolapse: minus
  /// the fall-back below the deepest point
  double tip_advance = 0.0;
};

/// Metrics beyond the session's basic ones; trivially copyable, fixed size.
struct TaskMetrics {
  // the task
  TaskState state = TaskState::kNone;
  double time_to_target = kTaskNaN;      ///< [s] start of the hold that succeeded; NaN: not yet
  double completed_at = kTaskNaN;        ///< [s] when success was declared (time_to_target + hold)
  double time_in_target = 0.0;           ///< [s] of the current stay in the target
  double tip_depth = kTaskNaN;           ///< [m] tip progress from the access along the centerline
  double distance_to_target = kTaskNaN;  ///< [m] along the centerline (0 in the target zone)
  int n_milestones = 0;
  std::array<Milestone, kMaxMilestones> milestones{};
  // wall force
  double wall_force_limit = 0.0;  ///< [N]
  double peak_wall_force = 0.0;   ///< [N] largest contact force of the whole session
  std::uint64_t exceedances = 0;  ///< onsets of a contact force above the limit
  double exceedance_time = 0.0;   ///< [s] total time above the limit
  int n_spots = 0;                ///< spots kept (the first kMaxExceedanceSpots)
  std::array<ExceedanceSpot, kMaxExceedanceSpots> spots{};
  // tip events
  std::uint64_t buckling_events = 0;
  std::uint64_t prolapse_events = 0;
  int n_tip_events = 0;  ///< events kept (the first kMaxTipEvents)
  std::array<TipEvent, kMaxTipEvents> tip_events{};
  // the hand
  double insertion_path_length = 0.0;  ///< [m] sum of |change of insertion|
  double total_rotation = 0.0;         ///< [rad] sum of |change of rotation|
};

/// What the tracker needs from one running step.
struct TaskSample {
  double dt = 0.0;                         ///< [s] step length
  double insertion = 0.0;                  ///< [m] hand input
  double rotation = 0.0;                   ///< [rad] hand input
  Vec3 tip = Vec3::Zero();                 ///< [m]
  int tip_branch = -1;                     ///< -1: in the sheath
  double tip_arc_length = 0.0;             ///< [m] along tip_branch
  double max_wall_force = 0.0;             ///< [N] largest contact normal force over the nodes
  Vec3 max_wall_force_at = Vec3::Zero();   ///< [m] the node where it acts
  int max_wall_force_branch = -1;          ///< its branch (-1: unknown)
  double max_wall_force_arc_length = 0.0;  ///< [m]
};

/// Buckling / prolapse detector settings (docs/training-view.md "Buckling and prolapse").
struct TipEventRules {
  double window = 0.010;        ///< [m] of hand advance the detector looks back over
  double sample_every = 0.001;  ///< [m] of hand advance between the window's samples
  double buckle_ratio = 0.25;   ///< buckling: tip advance below this share of the hand's
  double recover_ratio = 0.5;   ///< the event ends when the share is back above this
  /// [m] prolapse: the tip fell back at least this far below its deepest point within the
  /// window while the hand pushed
  double prolapse_drop = 0.003;
};

class TaskTracker {
 public:
  TaskTracker() = default;
  /// `task` may be empty (metrics only); its target_branch_index must name a branch of `tree`
  /// (the scenario reader checks it). `wall_force_limit` [N] is used when there is no task.
  /// Allocates; throws std::invalid_argument for a bad branch index or rules.
  TaskTracker(const std::optional<TaskSpec>& task, const CenterlineTree& tree,
              double wall_force_limit, TipEventRules rules = {});
  /// One running step; no allocation, no exception.
  void update(const TaskSample& s) noexcept;
  const TaskMetrics& metrics() const noexcept { return m_; }
  /// [m] progress along the centerline from the root's first point to (branch, arc length);
  /// NaN for branch -1.
  double calc_depth(int branch, double arc_length) const noexcept;

 private:
  void update_task(const TaskSample& s) noexcept;
  void update_wall(const TaskSample& s) noexcept;
  void update_tip_events(const TaskSample& s, double depth) noexcept;
  void add_tip_event(TipEventKind kind, const TaskSample& s, double hand, double tip) noexcept;

  std::optional<TaskSpec> task_;
  TipEventRules rules_;
  std::vector<double> offset_;      // [m] depth of each branch's first point
  double target_depth_ = kTaskNaN;  // [m] calc_depth of the target
  TaskMetrics m_;
  double time_ = 0.0;  // [s] running time
  bool have_prev_ = false;
  double prev_insertion_ = 0.0, prev_rotation_ = 0.0;
  bool in_exceedance_ = false;
  // the detector's window: (insertion, depth) every sample_every of hand advance
  static constexpr int kRing = 64;
  std::array<std::array<double, 2>, kRing> ring_{};
  int ring_n_ = 0, ring_head_ = 0;
  bool in_buckle_ = false, in_prolapse_ = false;
};

}  // namespace af
