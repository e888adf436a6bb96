// The Python module `hyperx`: every environment and method of hyperx-train by name, trained
// with Python callables as callbacks, evaluated, saved and loaded as run folders, and deployed
// step by step with its belief; statistics come back as numpy arrays (docs/python.md).
//
//   import hyperx
//   agent = hyperx.Agent("treasure_mountain", "hyperx", seed=73, config={"num_frames": 2e5})
//   history = agent.train(dir="runs/tm", on_iteration=lambda stats: stats["frames"] > 1e5)
//   report = agent.evaluate(tasks=100, seed=7)        # report.returns: episodes x tasks
//
// The agents are compiled once, in the trainers' library (examples/any_agent_model.hpp); this
// translation unit holds only the bindings.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <hyperx/version.hpp>

#include "any_agent.hpp"

namespace py = pybind11;

namespace hyperx::python {

using cli::AnyActor;
using cli::AnyAgent;
using cli::AnyEnv;

// ---- configurations ---------------------------------------------------------------------

/// A Python value as the text train::set_field parses: True/False, numbers, lists, None, str.
std::string field_text(const std::string& key, const py::handle& v) {
  if (v.is_none()) return "none";
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v);
  if (py::isinstance<py::float_>(v)) return py::repr(v);
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string s = "[";
    for (const py::handle& item : v) s += (s.size() > 1 ? ", " : "") + field_text(key, item);
    return s + "]";
  }
  throw Error(key + ": expected a bool, a number, a list of numbers, None or a string, got " +
              std::string(py::str(py::type::of(v).attr("__name__"))));
}

/// The preset of `env` for `method` with the overrides in `config` (a dict of field names).
train::AgentConfig configuration(const std::string& env, const std::string& method,
                                 const py::dict& config) {
  cli::check_method(method);
  train::AgentConfig c = presets::by_name(env, method);
  for (const auto& [key, value] : config) {
    const std::string k = py::str(key);
    train::set_field(c, k, field_text(k, value));
  }
  return c;
}

/// The configuration as a dict (through its JSON form, so the types are JSON's).
py::object as_dict(const train::AgentConfig& c) {
  return py::module_::import("json").attr("loads")(train::to_json(c));
}

// ---- statistics as numbers --------------------------------------------------------------

/// The named numbers of one iteration, under the names of iterations.jsonl.
std::vector<std::pair<std::string, double>> named(const train::IterationStats& st) {
  std::vector<std::pair<std::string, double>> v = {
      {"iteration", double(st.iteration)},
      {"frames", st.frames},
      {"updated", st.updated ? 1.0 : 0.0},
      {"train_reward", st.reward_raw},
      {"train_reward_normalised", st.reward_normalised},
      {"belief_mean", st.belief_mean},
      {"belief_logvar", st.belief_logvar},
      {"bonus", st.bonus}};
  for (const auto& [name, value] : st.bonus_parts) v.emplace_back("bonus_" + name, value);
  const auto& p = st.ppo;
  const auto& e = st.vae;
  for (auto&& kv :
       std::vector<std::pair<std::string, double>>{{"ppo_value_loss", p.value_loss},
                                                   {"ppo_action_loss", p.action_loss},
                                                   {"ppo_entropy", p.entropy},
                                                   {"ppo_approx_kl", p.approx_kl},
                                                   {"ppo_clip_fraction", p.clip_fraction},
                                                   {"vae_loss", e.total},
                                                   {"vae_reward", e.reward},
                                                   {"vae_state", e.state},
                                                   {"vae_task", e.task},
                                                   {"vae_kl", e.kl},
                                                   {"rnd_loss", st.rnd_loss},
                                                   {"seconds_rollout", st.times.rollout},
                                                   {"seconds_bonus", st.times.bonus},
                                                   {"seconds_ppo", st.times.ppo},
                                                   {"seconds_vae", st.times.vae},
                                                   {"seconds_rnd", st.times.rnd}})
    v.push_back(std::move(kv));
  return v;
}

