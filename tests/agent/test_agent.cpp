// The agent: configuration by name, compile-time compositions on every environment,
// determinism, bit-exact resume from a checkpoint, atomic checkpoints and the metrics log.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <hyperx/agent.hpp>

#include "support/agent_state.hpp"
#include "support/alloc_counter.hpp"
#include "support/reseal.hpp"
#include "support/scratch.hpp"

namespace hyperx {
namespace {

namespace fs = std::filesystem;

/// A small Treasure Mountain configuration: the preset's structure at test sizes.
train::AgentConfig small(train::AgentConfig c = presets::treasure_mountain()) {
  for (const char* kv :
       {"num_processes=4", "policy_num_steps=50", "precollect_len=0", "eval_interval=2",
        "eval_tasks=3", "save_interval=2", "policy_layers=[16]", "latent_dim=3",
        "encoder_gru_hidden_size=16", "reward_decoder_layers=[16]", "state_decoder_layers=[16]",
        "layers_rpf_prior=[16]", "layers_rpf_predictor=[16]", "rpf_output_dim=8",
        "rpf_batch_size=16", "vae_batch_num_trajs=4", "size_vae_buffer=20", "num_frames=2000",
        "ppo_num_minibatch=2"})
    train::set_field(c, kv);
  return c;
}

fs::path scratch(const std::string& name) { return test::scratch("agent_" + name); }

using test::state_bytes;

std::string read(const fs::path& p) { return test::read_file(p); }

/// metrics.csv without its wall_time column (the only one that depends on the machine).
std::string without_wall_time(const std::string& csv) {
  std::stringstream in(csv), out;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (i != 2) out << cells[i] << ',';
    out << '\n';
  }
  return out.str();
}

TEST(Config, SetByNameParsesEveryKindOfField) {
  train::AgentConfig c = presets::treasure_mountain();
  train::set_field(c, "latent_dim", "7");
  train::set_field(c, "num_frames=2e6");
  train::set_field(c, "policy_layers", "[64, 32]");
  train::set_field(c, "intrinsic_rew_clip_rewards", "10");
  train::set_field(c, "tbptt_stepsize", "None");
  train::set_field(c, "decode_state", "false");
  train::set_field(c, "task_pred_type", "task_description");
  EXPECT_EQ(c.vae.latent_dim, 7);
  EXPECT_EQ(c.run.num_frames, 2e6);
  EXPECT_EQ(c.policy.policy_layers, (std::vector<Index>{64, 32}));
  EXPECT_EQ(c.bonus.intrinsic_rew_clip_rewards, 10.0);
  EXPECT_FALSE(c.vae.tbptt_stepsize.has_value());
  EXPECT_FALSE(c.vae.decode_state);
  EXPECT_EQ(c.vae.task_pred_type, vae::TaskPrediction::Description);
  // Every field printed by describe() can be set back from its printed value.
  train::AgentConfig d = presets::gridworld();
  for (const train::FieldInfo& f : train::describe(c)) train::set_field(d, f.name, f.value);
  d.env_name = c.env_name;
  EXPECT_EQ(train::to_json(c), train::to_json(d));
}

TEST(Config, BadKeysAndValuesAreNamed) {
  train::AgentConfig c = presets::treasure_mountain();
  const auto message = [&](const std::string& kv) {
    try {
      train::set_field(c, kv);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("latnt_dim=3").find("did you mean 'latent_dim'"), std::string::npos);
  EXPECT_NE(message("latent_dim=abc").find("latent_dim: expected"), std::string::npos);
  EXPECT_NE(message("latent_dim=2.5").find("expected an integer"), std::string::npos);
  EXPECT_NE(message("decode_state=maybe").find("decode_state: expected true or false"),
            std::string::npos);
  EXPECT_NE(message("policy_layers=[64,x]").find("policy_layers"), std::string::npos);
  EXPECT_NE(message("no_equals_sign").find("key=value"), std::string::npos);
  // Values outside a field's range are refused by set_field, naming the field and the range;
  // set in code, they are caught when the agent is built, naming the field.
  EXPECT_NE(message("policy_gamma=1.5").find("policy_gamma: expected a value in [0, 1], got 1.5"),
            std::string::npos);
  train::AgentConfig bad = small();
  bad.policy.policy_gamma = 1.5;
  try {
    HyperXAgent<env::TreasureMountain> agent(bad, 1);
    FAIL() << "built an agent with policy_gamma 1.5";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("policy_gamma"), std::string::npos) << e.what();
  }
  train::AgentConfig bad2 = small();
  bad2.vae.latent_dim = 0;
  EXPECT_THROW((VariBadAgent<env::TreasureMountain>(bad2, 1)), Error);
  EXPECT_THROW(presets::by_name("mountain"), Error);
}

TEST(Config, PresetsAreValidAndFollowTheSeed) {
  for (const auto& p : presets::all()) EXPECT_NO_THROW(p.make().validate()) << p.name;
  EXPECT_EQ(presets::treasure_mountain().vae.rew_loss_coeff, 1.0);  // seed (code: 0.01)
  EXPECT_EQ(presets::gridworld().bonus.weight_exploration_bonus_hyperstate, 10.0);
  EXPECT_EQ(presets::point_robot().run.max_rollouts_per_task, 3);
  EXPECT_EQ(presets::point_robot().bonus.weight_exploration_bonus_hyperstate, 0.1);
}

/// Trains until two real updates (PPO, VAE, bonus) have happened; checks the evaluations.
template <class A>
void trains_a_few_iterations(const train::AgentConfig& c) {
  A agent(c, 5);
  struct Collect {
    std::vector<train::EvalReport> reports;
    int updates = 0;
    void on_evaluation(A&, const train::EvalReport& r) { reports.push_back(r); }
    bool on_iteration(A&, const train::IterationStats& st) {
      // The rollout's diagnostics: normalising divides each step's rewards by a positive scale
      // that changes little within a rollout, so the mean keeps its sign (0 stays 0: the sparse
      // point robot); the posterior of an untrained encoder is not the standard normal.
      EXPECT_EQ((st.reward_normalised > 0) - (st.reward_normalised < 0),
                (st.reward_raw > 0) - (st.reward_raw < 0));
      EXPECT_TRUE(std::isfinite(st.belief_mean) && std::isfinite(st.belief_logvar));
      EXPECT_NE(st.belief_logvar, 0.0);
      if (st.updated) {
        ++updates;
        EXPECT_TRUE(std::isfinite(st.ppo.loss) && std::isfinite(st.vae.total));
        EXPECT_GT(st.vae.total, 0.0);
        // The first update still has the weight 0 the warm-up fit left (as the reference).
        if (A::has_bonus && updates == 2) {
          EXPECT_NE(st.bonus, 0.0);
        }
      }
      return updates == 2;
    }
  } collect;
  agent.train(collect);
  EXPECT_EQ(collect.updates, 2);
  ASSERT_GE(collect.reports.size(), 1u);
  EXPECT_EQ(collect.reports[0].episodes(), c.run.max_rollouts_per_task);
  EXPECT_EQ(collect.reports[0].tasks(), c.run.eval_tasks);
  EXPECT_TRUE(collect.reports[0].returns.allFinite());
}

TEST(Agent, EveryCompositionTrainsOnEveryEnvironment) {
  trains_a_few_iterations<HyperXAgent<env::TreasureMountain>>(small());
  trains_a_few_iterations<VariBadAgent<env::TreasureMountain>>(small());
  trains_a_few_iterations<HyperStateOnlyAgent<env::TreasureMountain>>(small());
  trains_a_few_iterations<ErrorOnlyAgent<env::TreasureMountain>>(small());
  trains_a_few_iterations<VariBadStateNoveltyAgent<env::TreasureMountain>>(small());
  trains_a_few_iterations<HyperXAgent<env::MultiStageGridWorld>>(small(presets::gridworld()));
  trains_a_few_iterations<HyperXAgent<env::SparsePointRobot>>(small(presets::point_robot()));
}

TEST(Agent, EvaluationRecordsMetaEpisodes) {
  train::AgentConfig c = small(presets::point_robot());
  HyperXAgent<env::SparsePointRobot> agent(c, 2);
  const train::EvalReport r = agent.evaluate(5, 11, 2);
  ASSERT_EQ(r.records.size(), 2u);
  const Index steps = 3 * env::SparsePointRobot{}.max_episode_steps();
  EXPECT_EQ(r.records[0].observations.cols(), steps + 1);
  EXPECT_EQ(Index(r.records[0].rewards.size()), steps);
  EXPECT_EQ(r.records[0].episode.back(), 2);
  EXPECT_TRUE(r.has_success());
  // Returns per episode are sums of the recorded rewards.
  double first = 0;
  for (std::size_t t = 0; t < r.records[0].rewards.size(); ++t)
    if (r.records[0].episode[t] == 0) first += r.records[0].rewards[t];
  EXPECT_DOUBLE_EQ(first, r.returns(0, 0));
  // The same seed evaluates the same tasks identically.
  EXPECT_EQ(agent.evaluate(5, 11).returns, r.returns);
}

TEST(Agent, SameSeedGivesBitIdenticalTraining) {
  const train::AgentConfig c = small();
  HyperXAgent<env::TreasureMountain> a(c, 9), b(c, 9), other(c, 10);
  int updates = 0;
  for (int i = 0; i < 6; ++i) {
    const auto sa = a.iterate();
    const auto sb = b.iterate();
    (void)other.iterate();
    updates += sa.updated;
    EXPECT_EQ(sa.ppo.loss, sb.ppo.loss);
    EXPECT_EQ(sa.vae.total, sb.vae.total);
    EXPECT_EQ(sa.bonus, sb.bonus);
  }
  EXPECT_EQ(updates, 4);  // iteration 2 finishes the first meta-episode and fits the bonus
  EXPECT_EQ(state_bytes(a), state_bytes(b));
  EXPECT_NE(state_bytes(a), state_bytes(other));
}

// The environments' steps, PPO's shards, the VAE's decoder grid and the bonus's scoring on 2
// or 3 threads: the same bits. 800 frames per iteration, so that the rollout's old log-probs
// (3 shards) and the bonus's scoring (6 shards) are cut as well.
TEST(Agent, AnyNumberOfThreadsGivesBitIdenticalTraining) {
  train::AgentConfig c = small();
  for (const char* kv : {"num_processes=8", "policy_num_steps=100", "num_frames=20000"})
    train::set_field(c, kv);
  ASSERT_EQ(rl::Ppo<float>::rollout_shards(800), 3);
  ASSERT_EQ(bonus::RndEnsemble<float>::score_shards(800), 6);
  HyperXAgent<env::TreasureMountain> serial(c, 9);
  std::vector<train::IterationStats> stats;
  for (int i = 0; i < 6; ++i) stats.push_back(serial.iterate());
  for (unsigned threads : {2u, 3u}) {
    SCOPED_TRACE(testing::Message() << threads << " threads");
    HyperXAgent<env::TreasureMountain> threaded(c, 9, env::TreasureMountain{},
                                                {.threads = threads});
    for (int i = 0; i < 6; ++i) {
      const auto s = threaded.iterate();
      EXPECT_EQ(s.ppo.loss, stats[std::size_t(i)].ppo.loss) << "iteration " << i;
      EXPECT_EQ(s.vae.total, stats[std::size_t(i)].vae.total) << "iteration " << i;
      EXPECT_EQ(s.bonus, stats[std::size_t(i)].bonus) << "iteration " << i;
    }
    EXPECT_EQ(state_bytes(serial), state_bytes(threaded));
  }
}

TEST(Agent, ResumeFromACheckpointContinuesBitExactly) {
  const train::AgentConfig c = small();
  const fs::path dir = scratch("resume");
  HyperXAgent<env::TreasureMountain> a(c, 3);
  for (int i = 0; i < 3; ++i) (void)a.iterate();
  train::save_checkpoint(a, dir / "checkpoint");
  std::vector<train::IterationStats> after;
  for (int i = 0; i < 3; ++i) after.push_back(a.iterate());

  HyperXAgent<env::TreasureMountain> b(c, 3);
  train::load_checkpoint(b, dir / "checkpoint");
  EXPECT_EQ(b.iteration(), 3);
  for (int i = 0; i < 3; ++i) {
    const auto s = b.iterate();
    EXPECT_TRUE(s.updated);
    EXPECT_EQ(s.ppo.loss, after[std::size_t(i)].ppo.loss) << "iteration " << i;
    EXPECT_EQ(s.vae.total, after[std::size_t(i)].vae.total);
    EXPECT_EQ(s.bonus, after[std::size_t(i)].bonus);
    EXPECT_EQ(s.rnd_loss, after[std::size_t(i)].rnd_loss);
  }
  EXPECT_EQ(state_bytes(a), state_bytes(b));
  EXPECT_EQ(a.evaluate(4, 1).returns, b.evaluate(4, 1).returns);
}

TEST(Agent, CheckpointsRejectAnotherConfigurationAndCorruption) {
  const fs::path dir = scratch("reject");
  HyperXAgent<env::TreasureMountain> a(small(), 3);
  (void)a.iterate();
  train::save_checkpoint(a, dir);
  train::AgentConfig other = small();
  train::set_field(other, "lr_policy=1e-3");
  HyperXAgent<env::TreasureMountain> b(other, 3);
  try {
    train::load_checkpoint(b, dir);
    FAIL() << "loaded a checkpoint of another configuration";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lr_policy"), std::string::npos) << e.what();
  }
  HyperXAgent<env::TreasureMountain> c(small(), 4);
  EXPECT_THROW(train::load_checkpoint(c, dir), Error);  // another seed
  // A flipped byte in the middle is caught by the checksum.
  {
    std::fstream f(train::checkpoint_file(dir), std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(0, std::ios::end);
    const auto size = f.tellg();
    f.seekp(size / 2);
    char ch = 0;
    f.seekg(size / 2);
    f.read(&ch, 1);
    ch = char(ch ^ 0x10);
    f.seekp(size / 2);
    f.write(&ch, 1);
  }
  HyperXAgent<env::TreasureMountain> d(small(), 3);
  EXPECT_THROW(train::load_checkpoint(d, dir), Error);
}

TEST(Agent, AFailedSaveLeavesThePreviousCheckpoint) {
  const fs::path dir = scratch("atomic");
  HyperXAgent<env::TreasureMountain> a(small(), 3);
  (void)a.iterate();
  train::save_checkpoint(a, dir);
  const std::string before = read(train::checkpoint_file(dir));
  (void)a.iterate();
  fs::create_directories(dir / "agent.bin.tmp");  // the temporary file cannot be opened
  EXPECT_THROW(train::save_checkpoint(a, dir), Error);
  EXPECT_EQ(read(train::checkpoint_file(dir)), before);
  fs::remove_all(dir / "agent.bin.tmp");
  HyperXAgent<env::TreasureMountain> b(small(), 3);
  train::load_checkpoint(b, dir);
  EXPECT_EQ(b.iteration(), 1);
}

TEST(Agent, ASaveStreamsTheCheckpointWithoutACopyOfTheStateInMemory) {
  // The archive goes to the file as it is serialised, through a 1 MiB buffer: a run whose
  // state fills most of the memory can still save. At the preset's network sizes the file is
  // several MiB; holding it whole would take at least one allocation of half of it.
  if (!test::AllocationCounter::supported()) GTEST_SKIP() << "allocations are not counted here";
  train::AgentConfig c = presets::treasure_mountain();
  train::set_field(c, "precollect_len=0");
  const fs::path dir = scratch("streamed");
  HyperXAgent<env::TreasureMountain> a(c, 3);
  std::size_t largest = 0;
  {
    test::AllocationCounter counter;
    train::save_checkpoint(a, dir);
    largest = counter.largest();
  }
  const auto bytes = std::size_t(fs::file_size(train::checkpoint_file(dir)));
  ASSERT_GT(bytes, std::size_t(4) << 20) << "the test needs a checkpoint of several chunks";
  EXPECT_LT(largest, bytes / 4) << "a save allocated " << largest << " bytes at once for a "
                                << bytes << "-byte checkpoint";
  HyperXAgent<env::TreasureMountain> b(c, 3);
  train::load_checkpoint(b, dir);
  EXPECT_EQ(state_bytes(a), state_bytes(b));
}

TEST(Agent, AResumedRunWritesTheSameMetrics) {
  const train::AgentConfig c = small();  // 20 iterations; evaluation and checkpoint every 2
  const fs::path full = scratch("metrics_full"), cut = scratch("metrics_cut");
  {
    HyperXAgent<env::TreasureMountain> a(c, 6);
    train::CsvLog log(full);
    a.train(log);
  }
  {
    // Checkpoint at iteration 6, write a metrics row at 8, then "crash" at 9.
    using A = HyperXAgent<env::TreasureMountain>;
    struct SaveAt {
      Index at;
      fs::path dir;
      void on_iteration(A& g, const train::IterationStats&) {
        if (g.iteration() == at) train::save_checkpoint(g, dir);
      }
    };
    struct StopAt {
      Index at;
      bool on_iteration(A& g, const train::IterationStats&) { return g.iteration() >= at; }
    };
    A a(c, 6);
    train::CsvLog log(cut);
    a.train(log, SaveAt{6, cut / "checkpoint"}, StopAt{9});
    EXPECT_NE(read(cut / "metrics.csv").find("\n8,"), std::string::npos);
  }
  HyperXAgent<env::TreasureMountain> b(c, 6);
  train::load_checkpoint(b, cut / "checkpoint");
  train::CsvLog log(cut);
  b.train(log);
  const std::string a_csv = read(full / "metrics.csv"), b_csv = read(cut / "metrics.csv");
  EXPECT_GT(std::count(a_csv.begin(), a_csv.end(), '\n'), 5);
  EXPECT_NE(a_csv.find(",climbed_first,climbed,found,steps_to_treasure,"), std::string::npos);
  EXPECT_EQ(without_wall_time(a_csv), without_wall_time(b_csv));
}

TEST(Agent, ANewRunRefusesToOverwriteAnotherRunsLog) {
  const fs::path dir = scratch("foreign_log");
  std::ofstream(dir / "metrics.csv") << "iteration,frames\n2,400\n";
  train::AgentConfig c = small();
  train::set_field(c, "num_frames=400");
  HyperXAgent<env::TreasureMountain> a(c, 2);
  train::CsvLog log(dir);
  try {
    a.train(log);
    ADD_FAILURE() << "overwrote another run's metrics.csv";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.csv' holds another run's log"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(read(dir / "metrics.csv"), "iteration,frames\n2,400\n");  // untouched
  HyperXAgent<env::TreasureMountain> b(c, 2);
  train::CsvLog replace(dir, train::CsvLog::Existing::replace);
  b.train(replace);
  EXPECT_EQ(read(dir / "metrics.csv").rfind("iteration,frames,wall_time", 0), 0u);
}

TEST(Config, EveryNumericFieldHasARangeCheckedBeforeAnythingIsSized) {
  // The table names real fields, and every preset lies inside it.
  const std::vector<train::FieldInfo> fields = train::describe(presets::treasure_mountain());
  for (const train::FieldRange& r : train::field_ranges) {
    EXPECT_TRUE(std::any_of(fields.begin(), fields.end(),
                            [&](const train::FieldInfo& f) { return f.name == r.name; }))
        << r.name << " is no configuration field";
    EXPECT_LE(r.lo, r.hi) << r.name;
  }
  for (const train::FieldInfo& f : fields) {
    if (f.value.find_first_of("0123456789") == 0 || f.value.front() == '[') {
      EXPECT_FALSE(f.range.empty()) << f.name << " is a number without a range";
    }
  }
  for (const auto& p : presets::all()) EXPECT_NO_THROW(train::check_ranges(p.make())) << p.name;
  // Values that would hang, exhaust the memory or wrap: one clear error each, at once.
  for (const char* kv :
       {"num_frames=1e300", "ppo_num_epochs=1e12", "rpf_ensemble_size=1e12", "num_vae_updates=1e12",
        "vae_batch_num_trajs=1e12", "size_rpf_buffer=1e12", "precollect_len=1e12",
        "num_processes=1e12", "latent_dim=-1", "policy_layers=[64, 1e9]", "policy_gamma=2",
        "lr_policy=0", "state_expl_idx=[-1]"}) {
    train::AgentConfig c = presets::treasure_mountain();
    const std::string key = std::string(kv).substr(0, std::string(kv).find('='));
    try {
      train::set_field(c, kv);
      ADD_FAILURE() << kv << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(key + ": expected a value in ["), std::string::npos)
          << kv << ": " << e.what();
    }
  }
  // A configuration built in code is checked as well, when the agent is built.
  train::AgentConfig c = small();
  c.ppo.num_epochs = 1'000'000'000'000;
  try {
    HyperXAgent<env::TreasureMountain> agent(c, 1);
    ADD_FAILURE() << "built an agent with 10^12 PPO epochs";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ppo_num_epochs"), std::string::npos) << e.what();
  }
}

TEST(Agent, TheNanGuardStopsTrainingBeforeANonFiniteStateIsSaved) {
  using A = HyperXAgent<env::TreasureMountain>;
  const fs::path dir = scratch("nan_guard");
  A a(small(), 4);
  train::PeriodicCheckpoint checkpoint(dir, 1);
  struct Poison {  // a policy parameter turns NaN after iteration 3
    void on_iteration(A& g, const train::IterationStats&) {
      if (g.iteration() == 3) g.policy().parameters().values()(0) = std::nanf("");
    }
  };
  std::string message;
  try {
    a.train(checkpoint, Poison{});
    ADD_FAILURE() << "trained on with a NaN parameter";
  } catch (const Diverged& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("training diverged in iteration 4"), std::string::npos) << message;
  EXPECT_NE(message.find("lr_policy"), std::string::npos) << message;
  // The last checkpoint is the one of iteration 3, saved before the poison, and loads.
  A b(small(), 4);
  train::load_checkpoint(b, dir);
  EXPECT_EQ(b.iteration(), 3);
  EXPECT_TRUE(b.policy().parameters().values().allFinite());
}

TEST(Agent, ACheckpointWithAValidChecksumButImpossibleValuesIsRejected) {
  using A = HyperXAgent<env::TreasureMountain>;
  const fs::path dir = scratch("resealed");
  A a(small(), 5);
  (void)a.iterate();
  train::save_checkpoint(a, dir);
  const std::string good = read(train::checkpoint_file(dir));
  const auto load_error = [&](const std::string& bytes) {
    std::ofstream(train::checkpoint_file(dir), std::ios::binary | std::ios::trunc) << bytes;
    A b(small(), 5);
    try {
      train::load_checkpoint(b, dir);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(load_error(good), "no error");
  for (const double frames : {std::nan(""), -double(INFINITY), -1.0})
    EXPECT_NE(load_error(test::reseal(good, "agent.frames", frames)).find("agent.frames"),
              std::string::npos)
        << frames;
  EXPECT_NE(load_error(test::reseal(good, "agent.bonus_fitted", std::uint8_t(2)))
                .find("'agent.bonus_fitted': a flag holds 2"),
            std::string::npos);
  EXPECT_NE(load_error(good + "junk").find("bytes after the checksum"), std::string::npos);
  EXPECT_NE(load_error(good + good).find("bytes after the checksum"), std::string::npos);
}

}  // namespace
}  // namespace hyperx

namespace hyperx {
namespace {

/// A recorded meta-episode along the given positions (obs = position padded with zeros).
train::EpisodeRecord walk(const std::vector<std::array<double, 2>>& positions,
                          const std::vector<double>& rewards, Index obs_dim,
                          std::vector<Index> episode = {}) {
  train::EpisodeRecord r;
  r.observations = Matrix<double>::Zero(obs_dim, Index(positions.size()));
  for (std::size_t t = 0; t < positions.size(); ++t)
    r.observations.col(Index(t)).head(2) << positions[t][0], positions[t][1];
  r.rewards = rewards;
  r.episode = episode.empty() ? std::vector<Index>(rewards.size(), 0) : episode;
  return r;
}

TEST(Strategy, TreasureMountainTellsClimbingFromCircling) {
  train::EvalReport rep;
  // Climbs to the top (the 2nd step), then finds the treasure (the 5th). A record holds the
  // first observation and one more per step: 6 for 5 rewards.
  rep.records.push_back(walk({{0, -1}, {0, -0.5}, {0, 0.05}, {0.5, 0.5}, {0.8, 0.3}, {1, 0}},
                             {-5, -5.5, -5.45, -5, 10}, 4));
  // Circles and finds the treasure at step 2 without climbing.
  rep.records.push_back(walk({{0, -1}, {0.5, -0.9}, {1, 0}}, {-5, 10}, 4));
  const auto m = strategy_metrics(env::TreasureMountain{}, rep);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[0], (std::pair<std::string, double>{"climbed_first", 0.5}));
  EXPECT_EQ(m[1].second, 0.5);            // climbed
  EXPECT_EQ(m[2].second, 1.0);            // found
  EXPECT_EQ(m[3].second, (5 + 2) / 2.0);  // steps until the treasure: the 5th and the 2nd
}

TEST(Strategy, GridWorldCountsTheStagesAndPointRobotTheEpisodes) {
  train::EvalReport grid;
  grid.records.push_back(walk({{0, 0}, {0, 0}, {0, 0}}, {1.0, 10.0}, 2));
  grid.records.push_back(walk({{0, 0}, {0, 0}}, {-0.1}, 2));
  const auto g = strategy_metrics(env::MultiStageGridWorld{}, grid);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g[0].second, 0.5);
  EXPECT_EQ(g[1].second, 0.5);
  EXPECT_EQ(g[2].second, 0.0);

  train::EvalReport pr;
  train::EpisodeRecord r = walk({{0, 0}, {0.5, 0.5}, {0, 0}, {0.95, 0.1}}, {0, 0, 0}, 3, {0, 1, 1});
  r.task = Vector<double>{{1.0, 0.0}};
  pr.records.push_back(r);
  // Through the generic entry point, as the agent calls it (SparsePointRobot is a PointRobot).
  const auto p = train::strategy_of(env::SparsePointRobot{}, pr);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0], (std::pair<std::string, double>{"found_ep1", 0.0}));
  EXPECT_EQ(p[1], (std::pair<std::string, double>{"found_ep2", 1.0}));
  EXPECT_TRUE(train::strategy_of(env::PointRobot{}, train::EvalReport{}).empty());
}

}  // namespace
}  // namespace hyperx
