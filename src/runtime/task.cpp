// TaskTracker: task state, milestones, wall-force exceedances, buckling/prolapse and the hand's
// path (docs/training-view.md "Session metrics", docs/scenario.md "task").
#include "angioforce/runtime/task.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace af {

namespace {
void copy_name(std::array<char, kMaxNameBytes>& out, const std::string& name) {
  const std::size_t n = std::min(name.size(), out.size() - 1);
  std::memcpy(out.data(), name.data(), n);
  out[n] = '\0';
}
}  // namespace

TaskTracker::TaskTracker(const std::optional<TaskSpec>& task, const CenterlineTree& tree,
                         double wall_force_limit, TipEventRules rules)
    : task_(task), rules_(rules) {
  const int nb = static_cast<int>(tree.branches.size());
  if (!(rules_.window > 0 && rules_.sample_every > 0 &&
        rules_.window / rules_.sample_every < kRing - 1 && rules_.buckle_ratio >= 0 &&
        rules_.recover_ratio >= rules_.buckle_ratio && rules_.prolapse_drop > 0))
    throw std::invalid_argument("task: tip event rules out of range");
  // depth of each branch's first point: the parent's depth at the junction (parents may come
  // after their children in the list, so resolve recursively with a guard against cycles)
  offset_.assign(static_cast<std::size_t>(nb), kTaskNaN);
  for (int b = 0; b < nb; ++b) {
    std::vector<int> chain;
    int k = b;
    while (k >= 0 && std::isnan(offset_[static_cast<std::size_t>(k)]) &&
           static_cast<int>(chain.size()) <= nb) {
      chain.push_back(k);
      k = tree.branches[static_cast<std::size_t>(k)].parent_index;
    }
    if (static_cast<int>(chain.size()) > nb)
      throw std::invalid_argument("task: the centerline's parents form a cycle");
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const Branch& br = tree.branches[static_cast<std::size_t>(*it)];
      offset_[static_cast<std::size_t>(*it)] =
          br.parent_index < 0
              ? 0.0
              : offset_[static_cast<std::size_t>(br.parent_index)] + br.parent_arc_length;
    }
  }
  m_.wall_force_limit = task_ ? task_->wall_force_limit : wall_force_limit;
  if (!task_) return;
  const int t = task_->target_branch_index;
  if (t < 0 || t >= nb) throw std::invalid_argument("task: target branch index out of range");
  m_.state = TaskState::kInProgress;
  target_depth_ = offset_[static_cast<std::size_t>(t)] + task_->target_depth;
  // milestones: the target's ancestors, root first
  std::vector<int> path;
  for (int k = t; k >= 0 && static_cast<int>(path.size()) <= nb;
       k = tree.branches[static_cast<std::size_t>(k)].parent_index)
    path.push_back(k);
  std::reverse(path.begin(), path.end());
  if (path.size() > static_cast<std::size_t>(kMaxMilestones))  // keep the last ones
    path.erase(path.begin(), path.end() - kMaxMilestones);
  m_.n_milestones = static_cast<int>(path.size());
  for (std::size_t i = 0; i < path.size(); ++i) {
    m_.milestones[i].branch_index = path[i];
    copy_name(m_.milestones[i].name, tree.branches[static_cast<std::size_t>(path[i])].name);
  }
}

double TaskTracker::calc_depth(int branch, double arc_length) const noexcept {
  if (branch < 0 || branch >= static_cast<int>(offset_.size()) || !std::isfinite(arc_length))
    return kTaskNaN;
  return offset_[static_cast<std::size_t>(branch)] + arc_length;
}

void TaskTracker::update(const TaskSample& s) noexcept {
  if (!(s.dt > 0) || !std::isfinite(s.dt)) return;
  time_ += s.dt;
  // the hand's path
  if (std::isfinite(s.insertion) && std::isfinite(s.rotation)) {
    if (have_prev_) {
      m_.insertion_path_length += std::abs(s.insertion - prev_insertion_);
      m_.total_rotation += std::abs(s.rotation - prev_rotation_);
    }
    prev_insertion_ = s.insertion;
    prev_rotation_ = s.rotation;
    have_prev_ = true;
  }
  const double depth = calc_depth(s.tip_branch, s.tip_arc_length);
  m_.tip_depth = depth;
  update_task(s);
  update_wall(s);
  update_tip_events(s, depth);
}

// success: the tip on the target branch within tolerance of the depth for hold_time; time-out
void TaskTracker::update_task(const TaskSample& s) noexcept {
  if (!task_) return;
  const TaskSpec& t = *task_;
  const bool final = m_.state == TaskState::kSucceeded || m_.state == TaskState::kTimedOut;
  if (!final) {
    for (int i = 0; i < m_.n_milestones; ++i) {
      Milestone& ms = m_.milestones[static_cast<std::size_t>(i)];
      if (ms.branch_index == s.tip_branch && std::isnan(ms.time)) ms.time = time_;
    }
  }
  const bool in_zone = s.tip_branch == t.target_branch_index &&
                       std::abs(s.tip_arc_length - t.target_depth) <= t.tolerance;
  const double depth = m_.tip_depth;
  m_.distance_to_target =
      in_zone ? 0.0
              : (std::isfinite(depth) ? std::max(0.0, std::abs(target_depth_ - depth) - t.tolerance)
                                      : kTaskNaN);
  if (final) return;
  if (in_zone) {
    m_.time_in_target += s.dt;
    m_.state = TaskState::kInTarget;
    // (1e-9 s: hold_time / dt steps of dt add up to slightly less than hold_time)
    if (m_.time_in_target >= t.hold_time - 1e-9) {
      m_.state = TaskState::kSucceeded;
      m_.completed_at = time_;
      m_.time_to_target = time_ - m_.time_in_target;
      return;
    }
  } else {
    m_.time_in_target = 0.0;
    m_.state = TaskState::kInProgress;
  }
  if (time_ >= t.time_allowed - 1e-9) m_.state = TaskState::kTimedOut;
}

