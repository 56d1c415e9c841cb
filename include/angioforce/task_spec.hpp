#pragma once
/// A training task of a scenario (docs/scenario.md "task"): reach a depth in a named centerline
/// branch within a time, without pressing on the wall harder than a limit. Header-only, below
/// the modules that read it (io) and run it (runtime).

#include <string>

namespace af {

struct TaskSpec {
  std::string name;               ///< label shown on the page (default: "Reach <branch>")
  std::string description;        ///< one line for the trainee (may be empty)
  std::string target_branch;      ///< name of a centerline branch of the scenario's vessel
  int target_branch_index = -1;   ///< its index in Lumen::centerline().branches
  double target_depth = 0.03;     ///< [m] arc length into the branch from its first point
  double tolerance = 0.01;        ///< [m] the target is depth +- tolerance on that branch
  double time_allowed = 300.0;    ///< [s] of running time, then the task has timed out
  double wall_force_limit = 0.5;  ///< [N] largest contact force on the wall at any node
  double hold_time = 1.0;         ///< [s] the tip must stay in the target this long
};

}  // namespace af
