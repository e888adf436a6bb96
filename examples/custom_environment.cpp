// An environment of your own trained by HyperX, checkpointed, resumed, evaluated and deployed
// (load_run, Actor): the complete program docs/custom-environment.md walks through.
//
//   hyperx-custom-environment [--frames N] [--out DIR]
//
// Corridor: cells -5..5, the agent starts in the middle, the goal is one of the two ends (the
// task). Each meta-episode is two MDP episodes on the same task: a Bayes-optimal agent walks to
// one end in the first episode, and in the second straight to the end it now knows.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>

#include <hyperx/agent.hpp>

namespace {

using hyperx::Index;
using hyperx::Vector;

class Corridor {
 public:
  // --- required (hyperx::env::Environment) ---
  using Action = Index;  // Discrete(2): 0 steps left, 1 steps right
  // The horizon is the episode's own end, not a time limit of an endless task.
  static constexpr bool truncates_at_horizon = false;

  hyperx::env::Box observation_space() const { return hyperx::env::Box::cube(1, -5, 5); }
  hyperx::env::Discrete action_space() const { return hyperx::env::Discrete(2); }
  Index max_episode_steps() const { return 20; }
  Index task_dim() const { return 1; }
  Vector<double> sample_task(hyperx::Rng& rng) const {
    return Vector<double>::Constant(1, rng.uniform() < 0.5 ? -5.0 : 5.0);
  }
  void set_task(const Vector<double>& task) {
    hyperx::detail::require(task.size() == 1 && (task(0) == -5 || task(0) == 5),
                            "Corridor::set_task: expected the goal -5 or 5, got a task of size ",
                            task.size());
    goal_ = task(0);
    seen_end_ = false;  // a new task: a new meta-episode
  }
  Vector<double> task() const { return Vector<double>::Constant(1, goal_); }
  Vector<double> reset() {  // a new MDP episode of the same task
    x_ = 0;
    steps_ = 0;
    return observation();
  }
  hyperx::env::StepResult step(const Action& a) {
    hyperx::detail::require(a == 0 || a == 1, "Corridor::step: expected action 0 or 1, got ", a);
    x_ = std::clamp(x_ + (a == 1 ? 1.0 : -1.0), -5.0, 5.0);
    ++steps_;
    const bool found = x_ == goal_;
    hyperx::env::StepResult r;
    r.observation = observation();
    r.reward = found ? 1.0 : -0.1;
    r.done = steps_ >= max_episode_steps();
    r.info.task = task();
    r.info.success = found;  // optional: evaluations then report a success rate
    return r;
  }
  // Checkpoints: everything a step depends on, so a resumed run continues bit-exactly.
  template <class Archive>
  void serialize(Archive& ar) {
    ar("goal", goal_);
    ar("x", x_);
    ar("steps", steps_);
    ar("seen_end", seen_end_);
  }

  // --- optional ---
  // With a finite task set, task ids (env::HasTaskIds) let the VAE decode the task id
  // (decode_task with task_pred_type=task_id, the Humplik et al. baseline).
  Index num_tasks() const { return 2; }
  Index task_id() const { return goal_ > 0 ? 1 : 0; }
  // The exact posterior over the two goals (env::HasBelief) makes the belief oracle possible:
  // BeliefOracleAgent<Corridor> trains on it instead of a VAE. Unknown until an end is visited.
  // [P(goal -5), P(goal 5)]: a half each until an end is reached, certain from then on (the
  // reward there says whether it is the goal), for the rest of the meta-episode.
  Vector<double> belief() const {
    if (!seen_end_) return Vector<double>{{0.5, 0.5}};
    return goal_ > 0 ? Vector<double>{{0.0, 1.0}} : Vector<double>{{1.0, 0.0}};
  }

 private:
  Vector<double> observation() {
    seen_end_ = seen_end_ || x_ == -5 || x_ == 5;
    return Vector<double>::Constant(1, x_);
  }
  double goal_ = 5, x_ = 0;
  Index steps_ = 0;
  bool seen_end_ = false;  // an end was reached in this meta-episode
};
static_assert(hyperx::env::check_environment<Corridor>());  // one sentence per missing member

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using Agent = hyperx::HyperXAgent<Corridor>;
  double frames = 6000;
  fs::path out = fs::temp_directory_path() / "hyperx_custom_environment";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--frames") frames = std::atof(argv[i + 1]);
    if (flag == "--out") out = argv[i + 1];
  }
  try {
    // Start from the preset of the most similar task (discrete actions, a short horizon:
    // GridWorld's) and set the fields that differ, by the names --set takes.
    hyperx::train::AgentConfig config = hyperx::presets::gridworld();
    for (const char* kv :
         {"max_rollouts_per_task=2", "num_processes=8", "policy_num_steps=40", "eval_interval=5",
          "eval_tasks=8", "save_interval=10", "latent_dim=2", "precollect_len=0",
          "vae_batch_num_trajs=8", "size_vae_buffer=200", "ppo_num_minibatch=2"})
      hyperx::train::set_field(config, kv);
    hyperx::train::set_field(config, "num_frames", std::to_string(frames));

    // Train half of the budget, stop, and continue from the checkpoint in a fresh agent.
    {
      Agent agent(config, /*seed=*/1);
      hyperx::train::Budget half(frames / 2);
      hyperx::train::PeriodicCheckpoint checkpoint(out / "checkpoint");
      agent.train(half, checkpoint);
      std::printf("trained %.0f frames (%ld iterations), checkpoint in %s\n", agent.frames(),
                  long(agent.iteration()), (out / "checkpoint").c_str());
    }
    Agent agent(config, 1);
    hyperx::train::load_checkpoint(agent, out / "checkpoint");
    {
      hyperx::train::CsvLog log(out);
      hyperx::train::PeriodicCheckpoint checkpoint(out / "checkpoint");  // saves at the end too
      agent.train(log, checkpoint);
    }
    const hyperx::train::EvalReport report = agent.evaluate(100, /*seed=*/2);
    std::printf("resumed to %.0f frames; on 100 fresh tasks:", agent.frames());
    for (Index k = 0; k < report.episodes(); ++k)
      std::printf("  episode %ld return %.2f, success %.0f%%", long(k + 1),
                  report.episode_return(k).mean, 100 * report.success_rate(k));
    std::printf("\nmetrics: %s\n", (out / "metrics.csv").c_str());

    // Deploy: the run folder back as an agent (its configuration and seed are in the
    // checkpoint), and its policy walking a corridor step by step, updating its belief.
    auto trained = hyperx::load_run<Agent>(out);
    hyperx::Actor actor(*trained);  // deterministic actions, as evaluations take
    hyperx::env::Bamdp<Corridor> corridor(Corridor{}, trained->config().run.max_rollouts_per_task);
    for (double goal : {-5.0, 5.0}) {
      Vector<double> observation = corridor.reset(Vector<double>::Constant(1, goal));
      Index action = actor.reset(observation);
      hyperx::env::BamdpStep step;
      std::string path;
      double total = 0;
      do {
        corridor.step(action, step);
        total += step.reward;
        path += step.done_mdp ? " |" : " " + std::to_string(long(step.observation(0)));
        action = actor.act(step);
      } while (!step.done);
      std::printf("deployed, goal %+.0f: return %.2f, positions%s\n", goal, total, path.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hyperx-custom-environment: %s\n", e.what());
    return 2;
  }
}
