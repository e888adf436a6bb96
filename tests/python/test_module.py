"""The Python module end to end: build, train with Python callbacks, evaluate, save and load,
act step by step, errors. Run by CTest (python_module) with the module on PYTHONPATH:

    python3 tests/python/test_module.py <scratch dir> [hyperx-train]
"""
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import unittest

import numpy as np

import hyperx

SCRATCH = sys.argv.pop(1) if len(sys.argv) > 1 else "/tmp/hyperx_python_test"
TRAINER = sys.argv.pop(1) if len(sys.argv) > 1 else None

# A small agent: a few iterations of 4 x 30 steps (as the C++ deployment tests).
SMALL = {
    "num_processes": 4,
    "precollect_len": 0,
    "policy_num_steps": 30,
    "eval_interval": 2,
    "eval_tasks": 3,
    "save_interval": 2,
    "policy_layers": [16],
    "latent_dim": 3,
    "encoder_gru_hidden_size": 8,
    "reward_decoder_layers": [8],
    "state_decoder_layers": [8],
    "task_decoder_layers": [8],
    "layers_rpf_prior": [16],
    "layers_rpf_predictor": [16],
    "rpf_output_dim": 8,
    "rpf_batch_size": 16,
    "vae_batch_num_trajs": 4,
    "size_vae_buffer": 20,
    "num_frames": 600,
    "ppo_num_minibatch": 2,
}


def scratch(name):
    path = os.path.join(SCRATCH, name)
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(path)
    return path


def small(env="treasure_mountain", method="hyperx", seed=3, **overrides):
    return hyperx.Agent(env, method, seed=seed, config={**SMALL, **overrides})


class Catalogue(unittest.TestCase):
    def test_environments_methods_and_configurations(self):
        envs = dict(hyperx.environments())
        for name in ("treasure_mountain", "gridworld", "point_robot"):
            self.assertIn(name, envs)
        methods = dict(hyperx.methods())
        for name in ("hyperx", "varibad", "rl2", "humplik", "belief_oracle"):
            self.assertIn(name, methods)
        self.assertRegex(hyperx.__version__, r"^\d+\.\d+\.\d+$")
        c = hyperx.config("treasure_mountain", "hyperx", {"num_frames": 5e5, "latent_dim": 4})
        self.assertEqual(c["num_frames"], 5e5)
        self.assertEqual(c["latent_dim"], 4)
        self.assertEqual(c["env_name"], "treasure_mountain")
        fields = {f["name"]: f for f in hyperx.describe("gridworld", "varibad")}
        self.assertIn("num_frames", fields)
        self.assertTrue(fields["num_frames"]["doc"])

    def test_bad_input_says_what_was_expected(self):
        with self.assertRaisesRegex(hyperx.Error, "unknown method 'nope'; expected one of: hyperx"):
            hyperx.Agent("treasure_mountain", "nope")
        with self.assertRaisesRegex(hyperx.Error, "unknown preset 'moon'"):
            hyperx.Agent("moon")
        with self.assertRaisesRegex(hyperx.Error, "latent_dimm"):
            hyperx.Agent("treasure_mountain", config={"latent_dimm": 3})
        with self.assertRaisesRegex(hyperx.Error, "num_frames"):
            hyperx.Agent("treasure_mountain", config={"num_frames": -1})
        with self.assertRaisesRegex(hyperx.Error, "latent_dim: expected a bool, a number"):
            hyperx.Agent("treasure_mountain", config={"latent_dim": {}})
        with self.assertRaisesRegex(hyperx.Error, "needs an environment with an exact belief"):
            hyperx.Agent("treasure_mountain", "belief_oracle")
        with self.assertRaisesRegex(hyperx.Error, "threads: expected a number of threads"):
            hyperx.Agent("treasure_mountain", threads=0)
        with self.assertRaisesRegex(hyperx.Error, "is not a directory"):
            hyperx.load_run(os.path.join(SCRATCH, "no_such_run"))
        # hyperx.Error is a ValueError: code that catches those catches it.
        self.assertTrue(issubclass(hyperx.Error, ValueError))


