// Checkpoints: the archive's mechanics and its checks, then every stateful component saved
// mid-run and restored into one built from another seed, which must continue bit for bit.
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <sstream>

#include <hyperx/bonus.hpp>
#include <hyperx/core/archive.hpp>
#include <hyperx/env.hpp>
#include <hyperx/rl.hpp>
#include <hyperx/vae.hpp>

#include "support/errors.hpp"

namespace hyperx {
namespace {

template <class T>
std::string save(T& x) {
  std::ostringstream out(std::ios::binary);
  ArchiveWriter ar(out);
  ar("agent", x);
  ar.finish();
  return out.str();
}

template <class T>
void load(const std::string& bytes, T& x) {
  std::istringstream in(bytes, std::ios::binary);
  ArchiveReader ar(in);
  ar("agent", x);
  ar.finish();
}

using test::error_of;

Matrix<float> uniform(Index rows, Index cols, Rng& rng) {
  Matrix<float> m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m(i) = float(rng.uniform(-1, 1));
  return m;
}

enum class Colour : std::int16_t { Red = 3, Blue = -7 };

struct Leaf {
  int a = 0;
  std::vector<double> v;
  template <class Archive>
  void serialize(Archive& ar) {
    ar("a", a);
    ar("v", v);
  }
};

struct Everything {
  double d = 0;
  float f = 0;
  bool b = false;
  std::int64_t i = 0;
  std::uint8_t u = 0;
  Colour colour = Colour::Red;
  std::string s;
  std::vector<float> floats;
  std::vector<bool> bits;
  std::array<int, 3> triple{};
  std::optional<double> set, unset;
  Matrix<float> m;
  Vector<double> column;
  Leaf leaf;
  std::vector<Leaf> leaves;
  Rng rng;
  template <class Archive>
  void serialize(Archive& ar) {
    ar("d", d);
    ar("f", f);
    ar("b", b);
    ar("i", i);
    ar("u", u);
    ar("colour", colour);
    ar("s", s);
    ar("floats", floats);
    ar("bits", bits);
    ar("triple", triple);
    ar("set", set);
    ar("unset", unset);
    ar("m", m);
    ar("column", column);
    ar("leaf", leaf);
    ar("leaves", leaves);
    ar("rng", rng);
  }
};

Everything filled() {
  Everything x;
  x.d = -1.0 / 3;
  x.f = 0.1f;
  x.b = true;
  x.i = -(std::int64_t(1) << 40);
  x.u = 250;
  x.colour = Colour::Blue;
  x.s = std::string("with\0zero", 9);
  x.floats = {1.5f, -2.5f};
  x.bits = {true, false, true};
  x.triple = {4, 5, 6};
  x.set = 2.75;
  x.m = Matrix<float>{{1, 2, 3}, {4, 5, 6}};
  x.column = Vector<double>::LinSpaced(4, 0, 1);
  x.leaf = {7, {0.5}};
  x.leaves = {{1, {}}, {2, {3.0, 4.0}}};
  x.rng = Rng(9);
  x.rng();
  return x;
}

TEST(Archive, RoundTripsScalarsContainersOptionalsMatricesAndNestedTypes) {
  Everything x = filled();
  const std::string bytes = save(x);
  Everything y;
  y.unset = 1.0;  // engaged, but the archive holds none: reset
  load(bytes, y);
  EXPECT_EQ(y.d, x.d);
  EXPECT_EQ(y.f, x.f);
  EXPECT_EQ(y.b, x.b);
  EXPECT_EQ(y.i, x.i);
  EXPECT_EQ(y.u, x.u);
  EXPECT_EQ(y.colour, x.colour);
  EXPECT_EQ(y.s, x.s);
  EXPECT_EQ(y.floats, x.floats);
  EXPECT_EQ(y.bits, x.bits);
  EXPECT_EQ(y.triple, x.triple);
  EXPECT_EQ(y.set, x.set);
  EXPECT_FALSE(y.unset.has_value());
  EXPECT_EQ(y.m, x.m);
  EXPECT_EQ(y.column, x.column);
  EXPECT_EQ(y.leaf.a, 7);
  EXPECT_EQ(y.leaf.v, x.leaf.v);
  ASSERT_EQ(y.leaves.size(), 2u);
  EXPECT_EQ(y.leaves[1].v, x.leaves[1].v);
  EXPECT_EQ(y.rng(), x.rng());
  EXPECT_EQ(save(y), save(x));
}

TEST(Archive, RejectsAnotherPathShapeOrTypeATruncationAndAFlippedByteNamingTheEntry) {
  Everything x = filled();
  const std::string bytes = save(x);
  // Another path: the first entry differs.
  std::ostringstream other(std::ios::binary);
  {
    ArchiveWriter ar(other);
    ar("alpha", 1.0);
    ar.finish();
  }
  EXPECT_CONTAINS(error_of([&] {
                    Everything y;
                    load(other.str(), y);
                  }),
                  "expected entry 'agent.d', found 'alpha'");
  // Another shape: a destination of a fixed shape must match.
  EXPECT_CONTAINS(error_of([&] {
                    Everything y;
                    y.m.resize(3, 2);
                    load(bytes, y);
                  }),
                  "checkpoint entry 'agent.m': expected shape 3x2, the archive holds 2x3");
  // Another element type: float written, double read.
  std::ostringstream typed(std::ios::binary);
  {
    ArchiveWriter ar(typed);
    ar("x", 1.0f);
    ar.finish();
  }
  EXPECT_CONTAINS(error_of([&] {
                    std::istringstream in(typed.str(), std::ios::binary);
                    ArchiveReader ar(in);
                    double d = 0;
                    ar("x", d);
                  }),
                  "checkpoint entry 'x': element type code");
  // A truncated stream: in the matrix's data. An empty destination learns that the data cannot
  // be there before it is sized; one of the right shape finds the end of the file reading it.
  const std::size_t m_at = bytes.find("agent.m");
  ASSERT_NE(m_at, std::string::npos);
  const std::string cut = bytes.substr(0, m_at + 7 + 1 + 16 + 5);
  EXPECT_CONTAINS(error_of([&] {
                    Everything y;
                    load(cut, y);
                  }),
                  "checkpoint entry 'agent.m': 2x3 elements do not fit into the 5 bytes left");
  EXPECT_CONTAINS(error_of([&] {
                    Everything y;
                    y.m.resize(2, 3);
                    load(cut, y);
                  }),
                  "truncated while reading 'agent.m'");
  // A flipped byte in an entry's name: the reader names the entry it expected.
  std::string renamed = bytes;
  renamed[m_at + 6] = 'n';
  EXPECT_CONTAINS(error_of([&] {
                    Everything y;
                    load(renamed, y);
                  }),
                  "expected entry 'agent.m', found 'agent.n'");
  // A flipped byte in the data (the last byte before the checksum): only the checksum can tell.
  std::string flipped = bytes;
  flipped[bytes.size() - 9] ^= 0x10;
  EXPECT_CONTAINS(error_of([&] {
                    Everything y;
                    load(flipped, y);
                  }),
                  "checksum mismatch");
  Everything y;
  EXPECT_NO_THROW(load(bytes, y));
}

// An empty destination takes the archive's shape. A matrix without elements passes the byte
// bound at any shape, so its shape is checked on its own: a dimension that is no Index, one the
// destination's type fixes otherwise, or one beyond the type's inline capacity is refused
// before anything is resized.
TEST(Archive, AnEmptyMatrixTakesOnlyAShapeItsTypeCanHold) {
  const auto with_dimension = [](std::string bytes, int which, std::uint64_t value) {
    const std::size_t at = bytes.find("agent") + 5 + 1 + 8 * which;  // after name and type
    std::memcpy(bytes.data() + at, &value, sizeof value);
    return bytes;
  };
  const std::uint64_t huge = std::uint64_t(1) << 63;  // a negative Index
  Matrix<float> three_by_none(3, 0), none_by_three(0, 3), three_by_two(3, 2);
  const std::string rows_3x0 = save(three_by_none), cols_0x3 = save(none_by_three),
                    full_3x2 = save(three_by_two);
  EXPECT_CONTAINS(error_of([&] {
                    Matrix<float> m;
                    load(with_dimension(rows_3x0, 0, huge), m);
                  }),
                  "checkpoint entry 'agent': shape 9223372036854775808x0 has a dimension above "
                  "9223372036854775807");
  EXPECT_CONTAINS(error_of([&] {
                    Matrix<float> m;
                    load(with_dimension(cols_0x3, 1, huge), m);
                  }),
                  "checkpoint entry 'agent': shape 0x9223372036854775808 has a dimension above");
  EXPECT_CONTAINS(error_of([&] {
                    Eigen::Matrix<float, 2, Eigen::Dynamic> m;
                    load(rows_3x0, m);
                  }),
                  "checkpoint entry 'agent': the archive holds 3x0, expected 2 rows and any "
                  "columns (the destination's type)");
  EXPECT_CONTAINS(error_of([&] {
                    Vector<float> v;
                    load(rows_3x0, v);
                  }),
                  "the archive holds 3x0, expected any rows and 1 columns");
  // Three rows where the type holds at most two inline: refused, never written past them.
  const Vector<float> column = Vector<float>::Ones(3);
  Vector<float> column_copy = column;
  EXPECT_CONTAINS(error_of([&] {
                    Eigen::Matrix<float, Eigen::Dynamic, 1, Eigen::ColMajor, 2, 1> capped;
                    load(save(column_copy), capped);
                  }),
                  "the archive holds 3x1, expected at most 2 rows and 1 columns");
  // Shapes the types hold are taken.
  Matrix<float> m;
  load(rows_3x0, m);
  EXPECT_EQ(m.rows(), 3);
  EXPECT_EQ(m.cols(), 0);
  Eigen::Matrix<float, 3, Eigen::Dynamic> fixed_rows;
  load(full_3x2, fixed_rows);
  EXPECT_EQ(Matrix<float>(fixed_rows), three_by_two);
}

// A matrix of flags is read as bytes that must be 0 or 1, as a single flag is.
TEST(Archive, AMatrixOfFlagsHoldsOnlyZerosAndOnes) {
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> flags(2, 2);
  flags << true, false, false, true;
  std::string bytes = save(flags);
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> back;
  load(bytes, back);
  EXPECT_EQ(back, flags);
  bytes[bytes.find("agent") + 5 + 1 + 16 + 1] = 2;  // the second flag
  EXPECT_CONTAINS(error_of([&] { load(bytes, back); }),
                  "checkpoint entry 'agent': a flag holds 2, expected 0 or 1");
}

// A vector of structures is grown as its elements are read: a longer one in the file extends
// it, a shorter one shrinks it, and a count beyond the elements present fails at the first
// missing one, naming it.
TEST(Archive, AVectorOfStructuresTakesTheElementsTheFileHolds) {
  std::vector<Leaf> three = {{1, {0.5}}, {2, {}}, {3, {1.0, 2.0}}};
  const std::string bytes = save(three);
  std::vector<Leaf> back(5, Leaf{9, {9.0}});
  load(bytes, back);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].a, 3);
  EXPECT_EQ(back[2].v, (std::vector<double>{1.0, 2.0}));
  std::vector<Leaf> one(1);
  load(bytes, one);
  EXPECT_EQ(one.size(), 3u);
  EXPECT_EQ(one[1].a, 2);
  std::string more = bytes;
  const std::uint64_t claimed = 4;
  const std::size_t size_at = more.find("agent.size") + 10 + 1 + 16;  // the count's value
  std::memcpy(more.data() + size_at, &claimed, sizeof claimed);
  EXPECT_CONTAINS(error_of([&] {
                    std::vector<Leaf> v;
                    load(more, v);
                  }),
                  "agent.3.a");
}

