// A trained agent outside its trainer and after it: the configuration back from its JSON,
// load_run from a run folder, the Actor that takes the evaluation's actions step by step, a
// finished run extended, and the checkpoints PeriodicCheckpoint keeps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <hyperx/agent.hpp>

#include "support/agent_state.hpp"
#include "support/errors.hpp"
#include "support/scratch.hpp"

namespace hyperx {
namespace {

namespace fs = std::filesystem;
using test::error_of;
using test::state_bytes;

train::AgentConfig deploy_config(train::AgentConfig c) {
  for (const char* kv : {"num_processes=4",
                         "precollect_len=0",
                         "policy_num_steps=30",
                         "eval_interval=2",
                         "eval_tasks=3",
                         "save_interval=2",
                         "policy_layers=[16]",
                         "latent_dim=3",
                         "encoder_gru_hidden_size=8",
                         "reward_decoder_layers=[8]",
                         "state_decoder_layers=[8]",
                         "task_decoder_layers=[8]",
                         "layers_rpf_prior=[16]",
                         "layers_rpf_predictor=[16]",
                         "rpf_output_dim=8",
                         "rpf_batch_size=16",
                         "vae_batch_num_trajs=4",
                         "size_vae_buffer=20",
                         "num_frames=2000",
                         "ppo_num_minibatch=2"})
    train::set_field(c, kv);
  return c;
}

fs::path deploy_scratch(const std::string& name) { return test::scratch("deploy_" + name); }

TEST(Config, FromJsonInvertsToJsonForEveryPresetAndMethod) {
  for (const char* env :
       {"treasure_mountain", "gridworld", "point_robot", "sparse_cheetah_dir", "sparse_ant_goal"})
    for (const char* method : {"hyperx", "rl2", "humplik", "belief_oracle"}) {
      if (method == std::string("belief_oracle") && env != std::string("sparse_cheetah_dir"))
        continue;  // the only task with an exact belief
      SCOPED_TRACE(std::string(env) + " " + method);
      train::AgentConfig c = presets::by_name(env, method);
      train::set_field(c, "policy_layers=[7, 5]");
      train::set_field(c, "tbptt_stepsize=None");
      const std::string json = train::to_json(c);
      const train::AgentConfig back = train::from_json(json);
      EXPECT_EQ(train::to_json(back), json);
      EXPECT_EQ(back.env_name, c.env_name);
    }
  EXPECT_EQ(train::from_json("{}").run.num_frames, train::AgentConfig{}.run.num_frames);
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"({"latent_dim": 0})"); }), "latent_dim");
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"({"latnt_dim": 3})"); }),
                  "did you mean 'latent_dim'");
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"({"latent_dim": 3)"); }),
                  "',' or '}' after the value");
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"([1, 2])"); }), "expected '{'");
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"({"policy_layers": {"a": 1}})"); }),
                  "no nested objects");
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"({} junk)"); }), "end of the text");
  EXPECT_CONTAINS(error_of([] { (void)train::from_json(R"({"latent_dim": 3, })"); }),
                  "a quoted key");
  EXPECT_EQ(train::from_json(" { \"latent_dim\" : 3 } ").vae.latent_dim, 3);
}

template <class A>
void loads_what_it_saved(const train::AgentConfig& c, const std::string& name) {
  SCOPED_TRACE(name);
  const fs::path dir = deploy_scratch(name);
  A agent(c, 5);
  for (int i = 0; i < 4; ++i) (void)agent.iterate();
  train::save_checkpoint(agent, dir / "checkpoint");
  // From the run folder and from its checkpoint folder, on another number of threads.
  for (const fs::path& at : {dir, dir / "checkpoint"}) {
    auto loaded = load_run<A>(at, typename A::env_type{}, {.threads = 2});
    EXPECT_EQ(loaded->seed(), 5u);
    EXPECT_EQ(loaded->iteration(), 4);
    EXPECT_EQ(train::to_json(loaded->config()), train::to_json(agent.config()));
    EXPECT_EQ(state_bytes(*loaded), state_bytes(agent));
    EXPECT_EQ(loaded->evaluate(3, 8).returns, agent.evaluate(3, 8).returns);
  }
  // ... and it trains on exactly as the original.
  auto loaded = load_run<A>(dir);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(loaded->iterate().ppo.loss, agent.iterate().ppo.loss);
  EXPECT_EQ(state_bytes(*loaded), state_bytes(agent));
}

TEST(LoadRun, RebuildsTheAgentThatWroteTheCheckpoint) {
  loads_what_it_saved<HyperXAgent<env::TreasureMountain>>(
      deploy_config(presets::treasure_mountain()), "hyperx_tm");
  loads_what_it_saved<VariBadAgent<env::MultiStageGridWorld>>(deploy_config(presets::gridworld()),
                                                              "varibad_grid");
  loads_what_it_saved<Rl2Agent<env::TreasureMountain>>(
      deploy_config(presets::rl2(presets::treasure_mountain())), "rl2_tm");
}