/// The named numbers of one evaluation, under the names of metrics.csv.
std::vector<std::pair<std::string, double>> named(const train::EvalReport& r) {
  std::vector<std::pair<std::string, double>> v = {{"iteration", double(r.iteration)},
                                                   {"frames", r.frames}};
  for (Index k = 0; k < r.episodes(); ++k) {
    const train::Summary s = r.episode_return(k);
    v.emplace_back("return_ep" + std::to_string(k + 1), s.mean);
    v.emplace_back("return_ci95_ep" + std::to_string(k + 1), s.ci95);
  }
  if (r.has_success())
    for (Index k = 0; k < r.episodes(); ++k)
      v.emplace_back("success_ep" + std::to_string(k + 1), r.success_rate(k));
  for (const auto& kv : r.strategy) v.push_back(kv);
  v.emplace_back("meta_return", r.meta_return().mean);
  return v;
}

py::dict as_dict(const std::vector<std::pair<std::string, double>>& items) {
  py::dict d;
  for (const auto& [name, value] : items) d[py::str(name)] = value;
  return d;
}

/// Columns of numbers, one per name, in the order first seen (a name missing from a row,
/// such as a bonus part before the first update, is NaN there).
class Columns {
 public:
  void add(const std::vector<std::pair<std::string, double>>& row) {
    for (const auto& [name, value] : row) {
      auto [it, fresh] = index_.try_emplace(name, columns_.size());
      if (fresh) columns_.emplace_back(name, std::vector<double>(rows_, std::nan("")));
      columns_[it->second].second.push_back(value);
    }
    ++rows_;
    for (auto& [name, column] : columns_) column.resize(rows_, std::nan(""));
  }
  [[nodiscard]] py::dict arrays() const {
    py::dict d;
    for (const auto& [name, column] : columns_)
      d[py::str(name)] = py::array_t<double>(py::ssize_t(column.size()), column.data());
    return d;
  }

 private:
  std::map<std::string, std::size_t> index_;
  std::vector<std::pair<std::string, std::vector<double>>> columns_;
  std::size_t rows_ = 0;
};

/// metrics.csv of a run folder as columns of numbers (NaN for an empty cell).
py::dict read_metrics(const std::filesystem::path& dir) {
  const std::filesystem::path file = std::filesystem::is_directory(dir) ? dir / "metrics.csv" : dir;
  std::ifstream in(file);
  detail::require(bool(in), "read_metrics: cannot read '", file.string(), "'");
  std::string line;
  detail::require(bool(std::getline(in, line)), "read_metrics: '", file.string(),
                  "' is empty (the run has not evaluated yet)");
  const std::vector<std::string> header = cli::split_csv(line);
  std::vector<std::vector<double>> columns(header.size());
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = cli::split_csv(line);
    if (cells.size() < header.size()) continue;  // a row cut short by a crash
    for (std::size_t i = 0; i < header.size(); ++i) {
      double x = std::nan("");
      try {
        if (!cells[i].empty()) x = std::stod(cells[i]);
      } catch (const std::exception&) {
      }
      columns[i].push_back(x);
    }
  }
  py::dict d;
  for (std::size_t i = 0; i < header.size(); ++i)
    d[py::str(header[i])] = py::array_t<double>(py::ssize_t(columns[i].size()), columns[i].data());
  return d;
}

// ---- actions ----------------------------------------------------------------------------

/// A Python action (an int for discrete actions, a sequence of numbers otherwise) in the
/// interface's vector form.
Vector<double> action_in(bool discrete, const py::handle& a) {
  if (discrete) {
    detail::require(py::hasattr(a, "__index__"),
                    "expected an int action (the index of a discrete action), got ",
                    std::string(py::str(py::type::of(a).attr("__name__"))));
    const auto index = py::reinterpret_borrow<py::object>(a.attr("__index__")()).cast<long long>();
    return Vector<double>::Constant(1, double(index));
  }
  return a.cast<Vector<double>>();
}

py::object action_out(bool discrete, const Vector<double>& a) {
  if (discrete) return py::int_(static_cast<long long>(a(0)));
  return py::cast(a);
}

// ---- the classes ------------------------------------------------------------------------

/// An Actor with the agent it acts for (kept alive by Python) and its action kind.
struct PyActor {
  std::unique_ptr<AnyActor> actor;
  bool discrete = false;
};