template <class E>
Matrix<double> random_actions(const env::VecEnv<E>& v, Rng& rng) {
  Matrix<double> actions(v.action_dim(), v.num_envs());
  for (Index i = 0; i < actions.size(); ++i)
    actions(i) = env::DiscreteActions<E> ? double(rng.below(5)) : rng.uniform(-1.5, 1.5);
  return actions;
}

/// Steps two vector environments with the same random actions; every result must be identical.
template <class E>
void expect_same_continuation(env::VecEnv<E>& a, env::VecEnv<E>& b, int steps, Rng& rng) {
  for (int t = 0; t < steps; ++t) {
    const Matrix<double> actions = random_actions(a, rng);
    const env::VecStep sa = a.step(actions), sb = b.step(actions);
    ASSERT_EQ(sa.observations, sb.observations) << "step " << t;
    ASSERT_EQ(sa.next_observations, sb.next_observations) << "step " << t;
    ASSERT_EQ(sa.rewards, sb.rewards) << "step " << t;
    ASSERT_EQ(sa.done, sb.done) << "step " << t;
    ASSERT_EQ(sa.next_tasks, sb.next_tasks) << "step " << t;
  }
  EXPECT_EQ(save(a), save(b));
}

TEST(Checkpoint, VecEnvOfTreasureMountainContinuesMidEpisodeBitForBit) {
  using env::TreasureMountain;
  const TreasureMountain tm(TreasureMountain::Options{.max_episode_steps = 6});
  env::VecEnv<TreasureMountain> a(tm, 3, 1, {.episodes_per_task = 2});
  Rng rng(2);
  a.reset();
  for (int t = 0; t < 8; ++t) a.step(random_actions(a, rng));  // in the second MDP episodes
  const std::string bytes = save(a);
  env::VecEnv<TreasureMountain> b(tm, 3, 77, {.episodes_per_task = 2});
  b.reset();
  load(bytes, b);
  EXPECT_EQ(a.tasks(), b.tasks());
  expect_same_continuation(a, b, 30, rng);  // through resets that draw new tasks
  env::VecEnv<TreasureMountain> fewer(tm, 2, 1, {.episodes_per_task = 2});
  EXPECT_CONTAINS(error_of([&] { load(bytes, fewer); }), "holds 3 environments");
}