TEST(LoadRun, SaysWhatDoesNotFit) {
  const fs::path dir = deploy_scratch("errors");
  using Tm = HyperXAgent<env::TreasureMountain>;
  EXPECT_CONTAINS(error_of([&] { (void)load_run<Tm>(dir / "missing"); }), "is not a directory");
  EXPECT_CONTAINS(error_of([&] { (void)load_run<Tm>(dir); }), "holds no checkpoint");
  Tm agent(deploy_config(presets::treasure_mountain()), 2);
  (void)agent.iterate();
  train::save_checkpoint(agent, dir / "checkpoint");
  // Another composition, another environment: named, with the agent type asked for.
  const std::string other =
      error_of([&] { (void)load_run<VariBadAgent<env::TreasureMountain>>(dir); });
  EXPECT_CONTAINS(other, "does not fit hyperx::Agent<");
  EXPECT_CONTAINS(other, "env_name 'treasure_mountain'");
  EXPECT_CONTAINS(error_of([&] { (void)load_run<HyperXAgent<env::SparsePointRobot>>(dir); }),
                  "does not fit");
  // A checkpoint of another format says so.
  {
    std::ostringstream out(std::ios::binary);
    ArchiveWriter ar(out);
    std::uint32_t format = 0;
    ar("format", format);
    ar.finish();
    fs::create_directories(dir / "old");
    std::ofstream(dir / "old" / "agent.bin", std::ios::binary) << out.str();
  }
  EXPECT_CONTAINS(error_of([&] { (void)load_run<Tm>(dir / "old"); }), "has format 0, this library");
}

/// The Actor in the task of an evaluation: the same actions, so the same rewards and
/// observations, step by step, bit for bit. (An evaluation of one task: one of several tasks
/// takes its actions in a batch, whose products round differently.)
template <class A>
void acts_as_the_evaluation(A& agent) {
  Actor<A> actor(agent);
  env::Bamdp<typename A::env_type> bamdp(agent.prototype(),
                                         agent.config().run.max_rollouts_per_task);
  for (std::uint64_t seed : {21, 22, 23}) {
    const train::EvalReport rep = agent.evaluate(1, seed, /*record=*/1);
    const train::EpisodeRecord& r = rep.records.at(0);
    Vector<double> obs = bamdp.reset(r.task);
    auto action = actor.reset(obs);
    std::size_t t = 0;
    env::BamdpStep step;
    do {
      bamdp.step(action, step);
      ASSERT_LT(t, r.rewards.size());
      EXPECT_EQ(step.reward, r.rewards[t]) << "step " << t;
      EXPECT_EQ(step.observation, r.observations.col(Index(t) + 1)) << "step " << t;
      action = actor.act(step);
      ++t;
    } while (!step.done);
    EXPECT_EQ(t, r.rewards.size());
    EXPECT_EQ(actor.steps(), Index(t));
  }
}

TEST(Actor, TakesTheActionsOfTheEvaluation) {
  HyperXAgent<env::TreasureMountain> tm(deploy_config(presets::treasure_mountain()), 3);
  HyperXAgent<env::MultiStageGridWorld> grid(deploy_config(presets::gridworld()), 3);
  Rl2Agent<env::TreasureMountain> rl2(deploy_config(presets::rl2(presets::treasure_mountain())), 3);
  HyperXAgent<env::SparsePointRobot> robot(deploy_config(presets::point_robot()), 3);  // 3 episodes
  for (int i = 0; i < 4; ++i) (void)tm.iterate(), (void)grid.iterate(), (void)rl2.iterate();
  acts_as_the_evaluation(tm);
  acts_as_the_evaluation(grid);
  acts_as_the_evaluation(rl2);
  acts_as_the_evaluation(robot);
}

TEST(Actor, SamplesWithItsSeedAndChecksItsInput) {
  HyperXAgent<env::SparsePointRobot> agent(deploy_config(presets::point_robot()), 3);
  const Index dim = env::Bamdp<env::SparsePointRobot>(agent.prototype(), 3).observation_dim();
  Actor<HyperXAgent<env::SparsePointRobot>> a(agent, {.deterministic = false, .seed = 4}),
      b(agent, {.deterministic = false, .seed = 4}), c(agent, {.deterministic = false, .seed = 5}),
      mode(agent);
  EXPECT_EQ(a.observation_dim(), dim);
  const Vector<double> obs = Vector<double>::Zero(dim);
  const Vector<double> first = a.reset(obs);
  EXPECT_EQ(first, b.reset(obs));
  EXPECT_NE(first, c.reset(obs));
  EXPECT_EQ(mode.reset(obs), mode.reset(obs));  // deterministic: the mode, every time
  const auto mean = a.belief().mean;
  (void)a.act(obs, 1.0);
  EXPECT_NE(a.belief().mean, mean);  // the belief took the step in
  (void)a.reset(obs);
  EXPECT_EQ(a.belief().mean, mean);  // and is the prior again after reset

  Actor<HyperXAgent<env::SparsePointRobot>> fresh(agent);
  EXPECT_CONTAINS(error_of([&] { (void)fresh.act(obs, 0); }), "call reset(observation) first");
  EXPECT_CONTAINS(error_of([&] { (void)fresh.reset(Vector<double>::Zero(dim + 1)); }),
                  "the done flag of its last MDP episode");
  Vector<double> nan = obs;
  nan(0) = std::nan("");
  EXPECT_CONTAINS(error_of([&] { (void)fresh.reset(nan); }), "not finite");
  (void)fresh.reset(obs);
  EXPECT_CONTAINS(error_of([&] { (void)fresh.act(obs, INFINITY); }), "reward inf is not finite");
}