struct PyEnv {
  std::unique_ptr<AnyEnv> env;
  bool discrete = false;
};

py::dict step_info(const env::BamdpStep& s) {
  py::dict info;
  info["done_mdp"] = s.done_mdp;
  info["time_limit"] = s.time_limit;
  info["restarted"] = s.restarted;
  if (s.restarted) info["start_observation"] = s.start_observation;
  info["task"] = s.info.task;
  if (s.info.success) info["success"] = *s.info.success;
  if (s.info.dense_reward) info["dense_reward"] = *s.info.dense_reward;
  if (s.info.sparse_reward) info["sparse_reward"] = *s.info.sparse_reward;
  return info;
}

py::list records_of(const train::EvalReport& r) {
  py::list out;
  for (const train::EpisodeRecord& e : r.records) {
    py::dict d;
    d["task"] = e.task;
    d["observations"] = e.observations;
    d["rewards"] = py::array_t<double>(py::ssize_t(e.rewards.size()), e.rewards.data());
    std::vector<long long> ep(e.episode.begin(), e.episode.end());
    d["episode"] = py::array_t<long long>(py::ssize_t(ep.size()), ep.data());
    out.append(std::move(d));
  }
  return out;
}

/// Agent.train: the hooks hold the GIL only while they run Python; Ctrl-C (or any signal
/// Python handles) stops training after the current iteration like an exception from a hook.
py::dict train(AnyAgent& agent, const py::object& on_iteration, const py::object& on_evaluation,
               const py::object& dir, bool progress, Index keep, bool tensorboard) {
  cli::TrainOptions t;
  Columns iterations, evaluations;
  t.on_iteration = [&](const train::IterationStats& st) {
    py::gil_scoped_acquire gil;
    iterations.add(named(st));
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (on_iteration.is_none()) return false;
    return py::bool_(on_iteration(as_dict(named(st)))).cast<bool>();
  };
  t.on_evaluation = [&](const train::EvalReport& r) {
    py::gil_scoped_acquire gil;
    evaluations.add(named(r));
    if (!on_evaluation.is_none()) on_evaluation(r);
  };
  if (!dir.is_none()) t.dir = dir.cast<std::filesystem::path>();
  detail::require(keep >= 0, "train: keep = ", keep, " must be >= 0");
  detail::require(!tensorboard || !t.dir.empty(), "train: tensorboard needs a dir");
  t.progress = progress;
  t.keep = keep;
  t.tensorboard = tensorboard;
  {
    py::gil_scoped_release nogil;
    agent.train(t);
  }
  py::dict history;
  history["iterations"] = iterations.arrays();
  history["evaluations"] = evaluations.arrays();
  return history;
}

}  // namespace hyperx::python