TEST(Checkpoint, VecEnvOfMultiStageGridWorldContinuesBitForBit) {
  env::VecEnv<env::MultiStageGridWorld> a(env::MultiStageGridWorld{}, 4, 3);
  Rng rng(4);
  a.reset();
  for (int t = 0; t < 20; ++t) a.step(random_actions(a, rng));
  env::VecEnv<env::MultiStageGridWorld> b(env::MultiStageGridWorld{}, 4, 5);
  load(save(a), b);
  expect_same_continuation(a, b, 70, rng);
}

/// A PPO learner: policy, optimiser, rollout and the minibatch stream.
struct Learner {
  static rl::PolicyConfig policy_config() {
    rl::PolicyConfig c;
    c.state = {2, true, 4};
    c.latent = {3, true, std::nullopt};
    c.layers = {8, 8};
    c.action_dim = 2;
    return c;
  }
  static rl::PpoConfig ppo_config() {
    rl::PpoConfig c;
    c.num_minibatch = 2;
    c.anneal_lr = true;
    c.total_updates = 10;
    return c;
  }
  explicit Learner(std::uint64_t seed)
      : rng(seed),
        policy(policy_config(), rng),
        ppo(policy, ppo_config()),
        storage(4, 2, policy_config()) {}

  /// `steps` steps of made-up data; an update when the rollout is full.
  void run(int steps, Rng& data) {
    for (int k = 0; k < steps; ++k) {
      rl::PolicyInput<float> in;
      in.state = uniform(2, 2, data);
      in.latent = uniform(3, 2, data);
      if (storage.step() == 0) storage.set_initial_inputs(in);
      const auto act = policy.act(in, rng);
      const RowVector<float> r = uniform(1, 2, data);
      storage.insert(in, act.actions, act.log_probs, act.values, r, r, RowVector<float>::Ones(2),
                     RowVector<float>::Ones(2));
      if (storage.step() == storage.num_steps()) {
        storage.compute_returns(policy.value(in), storage.rewards_raw, 0.99, 0.95, true);
        ppo.update(storage, rng);
        storage.after_update();
      }
    }
  }
  template <class Archive>
  void serialize(Archive& ar) {
    ar("rng", rng);
    ar("policy", policy);
    ar("ppo", ppo);
    ar("storage", storage);
  }

