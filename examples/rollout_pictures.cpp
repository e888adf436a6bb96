// hyperx-rollout-pictures: rolls out scripted and random policies in each of the paper's
// environments and draws them (SVG), to see the rules at work.
//
//   hyperx-rollout-pictures [--out DIR] [--seed N]
//
// Writes DIR/treasure_mountain_{scripted,random}.svg, DIR/gridworld_{scripted,random}.svg and
// DIR/point_robot_{scripted,random}.svg (DIR defaults to "pictures").
#include <deque>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>

#include <hyperx/env.hpp>
#include <hyperx/viz/scenes.hpp>

namespace {

using hyperx::Index;
using hyperx::Matrix;
using hyperx::Rng;
using V = hyperx::Vector<double>;
namespace env = hyperx::env;

/// Rolls one meta-episode of `bamdp` with `policy(observation, last reward, rng)`; returns each
/// episode's path of positions (the first two observation entries) and its return.
template <class E, class Policy>
std::vector<Matrix<double>> rollout(env::Bamdp<E>& bamdp, const V& task, Policy policy, Rng& rng,
                                    std::vector<double>& returns) {
  std::vector<std::vector<V>> points(1);
  returns.assign(1, 0.0);
  V obs = bamdp.reset(task);
  double reward = 0;
  points.back().push_back(obs.head(2));
  for (;;) {
    const env::BamdpStep s = bamdp.step(policy(obs, reward, rng));
    reward = s.reward;
    points.back().push_back(s.observation.head(2));
    returns.back() += s.reward;
    if (s.done) break;
    obs = s.observation;
    if (s.restarted) {
      points.emplace_back(1, s.start_observation.head(2));
      returns.push_back(0.0);
    }
  }
  std::vector<Matrix<double>> paths;
  for (const auto& p : points) {
    Matrix<double> m(2, Index(p.size()));
    for (std::size_t i = 0; i < p.size(); ++i) m.col(Index(i)) = p[i];
    paths.push_back(m);
  }
  return paths;
}

std::string summary(const std::vector<double>& returns) {
  std::string s = "return per episode:";
  for (double r : returns)
    s += std::string(" ") + std::to_string(static_cast<long long>(std::lround(r)));
  return s;
}

V toward(const V& from, const V& to) {
  const V d = (to - from) / 0.1;  // one step moves 0.1 per unit of action
  return d.cwiseMax(-1.0).cwiseMin(1.0);
}

/// Shortest action sequence between two cells of the grid world (breadth-first search).
std::vector<Index> path_between(env::MultiStageGridWorld::Cell from,
                                env::MultiStageGridWorld::Cell to) {
  using Cell = env::MultiStageGridWorld::Cell;
  std::map<Cell, std::pair<Cell, Index>> parent{{from, {from, 0}}};
  std::deque<Cell> queue{from};
  while (!queue.empty() && !parent.contains(to)) {
    const Cell c = queue.front();
    queue.pop_front();
    for (Index a = 1; a < 5; ++a) {
      const Cell n = env::MultiStageGridWorld::transition(c, a);
      if (!parent.contains(n)) {
        parent[n] = {c, a};
        queue.push_back(n);
      }
    }
  }
  std::vector<Index> actions;
  for (Cell c = to; c != from; c = parent[c].first)
    actions.insert(actions.begin(), parent[c].second);
  return actions;
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out = "pictures";
  std::uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--out" || arg == "--seed") && i + 1 < argc) {
      const std::string value = argv[++i];
      if (arg == "--out") {
        out = value;
      } else {
        try {
          seed = std::stoull(value);
        } catch (const std::exception&) {
          std::cerr << "hyperx-rollout-pictures: --seed expects a non-negative integer, got \""
                    << value << "\"\n";
          return 2;
        }
      }
    } else if (arg == "--help" || arg == "-h") {
      std::cout
          << "usage: hyperx-rollout-pictures [--out DIR] [--seed N]\n"
             "Draws scripted and random rollouts in Treasure Mountain, the Multi-Stage GridWorld\n"
             "and the sparse point robot as SVG files in DIR (default: pictures).\n";
      return 0;
    } else {
      std::cerr << "hyperx-rollout-pictures: unknown or incomplete argument \"" << arg
                << "\" (see --help)\n";
      return 2;
    }
  }
  try {
    std::filesystem::create_directories(out);
    Rng rng(seed);
    std::vector<double> returns;

    // Treasure Mountain: climb to the top, read the hint, walk to the treasure.
    env::Bamdp<env::TreasureMountain> tm(env::TreasureMountain{}, 1);
    const V treasure = tm.env().sample_task(rng);
    V seen;  // the treasure position, once read from the hint
    auto climb = [&](const V& obs, double, Rng&) -> V {
      if (obs.tail(2).squaredNorm() > 0) seen = obs.tail(2);
      return toward(obs.head(2), seen.size() ? seen : V::Zero(2));
    };
    auto paths = rollout(tm, treasure, climb, rng, returns);
    hyperx::viz::treasure_mountain_scene(
        treasure, paths, std::string("scripted: climb, read hint, fetch; ") + summary(returns))
        .save(out / "treasure_mountain_scripted.svg");
    auto random_box = [](const V&, double, Rng& r) -> V {
      return V{{r.uniform(-1, 1), r.uniform(-1, 1)}};
    };
    paths = rollout(tm, treasure, random_box, rng, returns);
    hyperx::viz::treasure_mountain_scene(treasure, paths,
                                         std::string("random; ") + summary(returns))
        .save(out / "treasure_mountain_random.svg");

    // Multi-Stage GridWorld: G1, then G2 in the side room, then back to G3.
    env::Bamdp<env::MultiStageGridWorld> grid(env::MultiStageGridWorld{}, 1);
    const V task = grid.env().sample_task(rng);
    std::vector<Index> plan;
    env::MultiStageGridWorld::Cell at{0, 0};
    for (int g = 0; g < 3; ++g) {
      const env::MultiStageGridWorld::Cell goal{int(task(2 * g)), int(task(2 * g + 1))};
      for (Index a : path_between(at, goal)) plan.push_back(a);
      at = goal;
    }
    std::size_t next = 0;
    auto scripted = [&](const V&, double, Rng&) {
      return next < plan.size() ? plan[next++] : Index(0);
    };
    paths = rollout(grid, task, scripted, rng, returns);
    hyperx::viz::gridworld_scene(task, paths,
                                 std::string("scripted: G1, G2, G3; ") + summary(returns))
        .save(out / "gridworld_scripted.svg");
    auto random_discrete = [](const V&, double, Rng& r) { return Index(r.below(5)); };
    paths = rollout(grid, task, random_discrete, rng, returns);
    hyperx::viz::gridworld_scene(task, paths, std::string("random; ") + summary(returns))
        .save(out / "gridworld_random.svg");

    // Sparse point robot, 3 episodes per task: sweep the semicircle until the goal pays, then
    // go straight there in the later episodes.
    env::Bamdp<env::SparsePointRobot> point(env::SparsePointRobot{}, 3);
    const V goal = point.env().sample_task(rng);
    V found;  // where the sparse reward first paid
    double angle = 0;
    auto sweep = [&](const V& obs, double reward, Rng&) -> V {
      const V pos = obs.head(2);
      if (reward > 0 && !found.size()) found = pos;
      if (found.size()) return toward(pos, found);
      if (pos.norm() < 0.95) return toward(pos, V{{1.0, 0.0}});
      angle = std::min(std::numbers::pi, angle + 0.1);
      return toward(pos, V{{std::cos(angle), std::sin(angle)}});
    };
    paths = rollout(point, goal, sweep, rng, returns);
    hyperx::viz::point_robot_scene(goal, point.env().options().goal_radius, paths,
                                   std::string("scripted sweep; ") + summary(returns))
        .save(out / "point_robot_scripted.svg");
    paths = rollout(point, goal, random_box, rng, returns);
    hyperx::viz::point_robot_scene(goal, point.env().options().goal_radius, paths,
                                   std::string("random; ") + summary(returns))
        .save(out / "point_robot_random.svg");
    std::cout << "wrote 6 pictures to " << out << "\n";
  } catch (const std::exception& e) {
    std::cerr << "hyperx-rollout-pictures: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