// exceedances: intervals with the largest contact force above the limit
void TaskTracker::update_wall(const TaskSample& s) noexcept {
  const double f = s.max_wall_force;
  if (!std::isfinite(f)) return;
  m_.peak_wall_force = std::max(m_.peak_wall_force, f);
  const bool above = f > m_.wall_force_limit;
  if (above && !in_exceedance_) {
    ++m_.exceedances;
    if (m_.n_spots < kMaxExceedanceSpots) {
      ExceedanceSpot& sp = m_.spots[static_cast<std::size_t>(m_.n_spots++)];
      sp = ExceedanceSpot{};
      sp.start_time = time_ - s.dt;
    }
  }
  in_exceedance_ = above;
  if (!above) return;
  m_.exceedance_time += s.dt;
  // the open spot (the last one, unless the list is full and this is a later exceedance)
  if (m_.n_spots == 0 || m_.exceedances > static_cast<std::uint64_t>(m_.n_spots)) return;
  ExceedanceSpot& sp = m_.spots[static_cast<std::size_t>(m_.n_spots - 1)];
  sp.duration += s.dt;
  if (f > sp.peak_force) {
    sp.peak_force = f;
    sp.position = {s.max_wall_force_at.x(), s.max_wall_force_at.y(), s.max_wall_force_at.z()};
    sp.branch_index = s.max_wall_force_branch;
    sp.arc_length = s.max_wall_force_arc_length;
  }
}

// buckling / prolapse over the last `window` of hand advance (docs/training-view.md)
void TaskTracker::update_tip_events(const TaskSample& s, double depth) noexcept {
  const bool usable = std::isfinite(depth) && std::isfinite(s.insertion);
  const int last = (ring_head_ + kRing - 1) % kRing;
  // a pull-back or the tip in the sheath restarts the window
  if (!usable || (ring_n_ > 0 &&
                  s.insertion < ring_[static_cast<std::size_t>(last)][0] - rules_.sample_every)) {
    ring_n_ = 0;
    in_buckle_ = in_prolapse_ = false;
    if (!usable) return;
  }
  if (ring_n_ > 0 && s.insertion < ring_[static_cast<std::size_t>(last)][0] + rules_.sample_every)
    return;
  ring_[static_cast<std::size_t>(ring_head_)] = {s.insertion, depth};
  ring_head_ = (ring_head_ + 1) % kRing;
  ring_n_ = std::min(ring_n_ + 1, kRing);
  // over the samples of the last `window` of hand advance: the deepest tip, and the sample at
  // least `window` back (the reference of the tip's advance)
  int k = -1;
  double deepest = depth;
  for (int i = 1; i < ring_n_; ++i) {
    const int idx = (ring_head_ + kRing - 1 - i) % kRing;
    const auto& r = ring_[static_cast<std::size_t>(idx)];
    deepest = std::max(deepest, r[1]);
    if (s.insertion - r[0] >= rules_.window - 1e-12) {
      k = idx;
      break;
    }
  }
  const double drop = deepest - depth;  // [m] how far the tip fell back
  const bool prolapse = drop >= rules_.prolapse_drop;
  if (prolapse && !in_prolapse_) add_tip_event(TipEventKind::kProlapse, s, 0.0, -drop);
  in_prolapse_ = prolapse || (in_prolapse_ && drop >= 0.5 * rules_.prolapse_drop);
  if (k < 0) return;
  const double hand = s.insertion - ring_[static_cast<std::size_t>(k)][0];
  const double tip = depth - ring_[static_cast<std::size_t>(k)][1];
  const bool buckle = !in_prolapse_ && tip < rules_.buckle_ratio * hand;
  if (buckle && !in_buckle_) add_tip_event(TipEventKind::kBuckling, s, hand, tip);
  in_buckle_ = buckle || (in_buckle_ && !in_prolapse_ && tip < rules_.recover_ratio * hand);
}

void TaskTracker::add_tip_event(TipEventKind kind, const TaskSample& s, double hand,
                                double tip) noexcept {
  (kind == TipEventKind::kBuckling ? m_.buckling_events : m_.prolapse_events) += 1;
  if (m_.n_tip_events >= kMaxTipEvents) return;
  TipEvent& e = m_.tip_events[static_cast<std::size_t>(m_.n_tip_events++)];
  e.kind = kind;
  e.time = time_;
  e.position = {s.tip.x(), s.tip.y(), s.tip.z()};
  e.branch_index = s.tip_branch;
  e.arc_length = s.tip_arc_length;
  e.hand_advance = hand;
  e.tip_advance = tip;
}

}  // namespace af