class Training(unittest.TestCase):
    def test_callbacks_history_and_determinism(self):
        seen, reports = [], []
        agent = small()
        history = agent.train(on_iteration=lambda st: seen.append(st["frames"]),
                              on_evaluation=reports.append)
        self.assertTrue(agent.done)
        self.assertEqual(agent.frames, 600)
        self.assertEqual(seen, [120.0 * k for k in range(1, 6)])
        it = history["iterations"]
        np.testing.assert_array_equal(it["frames"], seen)
        self.assertEqual(it["iteration"].dtype, np.float64)
        for name in ("train_reward", "vae_loss", "ppo_value_loss", "bonus", "seconds_rollout"):
            self.assertEqual(it[name].shape, (5,), name)
            self.assertTrue(np.all(np.isfinite(it[name])), name)
        ev = history["evaluations"]
        np.testing.assert_array_equal(ev["iteration"], [2, 4, 5])  # every 2nd and the last
        self.assertEqual(len(reports), 3)
        self.assertEqual(reports[-1].returns.shape, (1, 3))  # 1 episode x 3 tasks
        self.assertAlmostEqual(ev["return_ep1"][-1], reports[-1].returns.mean())
        # Treasure Mountain's strategy metrics are in the evaluations.
        self.assertTrue(any(k.startswith("climbed") for k in reports[-1].strategy), reports[-1].strategy)

        # Same seed, same configuration: the same numbers, bit for bit.
        again = small().train()
        np.testing.assert_array_equal(again["iterations"]["train_reward"], it["train_reward"])
        np.testing.assert_array_equal(again["evaluations"]["return_ep1"], ev["return_ep1"])
        other = small(seed=4).train()
        self.assertFalse(np.array_equal(other["iterations"]["train_reward"], it["train_reward"]))

    @unittest.skipUnless(TRAINER, "no hyperx-train given")
    def test_the_same_run_as_hyperx_train(self):
        """The module trains the agent hyperx-train trains: the same metrics.csv, bit for bit
        (the wall-time column aside)."""
        cli, py = scratch("cli_run"), scratch("py_run")
        os.rmdir(cli)
        subprocess.run([TRAINER, "--env", "treasure_mountain", "--method", "hyperx", "--seed", "5",
                        "--frames", "24000", "--set", "eval_interval=2", "--out", cli],
                       check=True, stdout=subprocess.DEVNULL)
        hyperx.Agent("treasure_mountain", "hyperx", seed=5,
                     config={"num_frames": 24000, "eval_interval": 2}).train(dir=py)

        def without_wall_time(run):
            with open(os.path.join(run, "metrics.csv")) as f:
                rows = [line.rstrip("\n").split(",") for line in f]
            column = rows[0].index("wall_time")
            return [r[:column] + r[column + 1:] for r in rows]

        ours = without_wall_time(py)
        self.assertEqual(len(ours), 6)  # the header and 5 evaluations
        self.assertEqual(ours, without_wall_time(cli))

    def test_a_callback_stops_training_and_its_exception_comes_through_after_the_checkpoint(self):
        agent = small(num_frames=6000)
        history = agent.train(on_iteration=lambda st: st["iteration"] >= 3)
        self.assertEqual(agent.iteration, 3)
        self.assertEqual(len(history["iterations"]["frames"]), 3)

        run = scratch("failing_hook")
        agent = small(num_frames=6000)

        def hook(st):
            if st["iteration"] == 3:
                raise RuntimeError("stop here")

        with self.assertRaisesRegex(RuntimeError, "stop here"):
            agent.train(on_iteration=hook, dir=run)
        # The run ended as on any stop: the checkpoint of iteration 3 is saved and loads.
        self.assertEqual(hyperx.load_run(run).iteration, 3)

    def test_ctrl_c_stops_after_the_iteration_and_saves(self):
        run = scratch("interrupted")
        agent = small(num_frames=1e6)
        timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
        timer.start()
        with self.assertRaises(KeyboardInterrupt):
            agent.train(dir=run)  # the GIL is released while it trains: the timer runs
        timer.join()
        self.assertFalse(agent.done)
        self.assertGreater(agent.iteration, 0)
        self.assertEqual(hyperx.load_run(run).iteration, agent.iteration)

    def test_run_folder_load_and_resume(self):
        run = scratch("run")
        agent = small(num_frames=480)
        agent.train(dir=run, keep=1)
        for f in ("config.json", "metrics.csv", "iterations.jsonl", "checkpoint/agent.bin"):
            self.assertTrue(os.path.exists(os.path.join(run, f)), f)
        metrics = hyperx.read_metrics(run)
        np.testing.assert_array_equal(metrics["iteration"], [2, 4])
        self.assertTrue(np.all(np.isfinite(metrics["return_ep1"])))

        loaded = hyperx.load_run(run)
        self.assertEqual((loaded.env, loaded.method, loaded.seed), ("treasure_mountain", "hyperx", 3))
        self.assertEqual(loaded.frames, agent.frames)
        self.assertEqual(loaded.config, agent.config)
        a, b = agent.evaluate(tasks=5, seed=9), loaded.evaluate(tasks=5, seed=9)
        np.testing.assert_array_equal(a.returns, b.returns)

        # Extended and trained on in the same folder: the same as one uninterrupted run.
        loaded.extend(720)
        loaded.train(dir=run)
        straight = small(num_frames=720)
        straight.train()
        np.testing.assert_array_equal(loaded.evaluate(5, 9).returns, straight.evaluate(5, 9).returns)
        self.assertEqual(len(hyperx.read_metrics(run)["iteration"]), 3)

        saved = scratch("saved")
        straight.save(saved)
        self.assertEqual(hyperx.load_run(saved).frames, 720)