  Rng rng;
  rl::ActorCritic<float> policy;
  rl::Ppo<float> ppo;
  rl::RolloutStorage<float> storage;
};

TEST(Checkpoint, ActorCriticPpoAndRolloutStorageContinueBitForBit) {
  Learner a(1);
  Rng data(2);
  a.run(6, data);  // one update, then half a rollout
  ASSERT_EQ(a.ppo.updates(), 1);
  ASSERT_EQ(a.storage.step(), 2);
  Learner b(3);
  load(save(a), b);
  Rng data_b = data;
  a.run(6, data);
  b.run(6, data_b);
  EXPECT_EQ(a.ppo.updates(), 3);
  EXPECT_EQ(a.policy.parameters().values(), b.policy.parameters().values());
  EXPECT_EQ(a.ppo.optimizer().learning_rate(), b.ppo.optimizer().learning_rate());
  EXPECT_EQ(save(a), save(b));
}

vae::VaeConfig vae_config() {
  vae::VaeConfig c;
  c.state_dim = 2;
  c.action_dim = 2;
  c.task_dim = 2;
  c.latent_dim = 3;
  c.encoder_gru_hidden_size = 8;
  c.reward_decoder_layers = {8};
  c.state_decoder_layers = {8};
  c.vae_batch_num_trajs = 3;
  c.size_vae_buffer = 6;
  return c;
}