TEST(Extend, AFinishedRunTrainsOnOverTheNewLength) {
  using A = HyperXAgent<env::TreasureMountain>;
  train::AgentConfig c = deploy_config(presets::treasure_mountain());
  train::set_field(c, "policy_anneal_lr=true");
  const fs::path dir = deploy_scratch("extend");
  A agent(c, 4);
  agent.train();
  ASSERT_TRUE(agent.done());
  const double frames = agent.frames();
  const long long updates = agent.config().ppo.total_updates;
  EXPECT_CONTAINS(error_of([&] { agent.extend(frames); }), "must exceed the");
  EXPECT_CONTAINS(error_of([&] { agent.extend(NAN); }), "must exceed the");
  agent.extend(2 * c.run.num_frames);
  EXPECT_FALSE(agent.done());
  EXPECT_EQ(agent.config().run.num_frames, 2 * c.run.num_frames);
  EXPECT_EQ(agent.config().bonus.num_frames, 2 * c.run.num_frames);
  EXPECT_GT(agent.config().ppo.total_updates, updates);
  // The annealing weight follows the new horizon from the next update on ...
  train::save_checkpoint(agent, dir / "checkpoint");
  (void)agent.iterate();
  double weight = -1;
  train::visit_bonus(agent.bonus(), [&](auto& part) {
    if constexpr (requires { part.weight(); }) weight = part.weight();
  });
  EXPECT_DOUBLE_EQ(weight, 1 - agent.frames() / (2 * c.run.num_frames));
  // ... and the checkpoint of the extended run loads as one (its configuration records the
  // new length) and continues bit-exactly.
  auto loaded = load_run<A>(dir);
  EXPECT_EQ(loaded->config().run.num_frames, 2 * c.run.num_frames);
  (void)loaded->iterate();
  EXPECT_EQ(state_bytes(*loaded), state_bytes(agent));
  agent.train();
  EXPECT_TRUE(agent.done());
  EXPECT_GE(agent.frames(), 2 * c.run.num_frames);
}

TEST(PeriodicCheckpoint, KeepsTheLastKAndTheBest) {
  using A = HyperXAgent<env::TreasureMountain>;
  train::AgentConfig c = deploy_config(presets::treasure_mountain());
  train::set_field(c, "save_interval=1");
  train::set_field(c, "eval_interval=1");
  train::set_field(c, "num_frames=1500");  // 13 iterations of 120 frames
  const fs::path dir = deploy_scratch("keep") / "checkpoint";
  double best = -INFINITY;
  Index best_iteration = -1;
  struct Track {
    double* best;
    Index* at;
    void on_evaluation(A& a, const train::EvalReport& r) {
      if (r.meta_return().mean > *best) *best = r.meta_return().mean, *at = a.iteration();
    }
  };
  A agent(c, 6);
  train::PeriodicCheckpoint checkpoint(dir);
  checkpoint.keep(3);
  agent.train(Track{&best, &best_iteration}, checkpoint);
  std::vector<std::string> kept;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory()) kept.push_back(e.path().filename().string());
  std::sort(kept.begin(), kept.end());
  EXPECT_EQ(kept,
            (std::vector<std::string>{"best", "iteration_11", "iteration_12", "iteration_13"}));
  EXPECT_EQ(train::read_checkpoint_header(dir / "iteration_13").config,
            train::to_json(agent.config()));
  auto at_best = load_run<A>(dir / "best");
  EXPECT_EQ(at_best->iteration(), best_iteration);
  EXPECT_DOUBLE_EQ(at_best->evaluate(c.run.eval_tasks, at_best->eval_seed(), c.run.eval_tasks)
                       .meta_return()
                       .mean,
                   best);
  std::ifstream figures(dir / "best" / "evaluation.txt");
  std::stringstream text;
  text << figures.rdbuf();
  EXPECT_CONTAINS(text.str(), "iteration " + std::to_string(best_iteration));
  EXPECT_CONTAINS(error_of([&] { (void)train::PeriodicCheckpoint(dir).keep(-1); }),
                  "expected a count in [0, 1e6], got -1");
}

}  // namespace
}  // namespace hyperx