PYBIND11_MODULE(hyperx, m) {
  using namespace hyperx;
  using namespace hyperx::python;
  m.doc() =
      "HyperX and VariBAD meta-reinforcement learning (hyperx C++ library): every environment "
      "and method of hyperx-train by name.";
  m.attr("__version__") = version_string;
  py::register_exception<Error>(m, "Error", PyExc_ValueError);

  m.def(
      "environments",
      [] {
        std::vector<std::pair<std::string, std::string>> out;
        for (const presets::Preset& p : presets::all())
          if (cli::have_mujoco || (p.name != "sparse_cheetah_dir" && p.name != "sparse_ant_goal"))
            out.emplace_back(p.name, p.description);
        return out;
      },
      "The environments of this build: (name, description) pairs.");
  m.def(
      "methods",
      [] {
        std::vector<std::pair<std::string, std::string>> out;
        for (const cli::Choice& c : cli::methods()) out.emplace_back(c.name, c.description);
        return out;
      },
      "The methods (agent compositions): (name, description) pairs.");
  m.def(
      "config",
      [](const std::string& env, const std::string& method, const py::dict& overrides) {
        return as_dict(configuration(env, method, overrides));
      },
      py::arg("env"), py::arg("method") = "hyperx", py::arg("overrides") = py::dict(),
      "The configuration of `method` on `env` (its preset, then `overrides`) as a dict.");
  m.def(
      "describe",
      [](const std::string& env, const std::string& method) {
        std::vector<py::dict> out;
        for (const train::FieldInfo& f : train::describe(presets::by_name(env, method))) {
          py::dict d;
          d["name"] = f.name, d["value"] = f.value, d["doc"] = f.doc, d["range"] = f.range;
          out.push_back(std::move(d));
        }
        return out;
      },
      py::arg("env"), py::arg("method") = "hyperx",
      "Every configuration field of the preset: name, value, documentation and valid range.");
  m.def("read_metrics", &read_metrics, py::arg("dir"),
        "A run folder's metrics.csv (one row per evaluation) as a dict of numpy arrays.");

  py::class_<train::EvalReport>(m, "Report",
                                "An evaluation: one meta-episode per task, deterministic actions.")
      .def_readonly("frames", &train::EvalReport::frames)
      .def_readonly("iteration", &train::EvalReport::iteration)
      .def_property_readonly(
          "returns", [](const train::EvalReport& r) { return r.returns; },
          "episodes x tasks: the return of each MDP episode")
      .def_property_readonly(
          "success",
          [](const train::EvalReport& r) -> py::object {
            if (!r.has_success()) return py::none();
            return py::cast(r.success);
          },
          "episodes x tasks: 1 where the episode succeeded (None where undefined)")
      .def_property_readonly(
          "meta_return", [](const train::EvalReport& r) { return r.meta_return().mean; },
          "the mean return of a whole meta-episode")
      .def_property_readonly(
          "strategy",
          [](const train::EvalReport& r) {
            return as_dict(
                std::vector<std::pair<std::string, double>>(r.strategy.begin(), r.strategy.end()));
          },
          "the strategy metrics (when every task was recorded)")
      .def_property_readonly("records", &records_of,
                             "the recorded meta-episodes: task, observations (dim x steps+1), "
                             "rewards, episode of each step")
      .def(
          "summary", [](const train::EvalReport& r) { return as_dict(named(r)); },
          "the numbers metrics.csv records of an evaluation, as a dict");

  py::class_<PyActor>(m, "Actor", "The trained policy step by step, with its belief.")
      .def_property_readonly("observation_dim",
                             [](const PyActor& a) { return a.actor->observation_dim(); })
      .def_property_readonly("steps", [](const PyActor& a) { return a.actor->steps(); })
      .def_property_readonly(
          "belief",
          [](const PyActor& a) {
            return py::make_tuple(Vector<double>(a.actor->belief_mean().col(0)),
                                  Vector<double>(a.actor->belief_logvar().col(0)));
          },
          "(mean, log-variance) of the belief after the last step")
      .def(
          "reset",
          [](PyActor& a, const Vector<double>& observation, const py::object& task) {
            const Vector<double> t =
                task.is_none() ? Vector<double>() : task.cast<Vector<double>>();
            return action_out(a.discrete, a.actor->reset(observation, t));
          },
          py::arg("observation"), py::arg("task") = py::none(),
          "Starts a meta-episode (the belief is the prior); returns the first action.")
      .def(
          "act",
          [](PyActor& a, const Vector<double>& observation, double reward) {
            return action_out(a.discrete, a.actor->act(observation, reward));
          },
          py::arg("observation"), py::arg("reward"),
          "Takes in the last step's observation and reward; returns the next action.");

  py::class_<PyEnv>(m, "Env", "The agent's BAMDP: its environment, k MDP episodes per task.")
      .def_property_readonly("observation_dim",
                             [](const PyEnv& e) { return e.env->observation_dim(); })
      .def_property_readonly("horizon", [](const PyEnv& e) { return e.env->horizon(); })
      .def_property_readonly("episodes_per_task",
                             [](const PyEnv& e) { return e.env->episodes_per_task(); })
      .def_property_readonly("task", [](const PyEnv& e) { return e.env->task(); })
      .def(
          "reset",
          [](PyEnv& e, const py::object& task) {
            return e.env->reset(task.is_none() ? Vector<double>() : task.cast<Vector<double>>());
          },
          py::arg("task") = py::none(),
          "A new meta-episode in a task drawn from the task distribution (or `task`); returns "
          "the first observation.")
      .def(
          "step",
          [](PyEnv& e, const py::handle& action) {
            const env::BamdpStep s = e.env->step(action_in(e.discrete, action));
            return py::make_tuple(s.observation, s.reward, s.done, step_info(s));
          },
          py::arg("action"), "One step: (observation, reward, done, info).");

  py::class_<AnyAgent>(m, "Agent", "A HyperX, VariBAD or baseline agent on one environment.")
      .def(py::init([](const std::string& env, const std::string& method, std::uint64_t seed,
                       const py::dict& config, unsigned threads) {
             cli::AgentSpec spec{.env = env,
                                 .method = method,
                                 .config = configuration(env, method, config),
                                 .seed = seed,
                                 .threads = threads,
                                 .load = {}};
             return cli::make_agent(spec);
           }),
           py::arg("env"), py::arg("method") = "hyperx", py::arg("seed") = 1,
           py::arg("config") = py::dict(), py::arg("threads") = 1,
           "Builds `method` on `env` from its preset with the overrides in `config`.")
      .def_property_readonly("env", &AnyAgent::env)
      .def_property_readonly("method", &AnyAgent::method)
      .def_property_readonly("seed", &AnyAgent::seed)
      .def_property_readonly("threads", &AnyAgent::threads)
      .def_property_readonly("frames", &AnyAgent::frames)
      .def_property_readonly("iteration", &AnyAgent::iteration)
      .def_property_readonly("elapsed", &AnyAgent::elapsed, "seconds of training")
      .def_property_readonly("done", &AnyAgent::done)
      .def_property_readonly("config", [](const AnyAgent& a) { return as_dict(a.config()); })
      .def_property_readonly("discrete_actions", &AnyAgent::discrete_actions)
      .def_property_readonly("action_size", &AnyAgent::action_size,
                             "the number of discrete actions, or the length of an action")
      .def("train", &python::train, py::arg("on_iteration") = py::none(),
           py::arg("on_evaluation") = py::none(), py::arg("dir") = py::none(),
           py::arg("progress") = false, py::arg("keep") = 0, py::arg("tensorboard") = false,
           "Meta-trains until num_frames or until on_iteration(stats) returns True. Returns "
           "{'iterations': {...}, 'evaluations': {...}}, each a dict of numpy arrays.")
      .def(
          "iterate",
          [](AnyAgent& a) {
            train::IterationStats st;
            {
              py::gil_scoped_release nogil;
              st = a.iterate();
            }
            return as_dict(named(st));
          },
          "One meta-training iteration; returns its statistics.")
      .def("evaluate", &AnyAgent::evaluate, py::arg("tasks") = 100, py::arg("seed") = 1,
           py::arg("record") = 0, py::call_guard<py::gil_scoped_release>(),
           "Evaluates on `tasks` fresh tasks of `seed`, recording the first `record`.")
      .def("extend", &AnyAgent::extend, py::arg("num_frames"),
           "Extends the run to num_frames in all (the schedules follow the new length).")
      .def("save", &AnyAgent::save, py::arg("dir"),
           "Saves the checkpoint into dir/checkpoint/ (with config.json for a new folder).")
      .def(
          "actor",
          [](const AnyAgent& a, bool deterministic, std::uint64_t seed) {
            return PyActor{a.actor({.deterministic = deterministic, .seed = seed}),
                           a.discrete_actions()};
          },
          py::arg("deterministic") = true, py::arg("seed") = 1, py::keep_alive<0, 1>(),
          "The policy step by step with its belief (deterministic: the most likely action).")
      .def(
          "environment",
          [](const AnyAgent& a, std::uint64_t seed) {
            return PyEnv{a.environment(seed), a.discrete_actions()};
          },
          py::arg("seed") = 1, "The agent's BAMDP, with its own stream of tasks from `seed`.");

  m.def(
      "load_run",
      [](const std::filesystem::path& dir, unsigned threads) {
        return cli::load_agent(dir, threads);
      },
      py::arg("dir"), py::arg("threads") = 1,
      "The agent of a run folder (hyperx-train's or Agent.save's), as it was saved.");
}
