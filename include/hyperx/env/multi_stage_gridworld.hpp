// Multi-Stage GridWorld (HyperX paper, Sec. 5.2 and appendix C.1.2; the reference "RoomNavi-v0").
//
// Three 3x3 rooms in a row joined by corridors of length 3. Goal G1 is a corner of the middle
// room, G2 a corner of the room on G1's side, G3 another corner of the middle room. Each goal
// pays only once the previous one has been reached in the same episode, so the agent must
// find G1, then G2 in the side room, then come back for G3.
#pragma once

#include <array>
#include <cstdlib>

#include "hyperx/core/error.hpp"
#include "hyperx/env/environment.hpp"

namespace hyperx::env {

class MultiStageGridWorld {
 public:
  using Action = Index;
  /// The registration uses its own step counter, not gym's TimeLimit: no bad transitions.
  static constexpr bool truncates_at_horizon = false;
  /// A step is a few arithmetic operations: VecEnv steps the copies on one thread.
  static constexpr bool parallel_steps = false;

  enum Move : Index { NoOp = 0, Up = 1, Right = 2, Down = 3, Left = 4 };

  struct Options {
    Index max_episode_steps = 50;
  };

  static constexpr int room_size = 3;  ///< cells per side of a room
  static constexpr int corridor_len = 3;
  static constexpr int half = (room_size - 1) / 2;  ///< 1: a room spans centre +- 1
  /// x of the side rooms' centres: +-(corridor + 2 * half + 1) = +-6.
  static constexpr int side_centre = corridor_len + 2 * half + 1;
  static constexpr int x_extent = corridor_len + room_size + half;  ///< x in [-7, 7]

  using Cell = std::array<int, 2>;
  /// Corner slots, in the reference's order.
  static constexpr std::array<Cell, 4> middle_corners{
      {{-half, half}, {-half, -half}, {half, half}, {half, -half}}};
  static constexpr std::array<Cell, 4> left_corners{{{-side_centre - half, half},
                                                     {-side_centre - half, -half},
                                                     {-side_centre + half, half},
                                                     {-side_centre + half, -half}}};
  static constexpr std::array<Cell, 4> right_corners{{{side_centre - half, half},
                                                      {side_centre - half, -half},
                                                      {side_centre + half, half},
                                                      {side_centre + half, -half}}};

  MultiStageGridWorld() : MultiStageGridWorld(Options{}) {}
  explicit MultiStageGridWorld(Options options) : options_(options) {
    detail::require_positive("MultiStageGridWorld: max_episode_steps", options.max_episode_steps);
    set_task(task_from_slots(0, 0, 1));
    reset();
  }

  [[nodiscard]] Box observation_space() const {
    return Box(Vector<double>{{-double(x_extent), -double(half)}},
               Vector<double>{{double(x_extent), double(half)}});
  }
  [[nodiscard]] Discrete action_space() const { return Discrete(5); }
  [[nodiscard]] Index max_episode_steps() const { return options_.max_episode_steps; }
  [[nodiscard]] Index task_dim() const { return 6; }

  /// 4 x 4 x 4 goal slots, as the reference counts them; 48 are valid tasks (G3 != G1).
  [[nodiscard]] Index num_tasks() const { return 64; }
  /// slot(G1) * 16 + slot(G2) * 4 + slot(G3), each slot the corner's index in its room.
  [[nodiscard]] Index task_id() const { return slots_[0] * 16 + slots_[1] * 4 + slots_[2]; }

  /// G1 uniform over the middle corners, G2 uniform over the corners of the room on G1's side,
  /// G3 uniform over the middle corners other than G1.
  void sample_task(Rng& rng, Vector<double>& task) const {
    const Index g1 = static_cast<Index>(rng.below(4));
    const Index g2 = static_cast<Index>(rng.below(4));
    Index g3 = static_cast<Index>(rng.below(3));
    if (g3 >= g1) ++g3;  // uniform over the three corners that are not G1
    task_from_slots(g1, g2, g3, task);
  }
  Vector<double> sample_task(Rng& rng) const { return sampled_task(*this, rng); }

