// Pictures of the paper's environments with the agent's path drawn over them.
#pragma once

#include <algorithm>
#include <array>
#include <numbers>
#include <string>
#include <vector>

#include "hyperx/env/multi_stage_gridworld.hpp"
#include "hyperx/env/point_robot.hpp"
#include "hyperx/env/treasure_mountain.hpp"
#include "hyperx/viz/svg.hpp"

namespace hyperx::viz {

/// One colour per episode of a meta-episode.
inline const std::string& episode_colour(std::size_t episode) {
  static const std::array<std::string, 6> colours{"#1f5fd6", "#e0661b", "#2a9d3a",
                                                  "#b8329a", "#7a5230", "#555555"};
  return colours[episode % colours.size()];
}

inline Matrix<double> circle_points(double r, double from = 0, double to = 2 * std::numbers::pi,
                                    int n = 120) {
  Matrix<double> p(2, n + 1);
  for (int i = 0; i <= n; ++i) {
    const double a = from + (to - from) * i / n;
    p.col(i) << r * std::cos(a), r * std::sin(a);
  }
  return p;
}

/// The mountain (shaded rings, darker towards the top), the treasure circle, the treasure
/// and one path (2 x n positions) per episode.
inline Svg treasure_mountain_scene(const Vector<double>& treasure,
                                   const std::vector<Matrix<double>>& paths,
                                   const std::string& title = "") {
  Svg svg(-1.6, 1.6, -1.6, 1.6, 560);
  for (int ring = 5; ring >= 1; --ring)
    svg.circle(0, 0, 0.1 * ring, "#8a6d3b", "none", 1, 0.12 + 0.1 * (5 - ring));
  svg.circle(0, 0, env::TreasureMountain::hint_radius, "none", "#4a3a1f", 1.5);
  svg.polyline(circle_points(1.0), "#3fbf5f", 6, 0.35);
  svg.circle(treasure(0), treasure(1), env::TreasureMountain::treasure_radius, "#ffd54a", "#b38f00",
             1.5);
  svg.cross(treasure(0), treasure(1), 0.05, "black");
  for (std::size_t e = 0; e < paths.size(); ++e) {
    svg.polyline(paths[e], episode_colour(e), 2.5, 0.9);
    if (paths[e].cols() > 0) svg.circle(paths[e](0, 0), paths[e](1, 0), 0.03, episode_colour(e));
  }
  if (!title.empty()) svg.text(-1.55, 1.48, title);
  return svg;
}

/// The three rooms and corridors, goals G1..G3 (labelled), and one path per episode.
inline Svg gridworld_scene(const Vector<double>& task, const std::vector<Matrix<double>>& paths,
                           const std::string& title = "") {
  using G = env::MultiStageGridWorld;
  Svg svg(-G::x_extent - 1.0, G::x_extent + 1.0, -G::half - 1.2, G::half + 1.8, 900);
  for (int x = -G::x_extent; x <= G::x_extent; ++x)
    for (int y = -G::half; y <= G::half; ++y) {
      const G::Cell c{x, y};
      const bool open = G::in_corridor(x) ? y == 0 : true;
      if (open) svg.rect(c[0] - 0.48, c[1] - 0.48, 0.96, 0.96, "#eef1f5", "#c5cbd3");
    }
  static const std::array<std::string, 3> goal_colours{"#ffd54a", "#ff9f43", "#ee5253"};
  for (int g = 0; g < 3; ++g) {
    svg.rect(task(2 * g) - 0.45, task(2 * g + 1) - 0.45, 0.9, 0.9, goal_colours[std::size_t(g)]);
    svg.text(task(2 * g) - 0.25, task(2 * g + 1) - 0.15, std::string("G") + std::to_string(g + 1),
             16);
  }
  for (std::size_t e = 0; e < paths.size(); ++e) {
    // Offset each episode a little so overlapping paths stay visible.
    const double d = 0.08 * double(e) - 0.04;
    svg.polyline(paths[e].array() + d, episode_colour(e), 3, 0.8);
  }
  svg.circle(0, 0, 0.12, "black");
  if (!title.empty()) svg.text(-G::x_extent - 0.9, G::half + 1.3, title, 16);
  return svg;
}

/// The goal semicircle, the goal with its reward radius, and one path per episode.
inline Svg point_robot_scene(const Vector<double>& goal, double goal_radius,
                             const std::vector<Matrix<double>>& paths,
                             const std::string& title = "") {
  Svg svg(-1.4, 1.4, -0.4, 1.4, 560);
  svg.polyline(circle_points(1.0, 0, std::numbers::pi), "#888888", 1.5, 0.6, "6,4");
  svg.circle(goal(0), goal(1), goal_radius, "#7fd3e0", "none", 1, 0.4);
  svg.cross(goal(0), goal(1), 0.04, "black");
  for (std::size_t e = 0; e < paths.size(); ++e) {
    svg.polyline(paths[e], episode_colour(e), 2.5, 0.9);
    svg.text(-1.35, 1.3 - 0.1 * double(e), std::string("episode ") + std::to_string(e + 1), 13,
             episode_colour(e));
  }
  svg.circle(0, 0, 0.025, "black");
  if (!title.empty()) svg.text(-1.35, -0.32, title);
  return svg;
}

/// HalfCheetahDir: the torso's x position (horizontal) against the step (vertical, upwards),
/// one path (2 x n: x, step) per episode, the sparse zone |x| < sparse_dist shaded, the task's
/// direction as an arrow. The step axis is scaled so that the picture is 3:4 (height:width).
inline Svg cheetah_dir_scene(double direction, double sparse_dist, double horizon,
                             const std::vector<Matrix<double>>& paths,
                             const std::string& title = "") {
  double reach = sparse_dist + 2;
  for (const Matrix<double>& p : paths)
    if (p.cols() > 0) reach = std::max(reach, p.row(0).cwiseAbs().maxCoeff() + 0.5);
  const double h = 1.5 * reach;  // the height of `horizon` steps, in the x axis' units
  const double per_step = h / horizon;
  Svg svg(-reach, reach, -0.04 * h, 1.14 * h, 720);
  svg.rect(-sparse_dist, 0, 2 * sparse_dist, h, "#e8e8e8");
  for (double x : {-sparse_dist, sparse_dist}) svg.line(x, 0, x, h, "#888888", 1.5);
  svg.line(0, 0, 0, h, "#bbbbbb", 1);
  const double tip = direction * (sparse_dist + 1.5);
  svg.line(direction * sparse_dist, 1.04 * h, tip, 1.04 * h, "#2a9d3a", 4);
  svg.cross(tip, 1.04 * h, 0.15, "#2a9d3a");
  for (std::size_t e = 0; e < paths.size(); ++e) {
    Matrix<double> p = paths[e];
    p.row(1) *= per_step;
    svg.polyline(p, episode_colour(e), 2.5, 0.9);
  }
  if (!title.empty()) svg.text(-reach + 0.1, 1.11 * h, title, 13);
  return svg;
}

/// AntGoal: the task disc (radius task_radius), the goal with its reward radius, and the
/// torso's (x, y) path of each episode.
inline Svg ant_goal_scene(const Vector<double>& goal, double goal_radius, double task_radius,
                          const std::vector<Matrix<double>>& paths, const std::string& title = "") {
  double reach = task_radius + 0.8;
  for (const Matrix<double>& p : paths)
    if (p.cols() > 0) reach = std::max(reach, p.cwiseAbs().maxCoeff() + 0.3);
  Svg svg(-reach, reach, -reach, reach, 560);
  svg.polyline(circle_points(task_radius), "#888888", 1.5, 0.6, "6,4");
  svg.circle(goal(0), goal(1), goal_radius, "#7fd3e0", "none", 1, 0.45);
  svg.cross(goal(0), goal(1), 0.12, "black");
  for (std::size_t e = 0; e < paths.size(); ++e) {
    svg.polyline(paths[e], episode_colour(e), 2, 0.85);
    svg.text(-reach + 0.1, reach - 0.35 - 0.3 * double(e),
             std::string("episode ") + std::to_string(e + 1), 12, episode_colour(e));
  }
  svg.circle(0, 0, 0.06, "black");
  if (!title.empty()) svg.text(-reach + 0.1, -reach + 0.15, title, 12);
  return svg;
}

}  // namespace hyperx::viz