/// Inserts `steps` steps of 2 environments whose meta-episodes last 5 steps.
void insert(vae::VariBad<float>& model, int from, int steps, Rng& data) {
  for (int t = from; t < from + steps; ++t) {
    const Matrix<float> s = uniform(2, 2, data), a = uniform(2, 2, data),
                        r = 3 * uniform(1, 2, data);
    model.buffer().insert(s, a, r, s, RowVector<double>::Constant(2, t % 5 == 4 ? 1 : 0),
                          uniform(2, 2, data));
  }
}

TEST(Checkpoint, VariBadContinuesBitForBitAfterAnUpdate) {
  vae::VariBad<float> a(vae_config(), 2, 5, 1);
  Rng data(2);
  insert(a, 0, 12, data);  // two finished meta-episodes per environment, two steps running
  a.update();
  vae::VariBad<float> b(vae_config(), 2, 5, 9);
  load(save(a), b);
  EXPECT_EQ(b.max_reward_seen(), a.max_reward_seen());
  Rng data_b = data;
  insert(a, 12, 8, data);
  insert(b, 12, 8, data_b);
  const auto la = a.update(), lb = b.update();
  EXPECT_EQ(la.total, lb.total);
  EXPECT_EQ(a.parameters().values(), b.parameters().values());
  EXPECT_EQ(a.max_reward_seen(), b.max_reward_seen());
  EXPECT_EQ(save(a), save(b));
}

/// The HyperX bonus with the belief model it reads, and its stream.
struct Explorer {
  static bonus::BonusConfig config() {
    bonus::BonusConfig c;
    c.layers_rpf_prior = {16};
    c.layers_rpf_predictor = {16};
    c.rpf_output_dim = 8;
    c.rpf_embedding_dim = 8;
    c.rpf_batch_size = 9;
    c.num_frames = 1000;
    return c;
  }
  explicit Explorer(std::uint64_t seed)
      : model(vae_config(), 2, 5, seed), hx(config(), {2, 6, 2}, seed + 1), rng(seed + 2) {}

  bonus::BonusValue<float> step(double frames, Rng& data) {
    bonus::BonusBatch<float> b;
    b.num_envs = 2;
    b.prev_states = uniform(2, 8, data);
    b.actions = uniform(2, 8, data);
    b.rewards = uniform(1, 8, data);
    b.next_states = uniform(2, 8, data);
    b.beliefs = {uniform(3, 8, data), uniform(3, 8, data)};
    b.done = RowVector<double>::Zero(8);
    b.done(5) = 1;
    hx.update(frames, &model, rng);
    return hx.reward(b, &model, rng);
  }
  template <class Archive>
  void serialize(Archive& ar) {
    ar("model", model);
    ar("hyperx", hx);
    ar("rng", rng);
  }

  vae::VariBad<float> model;
  bonus::HyperX<float> hx;
  Rng rng;
};

TEST(Checkpoint, HyperXBonusContinuesBitForBit) {
  Explorer a(1);
  Rng data(2);
  insert(a.model, 0, 10, data);  // two finished meta-episodes per environment
  a.step(100, data);
  a.step(200, data);
  Explorer b(5);
  load(save(a), b);
  Rng data_b = data;
  const auto va = a.step(300, data), vb = b.step(300, data_b);
  EXPECT_EQ(va.total, vb.total);
  ASSERT_EQ(va.parts.size(), vb.parts.size());
  for (std::size_t p = 0; p < va.parts.size(); ++p)
    EXPECT_EQ(va.parts[p].second, vb.parts[p].second);
  EXPECT_EQ(a.hx.weight(), b.hx.weight());
  EXPECT_EQ(save(a), save(b));
}

}  // namespace
}  // namespace hyperx