  /// (G1, G2, G3) as the task vector (g1x, g1y, g2x, g2y, g3x, g3y).
  static Vector<double> task_from_slots(Index g1, Index g2, Index g3) {
    Vector<double> task;
    task_from_slots(g1, g2, g3, task);
    return task;
  }
  static void task_from_slots(Index g1, Index g2, Index g3, Vector<double>& task) {
    detail::require(g1 >= 0 && g1 < 4 && g2 >= 0 && g2 < 4 && g3 >= 0 && g3 < 4,
                    "MultiStageGridWorld::task_from_slots: slots must be in [0, 4), got (", g1,
                    ", ", g2, ", ", g3, ")");
    const Cell& a = middle_corners[std::size_t(g1)];
    const Cell& b = (a[0] < 0 ? left_corners : right_corners)[std::size_t(g2)];
    const Cell& c = middle_corners[std::size_t(g3)];
    task.resize(6);
    task << double(a[0]), double(a[1]), double(b[0]), double(b[1]), double(c[0]), double(c[1]);
  }

  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 6,
                    "MultiStageGridWorld::set_task: expected 6 numbers (G1, G2, G3), got ",
                    task.size());
    const Index g1 = slot_of(middle_corners, task(0), task(1));
    detail::require(g1 >= 0, "MultiStageGridWorld::set_task: G1 = (", task(0), ", ", task(1),
                    ") is not a corner of the middle room");
    const auto& side = middle_corners[std::size_t(g1)][0] < 0 ? left_corners : right_corners;
    const Index g2 = slot_of(side, task(2), task(3));
    detail::require(g2 >= 0, "MultiStageGridWorld::set_task: G2 = (", task(2), ", ", task(3),
                    ") is not a corner of the room on G1's side");
    const Index g3 = slot_of(middle_corners, task(4), task(5));
    detail::require(g3 >= 0 && g3 != g1, "MultiStageGridWorld::set_task: G3 = (", task(4), ", ",
                    task(5), ") must be a corner of the middle room other than G1");
    task_ = task;
    slots_ = {g1, g2, g3};
  }
  [[nodiscard]] const Vector<double>& task() const { return task_; }

  /// Start in the centre of the middle room; no goal reached yet.
  void reset(Vector<double>& observation) {
    steps_ = 0;
    cell_ = {0, 0};
    reached_ = {false, false, false};
    observe(observation);
  }
  Vector<double> reset() { return first_observation(*this); }

  /// Moves (walls block; corridors allow only left/right), then pays: 1 on G1 (always), 10 on
  /// G2 once G1 was reached, 100 on G3 once G2 was reached, -0.1 otherwise. Success: G3 reached.
  void step(const Action& action, StepResult& out) {
    detail::require(action >= 0 && action < 5, "MultiStageGridWorld::step: action ", action,
                    " is outside {0 (no-op), 1 (up), 2 (right), 3 (down), 4 (left)}");
    cell_ = transition(cell_, action);
    double reward = -0.1;
    if (at(0)) {
      reached_[0] = true;
      reward = 1.0;
    } else if (reached_[0] && at(1)) {
      reached_[1] = true;
      reward = 10.0;
    } else if (reached_[1] && at(2)) {
      reached_[2] = true;
      reward = 100.0;
    }
    ++steps_;
    observe(out.observation);
    out.reward = reward;
    out.done = steps_ >= options_.max_episode_steps;
    out.info.task = task_;
    out.info.success = reached_[2];
    out.info.dense_reward.reset();
    out.info.sparse_reward.reset();
  }
  StepResult step(const Action& action) { return step_result(*this, action); }

  /// The cell reached from `cell` by `action` (the reference's state transition).
  [[nodiscard]] static Cell transition(Cell cell, Index action) {
    if (in_corridor(cell[0])) {  // up and down hit the corridor walls
      if (action == Right) ++cell[0];
      if (action == Left) --cell[0];
      return cell;
    }
    Cell next = cell;
    if (action == Up) ++next[1];
    if (action == Right) ++next[0];
    if (action == Down) --next[1];
    if (action == Left) --next[0];
    if (in_corridor(next[0])) return next[1] == 0 ? next : cell;  // corridors open at y = 0
    const bool inside = std::abs(next[0]) <= x_extent && std::abs(next[1]) <= half;
    return inside ? next : cell;
  }

  [[nodiscard]] static bool in_corridor(int x) {
    return std::abs(x) >= half + 1 && std::abs(x) <= corridor_len + half;
  }

  [[nodiscard]] const Cell& cell() const { return cell_; }
  [[nodiscard]] const std::array<bool, 3>& reached() const { return reached_; }

  /// Saves or restores the task (its goal slots are recomputed and checked on loading) and the
  /// episode state; the options are the constructor's (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("task", task_);
    if constexpr (!Archive::saving) set_task(Vector<double>(task_));
    ar("cell", cell_);
    ar("reached", reached_);
    ar("steps", steps_);
  }

 private:
  template <class Corners>
  static Index slot_of(const Corners& corners, double x, double y) {
    for (std::size_t i = 0; i < corners.size(); ++i)
      if (corners[i][0] == x && corners[i][1] == y) return Index(i);
    return -1;
  }
  [[nodiscard]] bool at(int goal) const {
    return cell_[0] == task_(2 * goal) && cell_[1] == task_(2 * goal + 1);
  }
  void observe(Vector<double>& obs) const {
    obs.resize(2);
    obs << double(cell_[0]), double(cell_[1]);
  }

  Options options_;
  Vector<double> task_;
  std::array<Index, 3> slots_{};
  Cell cell_{0, 0};
  std::array<bool, 3> reached_{};
  Index steps_ = 0;
};

}  // namespace hyperx::env
