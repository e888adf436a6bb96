// The MuJoCo tasks: the models MuJoCo compiles (against the published bodies, joints, gears and
// masses), the observation and reward rules on scripted actions, the sparse zones, the contact
// forces, the belief of Sparse HalfCheetahDir, determinism, copies and checkpoints, and bad
// actions.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>

#include <hyperx/env/mujoco.hpp>
#include <hyperx/env/vec_env.hpp>
#include <hyperx/train/strategy.hpp>

#include "support/errors.hpp"
#include "support/vec_env_allocations.hpp"

namespace hyperx {
namespace {

using env::AntGoal;
using env::HalfCheetahDir;
using env::SparseAntGoal;
using env::SparseHalfCheetahDir;

static_assert(env::Environment<HalfCheetahDir> && env::Environment<SparseHalfCheetahDir>);
static_assert(env::Environment<AntGoal> && env::Environment<SparseAntGoal>);
static_assert(env::HasBelief<SparseHalfCheetahDir> && !env::HasBelief<HalfCheetahDir>);
// Physics steps gain from threads: the MuJoCo tasks keep the default.
static_assert(env::steps_in_parallel<SparseHalfCheetahDir>() &&
              env::steps_in_parallel<SparseAntGoal>());
static_assert(!env::HasBelief<SparseAntGoal>);
static_assert(env::SeedsNoise<SparseHalfCheetahDir> && env::SeedsNoise<SparseAntGoal>);

using test::error_of;

double mass(const mjModel& m, const char* body) {
  return m.body_mass[mj_name2id(&m, mjOBJ_BODY, body)];
}
std::pair<double, double> range(const mjModel& m, const char* joint) {
  const int j = mj_name2id(&m, mjOBJ_JOINT, joint);
  return {m.jnt_range[2 * j], m.jnt_range[2 * j + 1]};
}

TEST(MujocoModels, HalfCheetahAsPublished) {
  const HalfCheetahDir e;
  const mjModel& m = e.simulation().m();
  EXPECT_EQ(m.nq, 9);
  EXPECT_EQ(m.nv, 9);
  EXPECT_EQ(m.nu, 6);
  EXPECT_EQ(m.nbody, 8);
  EXPECT_EQ(m.opt.timestep, 0.01);
  EXPECT_EQ(m.opt.integrator, mjINT_EULER);
  EXPECT_DOUBLE_EQ(e.dt(), 0.05);
  // settotalmass 14, distributed by the geoms' volumes.
  double total = 0;
  for (int b = 0; b < m.nbody; ++b) total += m.body_mass[b];
  EXPECT_NEAR(total, 14.0, 1e-9);
  const std::pair<const char*, double> masses[] = {
      {"torso", 6.25},   {"bthigh", 1.544}, {"bshin", 1.587}, {"bfoot", 1.095},
      {"fthigh", 1.438}, {"fshin", 1.201},  {"ffoot", 0.8845}};
  for (const auto& [body, kg] : masses) EXPECT_NEAR(mass(m, body), kg, 1e-3) << body;
  struct Leg {
    const char* joint;
    double lo, hi, stiffness, damping, gear;
  };
  const Leg legs[] = {{"bthigh", -.52, 1.05, 240, 6, 120}, {"bshin", -.785, .785, 180, 4.5, 90},
                      {"bfoot", -.4, .785, 120, 3, 60},    {"fthigh", -1, .7, 180, 4.5, 120},
                      {"fshin", -1.2, .87, 120, 3, 60},    {"ffoot", -.5, .5, 60, 1.5, 30}};
  for (int a = 0; a < 6; ++a) {
    const Leg& l = legs[a];
    const int j = mj_name2id(&m, mjOBJ_JOINT, l.joint);
    EXPECT_EQ(range(m, l.joint), std::make_pair(l.lo, l.hi)) << l.joint;
    EXPECT_EQ(m.jnt_stiffness[j], l.stiffness) << l.joint;
    EXPECT_EQ(m.dof_damping[m.jnt_dofadr[j]], l.damping) << l.joint;
    EXPECT_EQ(m.dof_armature[m.jnt_dofadr[j]], 0.1) << l.joint;
    // Actuator a drives joint a of the table, with its gear.
    EXPECT_EQ(m.actuator_trnid[2 * a], j) << l.joint;
    EXPECT_EQ(m.actuator_gear[6 * a], l.gear) << l.joint;
    EXPECT_EQ(m.actuator_ctrlrange[2 * a], -1.0);
    EXPECT_EQ(m.actuator_ctrlrange[2 * a + 1], 1.0);
  }
  for (const char* root : {"rootx", "rootz", "rooty"})
    EXPECT_EQ(m.jnt_limited[mj_name2id(&m, mjOBJ_JOINT, root)], 0) << root;
}

TEST(MujocoModels, AntAsPublished) {
  const AntGoal e;
  const mjModel& m = e.simulation().m();
  EXPECT_EQ(m.nq, 15);
  EXPECT_EQ(m.nv, 14);
  EXPECT_EQ(m.nu, 8);
  EXPECT_EQ(m.nbody, 14);
  EXPECT_EQ(m.ngeom, 14);
  EXPECT_EQ(m.opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(e.dt(), 0.05);
  EXPECT_NEAR(mass(m, "torso"), 0.3272, 1e-4);
  for (const char* b : {"front_left_leg", "aux_1", "front_right_leg", "aux_2", "back_leg", "aux_3",
                        "right_back_leg", "aux_4"})
    EXPECT_NEAR(mass(m, b), 0.03916, 1e-5) << b;
  // The ankle bodies are the unnamed children of aux_1..aux_4.
  for (const char* aux : {"aux_1", "aux_2", "aux_3", "aux_4"}) {
    const int parent = mj_name2id(&m, mjOBJ_BODY, aux);
    int child = -1;
    for (int b = 0; b < m.nbody; ++b)
      if (m.body_parentid[b] == parent) child = b;
    ASSERT_GE(child, 0) << aux;
    EXPECT_NEAR(m.body_mass[child], 0.06759, 1e-5) << aux;
  }
  const double deg = std::numbers::pi / 180;
  for (const char* hip : {"hip_1", "hip_2", "hip_3", "hip_4"}) {
    EXPECT_NEAR(range(m, hip).first, -30 * deg, 1e-12) << hip;
    EXPECT_NEAR(range(m, hip).second, 30 * deg, 1e-12) << hip;
  }
  for (const auto& [ankle, lo] : {std::pair{"ankle_1", 30.0}, std::pair{"ankle_4", 30.0},
                                  std::pair{"ankle_2", -70.0}, std::pair{"ankle_3", -70.0}}) {
    EXPECT_NEAR(range(m, ankle).first, lo * deg, 1e-12) << ankle;
    EXPECT_NEAR(range(m, ankle).second, (lo + 40) * deg, 1e-12) << ankle;
  }
  const char* order[] = {"hip_4", "ankle_4", "hip_1", "ankle_1",
                         "hip_2", "ankle_2", "hip_3", "ankle_3"};
  for (int a = 0; a < 8; ++a) {
    EXPECT_EQ(m.actuator_trnid[2 * a], mj_name2id(&m, mjOBJ_JOINT, order[a])) << order[a];
    EXPECT_EQ(m.actuator_gear[6 * a], 150.0) << order[a];
  }
}

TEST(HalfCheetahDir, ObservationIsTorsoPositionThenStateAndResetIsPerturbed) {
  HalfCheetahDir e;
  e.seed(3);
  const Vector<double> o = e.reset();
  ASSERT_EQ(o.size(), 21);
  // Right after a reset the kinematics are fresh: the torso's x is the root slide's, its
  // height 0.7 plus the z slide.
  EXPECT_DOUBLE_EQ(o(0), o(3));
  EXPECT_NEAR(o(2), 0.7 + o(4), 1e-12);
  const Vector<double> q0 = e.simulation().qpos0();
  EXPECT_LE((o.segment(3, 9) - q0).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_GT((o.segment(3, 9) - q0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(o.tail(9).cwiseAbs().maxCoeff(), 0.0);  // qvel = 0.1 N(0, 1)
}

TEST(HalfCheetahDir, DenseRewardIsDirectionTimesVelocityMinusControlCost) {
  for (double d : {-1.0, 1.0}) {
    HalfCheetahDir e;
    e.seed(1);
    e.set_task(Vector<double>::Constant(1, d));
    Vector<double> o = e.reset();
    for (const double torque : {0.0, 0.5, -0.8}) {
      const Vector<double> a = Vector<double>::Constant(6, torque);
      for (int t = 0; t < 5; ++t) {
        const env::StepResult r = e.step(a);
        const double velocity = (r.observation(3) - o(3)) / 0.05;
        EXPECT_NEAR(r.reward, d * velocity - 0.05 * 6 * torque * torque, 1e-9);
        EXPECT_EQ(r.reward, *r.info.dense_reward);
        EXPECT_FALSE(r.info.success.has_value());
        o = r.observation;
      }
    }
  }
}

TEST(SparseHalfCheetahDir, PaysOnlyTheControlCostInsideTheZoneAndRevealsTheTaskOutside) {
  SparseHalfCheetahDir e;
  e.seed(2);
  e.set_task(Vector<double>::Constant(1, -1.0));
  e.reset();
  const Vector<double> a = Vector<double>::Constant(6, 0.5);
  const double ctrl = 0.05 * 6 * 0.25;
  env::StepResult r = e.step(a);
  EXPECT_NEAR(r.reward, -ctrl, 1e-12);
  EXPECT_NE(*r.info.dense_reward, r.reward);
  EXPECT_EQ(e.belief(), Vector<double>::Constant(2, 0.5));
  // Just inside and just outside x = -5 (the torso position the step leaves).
  for (const double x : {-4.9, -5.1}) {
    Vector<double> q = e.simulation().qpos(), v = Vector<double>::Zero(9);
    q(0) = x;
    e.set_state(q, v);
    r = e.step(a);
    const bool outside = std::abs(r.observation(0)) >= 5.0;
    EXPECT_EQ(outside, x < -5.0);
    EXPECT_NEAR(r.reward, outside ? *r.info.dense_reward : -ctrl, 1e-12) << x;
    EXPECT_EQ(e.belief(), outside ? Vector<double>({{1.0, 0.0}}) : Vector<double>::Constant(2, 0.5))
        << x;
  }
  // The belief stays revealed across an MDP reset in the same task, and a new task resets it.
  e.reset();
  EXPECT_EQ(e.belief(), Vector<double>({{1.0, 0.0}}));
  e.set_task(Vector<double>::Constant(1, 1.0));
  EXPECT_EQ(e.belief(), Vector<double>::Constant(2, 0.5));
  Vector<double> q = e.simulation().qpos();
  q(0) = 5.5;
  e.set_state(q, Vector<double>::Zero(9));
  e.step(a);
  EXPECT_EQ(e.belief(), Vector<double>({{0.0, 1.0}}));  // either side reveals d
}

TEST(AntGoal, ObservationHoldsTheContactForcesOnTheGround) {
  SparseAntGoal e;
  e.seed(4);
  e.set_task(Vector<double>{{2.0, 0.0}});
  const Vector<double> o0 = e.reset();
  ASSERT_EQ(o0.size(), 116);
  EXPECT_NEAR(o0(2), 0.75 + (o0(5) - 0.75), 1e-12);  // torso height = the free joint's z
  env::StepResult r;
  for (int t = 0; t < 30; ++t) r = e.step(Vector<double>::Zero(8));
  // Standing on the floor: non-zero external forces, their clipped squares are the cost.
  EXPECT_GT(e.external_force_norm2(), 1.0);
  const Vector<double> forces = r.observation.tail(84);
  EXPECT_GT((forces.array() != 0).count(), 6);
  EXPECT_LE(forces.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_TRUE(forces.head(6).isZero());  // the world body's row
  const double contact = 0.5e-3 * forces.squaredNorm();
  EXPECT_GT(contact, 0.0);
  EXPECT_NEAR(r.reward, -0.75 - contact, 1e-12);  // far from the goal, zero action
  EXPECT_EQ(r.info.success, false);
}

TEST(AntGoal, SparseRewardInsideTheGoalRadiusAndDenseRewardEverywhere) {
  SparseAntGoal sparse;
  AntGoal dense;
  for (auto* e : {static_cast<AntGoal*>(&sparse), &dense}) {
    e->seed(5);
    e->reset();
  }
  const Vector<double> a = Vector<double>::Constant(8, 0.3);
  int inside = 0, outside = 0;
  for (const double offset : {0.0, 0.5, 0.74, 0.76, 1.0, 2.5}) {
    const Vector<double> goal = sparse.torso_xy() + Vector<double>{{offset, 0.0}};
    sparse.set_task(goal);
    dense.set_task(goal);
    const env::StepResult s = sparse.step(a), d = dense.step(a);
    EXPECT_EQ(s.observation, d.observation);  // the same physics
    const Vector<double> xy = s.observation.head(2);
    const double dist = (xy - goal).norm();
    const double contact = 0.5e-3 * s.observation.tail(84).squaredNorm();
    const bool in = dist <= 0.75;
    (in ? inside : outside) += 1;
    EXPECT_EQ(*s.info.success, in) << offset;
    EXPECT_NEAR(s.reward, (in ? 1.0 - dist : -0.75) - 0.01 * 8 * 0.09 - contact, 1e-12) << offset;
    EXPECT_NEAR(d.reward, -(xy - goal).lpNorm<1>() - 0.1 * 8 * 0.09 - contact, 1e-12) << offset;
  }
  EXPECT_GE(inside, 2);
  EXPECT_GE(outside, 2);
}

TEST(AntGoal, GoalsAreUniformOnTheDiscOfRadiusThree) {
  const AntGoal e;
  Rng rng(11);
  int inner = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const Vector<double> g = e.sample_task(rng);
    EXPECT_LE(g.norm(), 3.0);
    inner += g.norm() <= 1.5;
  }
  EXPECT_NEAR(double(inner) / n, 0.25, 0.03);  // area (1.5 / 3)^2
}

template <class E>
std::string bytes_of(E& e) {
  std::ostringstream s(std::ios::binary);
  ArchiveWriter ar(s);
  ar("env", e);
  ar.finish();
  return s.str();
}

template <class E>
void same_seed_copies_and_checkpoints_agree(Index action_dim) {
  E a, b;
  a.seed(9);
  b.seed(9);
  EXPECT_EQ(a.reset(), b.reset());
  E c;
  c.seed(10);
  EXPECT_NE(a.reset(), c.reset());
  b.reset();
  Rng rng(1);
  const auto act = [&] { return Vector<double>(Vector<double>::Random(action_dim)); };
  for (int t = 0; t < 10; ++t) {
    const Vector<double> x = act();
    EXPECT_EQ(a.step(x).observation, b.step(x).observation);
  }
  E copy = a;  // one mjData per copy
  const std::string saved = bytes_of(a);
  std::vector<Vector<double>> actions;
  for (int t = 0; t < 10; ++t) actions.push_back(act());
  std::vector<env::StepResult> ahead;
  for (const auto& x : actions) ahead.push_back(a.step(x));
  E restored;
  {
    std::istringstream in(saved, std::ios::binary);
    ArchiveReader ar(in);
    ar("env", restored);
    ar.finish();
  }
  for (std::size_t t = 0; t < actions.size(); ++t) {
    const env::StepResult from_copy = copy.step(actions[t]), from_file = restored.step(actions[t]);
    EXPECT_EQ(from_copy.observation, ahead[t].observation) << t;
    EXPECT_EQ(from_file.observation, ahead[t].observation) << t;
    EXPECT_EQ(from_file.reward, ahead[t].reward) << t;
  }
}

TEST(MujocoTasks, SameSeedSameStepsAndCopiesAndCheckpointsContinueExactly) {
  same_seed_copies_and_checkpoints_agree<SparseHalfCheetahDir>(6);
  same_seed_copies_and_checkpoints_agree<SparseAntGoal>(8);
}

TEST(MujocoTasks, VecEnvGivesEveryCopyItsOwnResetNoise) {
  env::VecEnv<SparseHalfCheetahDir> v(SparseHalfCheetahDir{}, 4, 7);
  const Matrix<double> o = v.reset();
  for (Index i = 1; i < 4; ++i) EXPECT_NE(o.col(i), o.col(0));
  env::VecEnv<SparseHalfCheetahDir> w(SparseHalfCheetahDir{}, 4, 7);
  EXPECT_EQ(w.reset(), o);
  const env::VecStep s = v.step(Matrix<double>::Zero(6, 4));
  ASSERT_EQ(s.beliefs.rows(), 2);
  EXPECT_EQ(s.beliefs, Matrix<double>::Constant(2, 4, 0.5));
}

TEST(SparseAntGoal, SixEpisodesPerTaskWithTheDoneFlag) {
  env::VecEnv<SparseAntGoal> v(SparseAntGoal{}, 1, 3, {.episodes_per_task = 6});
  EXPECT_EQ(v.observation_dim(), 117);
  EXPECT_EQ(v.horizon(), 1200);
  v.reset();
  int episode_ends = 0;
  for (Index t = 0; t < 1200; ++t) {
    const env::VecStep s = v.step(Matrix<double>::Zero(8, 1));
    EXPECT_EQ(s.observations(116, 0), s.done_mdp(0));
    EXPECT_EQ(s.time_limit(0), s.done_mdp(0));  // TimeLimit truncations
    episode_ends += int(s.done_mdp(0));
    EXPECT_EQ(s.done(0), t == 1199 ? 1.0 : 0.0);
  }
  EXPECT_EQ(episode_ends, 6);
}

// Stepping, restarting an MDP episode and resetting with a new task allocate nothing once
// the first meta-episode has sized every buffer (one and two threads).
TEST(MujocoTasks, VecEnvStepsWithoutAllocating) {
  if (!test::AllocationCounter::supported()) GTEST_SKIP() << "counted on glibc only";
  for (unsigned threads : {1u, 2u}) {
    SCOPED_TRACE(testing::Message() << threads << " threads");
    EXPECT_EQ(test::vec_env_allocations(SparseHalfCheetahDir{}, threads, 2,
                                        Matrix<double>::Constant(6, 4, 0.3)),
              0u);
    EXPECT_EQ(test::vec_env_allocations(HalfCheetahDir{}, threads, 1,
                                        Matrix<double>::Constant(6, 4, -0.3)),
              0u);
    EXPECT_EQ(
        test::vec_env_allocations(SparseAntGoal{}, threads, 2, Matrix<double>::Constant(8, 4, 0.2)),
        0u);
    EXPECT_EQ(test::vec_env_allocations(AntGoal{}, threads, 1, Matrix<double>::Constant(8, 4, 0.1)),
              0u);
  }
}

TEST(MujocoTasks, BadActionsAreRefusedOrClampedAndDivergenceIsAnError) {
  SparseHalfCheetahDir e;
  e.reset();
  Vector<double> nan = Vector<double>::Zero(6);
  nan(2) = std::nan("");
  EXPECT_NE(error_of([&] { e.step(nan); }).find("not finite"), std::string::npos);
  EXPECT_NE(error_of([&] { e.step(Vector<double>::Zero(5)); }).find("expected an action of 6"),
            std::string::npos);
  EXPECT_NE(error_of([&] { e.step(Vector<double>::Constant(6, 1e200)); }).find("control cost"),
            std::string::npos);
  // Out of range: the simulator clamps to [-1, 1]; the control cost is on the action as given.
  SparseHalfCheetahDir x, y;
  x.seed(1);
  y.seed(1);
  x.reset();
  y.reset();
  const env::StepResult big = x.step(Vector<double>::Constant(6, 5.0));
  const env::StepResult one = y.step(Vector<double>::Constant(6, 1.0));
  EXPECT_EQ(big.observation, one.observation);
  EXPECT_NEAR(one.reward - big.reward, 0.05 * 6 * (25.0 - 1.0), 1e-9);
  // A state that blows up: MuJoCo resets it; the step reports the divergence and its number.
  e.reset();
  e.step(Vector<double>::Zero(6));
  e.set_state(e.simulation().qpos(), Vector<double>::Constant(9, 1e11));
  const std::string msg = error_of([&] { e.step(Vector<double>::Zero(6)); });
  EXPECT_NE(msg.find("step 2 of the episode"), std::string::npos) << msg;
  EXPECT_NE(msg.find("diverged"), std::string::npos) << msg;
  // Bad tasks.
  EXPECT_NE(error_of([&] { e.set_task(Vector<double>::Constant(1, 0.5)); }).find("-1 or +1"),
            std::string::npos);
  SparseAntGoal ant;
  EXPECT_NE(error_of([&] { ant.set_task(Vector<double>::Constant(3, 0.0)); }).find("2 finite"),
            std::string::npos);
}

TEST(SparseHalfCheetahDir, StrategyMetricsTellTheSideReachedFirst) {
  const SparseHalfCheetahDir e;
  train::EvalReport rep;
  const auto record = [](double d, std::vector<double> xs) {
    train::EpisodeRecord r;
    r.task = Vector<double>::Constant(1, d);
    r.observations = Matrix<double>::Zero(21, Index(xs.size()));
    for (std::size_t t = 0; t < xs.size(); ++t) r.observations(0, Index(t)) = xs[t];
    return r;
  };
  rep.records.push_back(record(1.0, {0, -3, -5.5, -1, 4, 6.5}));  // wrong side, then the goal
  rep.records.push_back(record(-1.0, {0, -2, -5, -7}));           // straight to the goal
  rep.records.push_back(record(1.0, {0, 2, 1, 0}));               // stays in the zone
  const train::StrategyMetrics m = train::strategy_of(e, rep);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0].first, "reached_goal_side");
  EXPECT_DOUBLE_EQ(m[0].second, 2.0 / 3);
  EXPECT_EQ(m[1].first, "wrong_side_first");
  EXPECT_DOUBLE_EQ(m[1].second, 1.0 / 3);
  EXPECT_DOUBLE_EQ(m[2].second, (6.5 + 7 + 0) / 3);
}

}  // namespace
}  // namespace hyperx