class Deployment(unittest.TestCase):
    def acts_as_the_evaluation(self, agent):
        """The actor in its own environment takes the evaluation's actions, bit for bit."""
        actor, bamdp = agent.actor(), agent.environment(seed=5)
        self.assertEqual(actor.observation_dim, bamdp.observation_dim)
        for seed in (21, 22):
            record = agent.evaluate(tasks=1, seed=seed, record=1).records[0]
            obs = bamdp.reset(record["task"])
            np.testing.assert_array_equal(obs, record["observations"][:, 0])
            action, rewards, done = actor.reset(obs), [], False
            while not done:
                obs, reward, done, info = bamdp.step(action)
                rewards.append(reward)
                np.testing.assert_array_equal(obs, record["observations"][:, len(rewards)])
                action = actor.act(obs, reward)
            np.testing.assert_array_equal(rewards, record["rewards"])
            self.assertEqual(actor.steps, len(rewards))
            self.assertEqual(len(rewards), bamdp.horizon)
        return actor, bamdp

    def test_discrete_and_continuous_actions(self):
        grid = small("gridworld", num_frames=360)
        grid.train()
        self.assertTrue(grid.discrete_actions)
        actor, bamdp = self.acts_as_the_evaluation(grid)
        action = actor.reset(bamdp.reset())
        self.assertIsInstance(action, int)
        self.assertTrue(0 <= action < grid.action_size)
        mean, logvar = actor.belief
        self.assertEqual(mean.shape, (3,))  # latent_dim
        self.assertEqual(logvar.shape, (3,))

        tm = small(num_frames=360)
        tm.train()
        self.assertFalse(tm.discrete_actions)
        self.acts_as_the_evaluation(tm)

        robot = small("point_robot", "varibad", num_frames=360)  # 3 MDP episodes per task
        robot.train()
        actor, bamdp = self.acts_as_the_evaluation(robot)
        self.assertEqual(bamdp.episodes_per_task, 3)
        action = actor.reset(bamdp.reset())
        self.assertIsInstance(action, np.ndarray)
        self.assertEqual(action.shape, (robot.action_size,))
        _, _, _, info = bamdp.step(action)
        self.assertIn("done_mdp", info)

    def test_bad_steps_say_what_was_expected(self):
        agent = small("gridworld")
        actor, bamdp = agent.actor(), agent.environment()
        with self.assertRaisesRegex(hyperx.Error, "call reset\\(observation\\) first"):
            actor.act(np.zeros(actor.observation_dim), 0.0)
        with self.assertRaisesRegex(hyperx.Error, "call reset\\(\\) first"):
            bamdp.step(0)
        obs = bamdp.reset()
        with self.assertRaisesRegex(hyperx.Error, "expected an observation of"):
            actor.reset(np.zeros(actor.observation_dim + 1))
        with self.assertRaisesRegex(hyperx.Error, "not finite"):
            actor.reset(np.full(actor.observation_dim, math.nan))
        with self.assertRaisesRegex(hyperx.Error, r"expected an action in \[0, 5\)"):
            bamdp.step(7)
        with self.assertRaisesRegex(hyperx.Error, "expected an int action"):
            bamdp.step(1.5)
        with self.assertRaisesRegex(hyperx.Error, "expected a task of 6 finite entries"):
            bamdp.reset([1.0, 2.0, 3.0])
        actor.reset(obs)
        with self.assertRaisesRegex(hyperx.Error, "reward inf is not finite"):
            actor.act(obs, math.inf)
        tm = small()
        with self.assertRaisesRegex(hyperx.Error, "expected an action of 2 entries, got 3"):
            env = tm.environment()
            env.reset()
            env.step([0.0, 0.0, 0.0])

    def test_the_belief_oracle_is_not_deployed(self):
        if "sparse_cheetah_dir" not in dict(hyperx.environments()):
            self.skipTest("this build has no MuJoCo")
        oracle = hyperx.Agent("sparse_cheetah_dir", "belief_oracle", config={"num_processes": 2})
        with self.assertRaisesRegex(hyperx.Error, "true posterior"):
            oracle.actor()


if __name__ == "__main__":
    unittest.main(verbosity=2)
