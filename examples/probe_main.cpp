// hyperx-probe: what a trained Treasure Mountain HyperX agent's bonuses say about the two
// strategies. Loads a run's checkpoint and scores two scripted meta-episodes per task with the
// agent's own belief model and bonus (before annealing):
//   climb  - walk up to the top (within 0.1 of the centre, where the treasure is revealed),
//            then to the treasure, and stay;
//   circle - walk counter-clockwise along the treasure circle until the treasure, and stay.
// Printed per path: its return, and per phase (climb: up to the top, on the top, after it;
// circle: before and after the treasure) the mean of every bonus part and of the belief's
// log-variance. If the error bonus is much larger on the top than on the circle, the incentive
// to climb exists; if the log-variance drops on the top, the belief has read the treasure off.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <CLI/CLI.hpp>
#include <hyperx/agent.hpp>
#include <hyperx/core/error.hpp>
#include <hyperx/train/checkpoint.hpp>

#include "cli.hpp"

namespace fs = std::filesystem;
using namespace hyperx;

namespace {

enum class Path { climb, circle };

/// The scripted action (in [-1, 1]^2, times 0.1 per step) from the observation towards the
/// path's next waypoint; `treasure` remembers the position read on the top.
Vector<double> scripted_action(Path path, const Vector<double>& obs, bool found,
                               std::optional<Vector<double>>& treasure) {
  const Vector<double> p = obs.head(2);
  if (obs(2) != 0 || obs(3) != 0) treasure = Vector<double>(obs.segment(2, 2));
  Vector<double> target = p;  // found: stay at the treasure
  if (!found && path == Path::climb) {
    target = treasure ? *treasure : Vector<double>::Zero(2);
  } else if (!found) {
    const double angle = std::atan2(p(1), p(0)) + 0.1;  // 0.1 of arc on the unit circle
    target = Vector<double>{{std::cos(angle), std::sin(angle)}};
  }
  return ((target - p) / 0.1).cwiseMax(-1.0).cwiseMin(1.0);
}

template <class Agent>
int probe(const cli::RunInfo& info, const fs::path& dir, std::uint64_t task_seed) {
  Agent agent(info.config, info.seed, env::TreasureMountain{}, AgentOptions{1});
  using Scalar = typename std::remove_cvref_t<decltype(agent.belief_model())>::scalar_type;
  train::load_checkpoint(agent, dir / "checkpoint");
  const Index N = agent.config().run.num_processes;
  const Index T = agent.prototype().max_episode_steps();
  detail::require(agent.config().run.max_rollouts_per_task == 1,
                  "hyperx-probe: expected one MDP episode per task, the run has ",
                  agent.config().run.max_rollouts_per_task);
  std::printf("%s, seed %llu: checkpoint at %.0f frames; %ld tasks (seed %llu)\n",
              info.method.c_str(), static_cast<unsigned long long>(info.seed), agent.frames(),
              long(N), static_cast<unsigned long long>(task_seed));
  Rng task_rng(task_seed);
  std::vector<Vector<double>> tasks;
  for (Index i = 0; i < N; ++i) tasks.push_back(agent.prototype().sample_task(task_rng));

  for (Path path : {Path::climb, Path::circle}) {
    // Every task's scripted meta-episode, one column per task and step: t * N + i.
    bonus::BonusBatch<Scalar> batch;
    batch.num_envs = N;
    const Index S = 4, L = agent.config().vae.latent_dim;
    batch.prev_states.resize(S, T * N);
    batch.next_states.resize(S, T * N);
    batch.actions.resize(2, T * N);
    batch.rewards.resize(1, T * N);
    batch.beliefs.mean.resize(L, T * N);
    batch.beliefs.logvar.resize(L, T * N);
    batch.done = RowVector<double>::Zero(T * N);
    std::vector<int> phase(std::size_t(T * N));  // 0 before the top / treasure, 1 top, 2 after
    double total_return = 0;
    for (Index i = 0; i < N; ++i) {
      env::TreasureMountain e = agent.prototype();
      e.set_task(tasks[std::size_t(i)]);
      Vector<double> obs = e.reset();
      bool found = false;
      int at = 0;
      std::optional<Vector<double>> treasure;
      for (Index t = 0; t < T; ++t) {
        const Index c = t * N + i;
        const Vector<double> a = scripted_action(path, obs, found, treasure);
        const env::StepResult s = e.step(a);
        found = found || s.info.success.value_or(false);
        batch.prev_states.col(c) = obs.cast<Scalar>();
        batch.actions.col(c) = a.cast<Scalar>();
        batch.rewards(0, c) = Scalar(s.reward);
        batch.next_states.col(c) = s.observation.cast<Scalar>();
        const bool top = e.position().norm() <= 0.1;
        at = top ? 1 : (at > 0 || found) ? 2 : 0;
        phase[std::size_t(c)] = at;
        total_return += s.reward;
        obs = s.observation;
      }
      batch.done(T * N - N + i) = 1;
    }
    // b_{t+1}: the agent's encoder, one step per transition, from the prior.
    auto& encoder = agent.belief_model().encoder();
    Matrix<Scalar> hidden = Matrix<Scalar>::Zero(encoder.hidden_size(), N);
    vae::Belief<Scalar> posterior;
    for (Index t = 0; t < T; ++t) {
      encoder.step(batch.actions.middleCols(t * N, N), batch.next_states.middleCols(t * N, N),
                   batch.rewards.middleCols(t * N, N), hidden, posterior);
      batch.beliefs.mean.middleCols(t * N, N) = posterior.mean;
      batch.beliefs.logvar.middleCols(t * N, N) = posterior.logvar;
    }
    Rng rng(task_seed + 1);
    const bonus::BonusValue<Scalar> v = agent.bonus().reward(batch, &agent.belief_model(), rng);

    // Means over the phases of the path: every bonus part, and the belief's log-variance.
    const bool climb = path == Path::climb;
    const char* phases[] = {climb ? "up to the top" : "before the treasure", "on the top",
                            climb ? "after the top" : "at the treasure"};
    std::printf("\n%s: return %.1f per task\n", climb ? "climb" : "circle",
                total_return / double(N));
    std::printf("  %-20s %6s", "phase", "steps");
    for (const auto& [name, part] : v.parts) std::printf(" %20s", name.c_str());
    std::printf(" %20s\n", "belief_logvar");
    for (int z = 0; z < 3; ++z) {
      Index steps = 0;
      std::vector<double> sums(v.parts.size() + 1, 0.0);
      for (Index c = 0; c < T * N; ++c) {
        if (phase[std::size_t(c)] != z) continue;
        ++steps;
        for (std::size_t k = 0; k < v.parts.size(); ++k) sums[k] += double(v.parts[k].second(c));
        sums.back() += double(batch.beliefs.logvar.col(c).mean());
      }
      if (steps == 0) continue;
      std::printf("  %-20s %6ld", phases[z], long(steps));
      for (double sum : sums) std::printf(" %20.4g", sum / double(steps));
      std::printf("\n");
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Scores scripted climb and circle paths with a trained Treasure Mountain HyperX "
      "agent's bonuses.",
      "hyperx-probe"};
  std::string run;
  std::uint64_t task_seed = 7;
  app.add_option("--run", run, "a hyperx-train run directory (treasure_mountain, hyperx)")
      ->required();
  app.add_option("--task-seed", task_seed, "seed of the tasks (default 7)");
  CLI11_PARSE(app, argc, argv);
  try {
    const cli::RunInfo info = cli::read_run(run);
    detail::require(info.env == "treasure_mountain", "expected a treasure_mountain run, '", run,
                    "' is ", info.env);
    detail::require(info.method == "hyperx", "expected a hyperx run, '", run, "' is ", info.method);
    return probe<HyperXAgent<env::TreasureMountain>>(info, run, task_seed);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hyperx-probe: %s\n", e.what());
    return 2;
  }
}
