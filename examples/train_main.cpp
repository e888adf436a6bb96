// hyperx-train: meta-trains HyperX, VariBAD or an ablation on one of the paper's environments,
// writing metrics, checkpoints and pictures into a run directory; resumes an interrupted run
// exactly where its last checkpoint left off.
//
//   hyperx-train --env treasure_mountain --method hyperx --frames 2e6 --seed 1 --out runs/tm
//   hyperx-train --resume runs/tm
//   hyperx-train --list
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include <hyperx/core/allocator.hpp>
#include <hyperx/nn/register_kernel.hpp>
#include <hyperx/train/checkpoint.hpp>

#include "cli.hpp"

#ifdef HYPERX_HAVE_MPI
#include <cstdlib>

#include <hyperx/mpi/communicator.hpp>
#endif

namespace {

namespace fs = std::filesystem;
using namespace hyperx;

/// --list: the presets, the methods, and every configuration field with its value in each
/// preset and its documentation.
void list() {
  const auto& presets = presets::all();
  std::printf("Environments (--env), each with its preset configuration:\n");
  for (const auto& p : presets) std::printf("  %-22s %s\n", p.name.c_str(), p.description.c_str());
  std::printf("\nMethods (--method):\n");
  for (const auto& m : cli::methods())
    std::printf("  %-22s %s\n", m.name.c_str(), m.description.c_str());
  // What a method changes in an environment's preset (presets::by_name(env, method)).
  std::printf("\nFields a method sets in the preset (the others train with it as it is):\n");
  for (const auto& m : cli::methods())
    for (const auto& p : presets) {
      train::AgentConfig config;
      try {
        config = presets::by_name(p.name, m.name);
      } catch (const Error&) {
        continue;  // the method does not apply to this environment (the belief oracle)
      }
      const auto base = train::describe(p.make()), own = train::describe(config);
      std::string changed;
      for (std::size_t i = 0; i < base.size(); ++i)
        if (own[i].value != base[i].value) changed += " " + own[i].name + "=" + own[i].value;
      if (!changed.empty())
        std::printf("  %-8s on %-18s%s\n", m.name.c_str(), p.name.c_str(), changed.c_str());
    }
  std::printf(
      "\nConfiguration fields (--set key=value, --config FILE) with their defaults per preset:\n");
  std::vector<std::vector<train::FieldInfo>> fields;
  for (const auto& p : presets) fields.push_back(train::describe(p.make()));
  for (std::size_t i = 0; i < fields.front().size(); ++i) {
    const train::FieldInfo& f = fields.front()[i];
    std::printf("  %-36s %s%s%s\n", f.name.c_str(), f.doc.c_str(),
                f.range.empty() ? "" : "; valid ", f.range.c_str());
    bool same = true;
    for (const auto& fs : fields) same = same && fs[i].value == f.value;
    if (same) {
      std::printf("  %-36s   all: %s\n", "", f.value.c_str());
    } else {
      std::string line;
      for (std::size_t p = 0; p < presets.size(); ++p)
        line += (p ? " | " : "") + presets[p].name + " " + fields[p][i].value;
      std::printf("  %-36s   %s\n", "", line.c_str());
    }
  }
}

/// Whether an MPI launcher (mpirun) started this process: only then is MPI initialised, so a
/// run of one process never depends on it.
[[maybe_unused]] bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

/// Temporary files of replacements a kill interrupted (`*.tmp` in the run folder, its
/// checkpoints and pictures): removed when a trainer takes the folder's lock.
void remove_stale_temporaries(const fs::path& dir) {
  for (const fs::path& d : {dir, dir / "checkpoint", dir / "rollouts"}) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(d, ec))
      if (entry.path().extension() == ".tmp") fs::remove_all(entry.path(), ec);
  }
}

/// Files a run writes into its directory (what --overwrite removes; nothing else is touched).
void remove_run_files(const fs::path& dir) {
  for (const char* name : {"config.json", "metrics.csv", "iterations.jsonl", "learning_curve.png",
                           "checkpoint", "rollouts", "eval", "tensorboard"}) {
    std::error_code ec;
    fs::remove_all(dir / name, ec);
    if (ec)
      throw IoError("--overwrite: cannot remove '" + (dir / name).string() + "': " + ec.message());
  }
}

}  // namespace

int main(int argc, char** argv) {
#ifdef HYPERX_HAVE_MPI
  // mpirun -np K hyperx-train ...: K processes train one agent (AgentOptions::communicator).
  std::optional<hyperx::mpi::Session> session;
  std::optional<hyperx::mpi::MpiCommunicator> world;
  if (launched_by_mpirun()) {
    session.emplace(argc, argv);
    world.emplace();
  }
  hyperx::Communicator* communicator = world ? &*world : nullptr;
#else
  hyperx::Communicator* communicator = nullptr;
#endif
  // An error on one of several processes ends them all (the others would wait for it forever
  // in their next collective call); a process alone just returns the status.
  const auto fail = [&](int status) {
    if (communicator && communicator->size() > 1) {
      std::fflush(stderr);
#ifdef HYPERX_HAVE_MPI
      hyperx::mpi::Session::abort(status);
#endif
    }
    return status;
  };
  const std::string who = communicator && communicator->size() > 1
                              ? "hyperx-train (rank " + std::to_string(communicator->rank()) + ")"
                              : "hyperx-train";
  hyperx::keep_freed_memory();  // the loop's large temporaries are reused, not page-faulted in
  CLI::App app{
      "Meta-trains an agent on one of the HyperX paper's environments. The run directory gets\n"
      "config.json (the machine and the whole configuration), metrics.csv (one row per\n"
      "evaluation), iterations.jsonl (one object per iteration), checkpoint/agent.bin (every\n"
      "save_interval iterations and at the end), learning_curve.png (after every evaluation) and\n"
      "rollouts/task<j>.svg (the current policy on 4 fixed tasks, at every checkpoint).\n"
      "Ctrl-C stops after the current iteration and saves a checkpoint; --resume continues it\n"
      "bit-exactly.",
      "hyperx-train"};
  std::string env = "treasure_mountain", method = "hyperx", frames, config_file, out, resume;
  std::vector<std::string> sets;
  std::uint64_t seed = 1;
  unsigned threads = 1;
  bool do_list = false, overwrite = false, tensorboard = false;
  Index keep = 0;
  std::string env_names, method_names;
  for (const auto& p : presets::all()) env_names += (env_names.empty() ? "" : ", ") + p.name;
  for (const auto& m : cli::methods()) method_names += (method_names.empty() ? "" : ", ") + m.name;
  app.add_option("--env", env,
                 "environment and its preset: " + env_names +
                     " (default: treasure_mountain; --list describes them)")
      ->type_name("NAME");
  app.add_option("--method", method, method_names + " (default: hyperx; --list describes them)")
      ->type_name("NAME");
  app.add_option("--frames", frames,
                 "frames of meta-training, e.g. 2e6 (the preset's num_frames otherwise); also "
                 "the horizon over which the bonuses and the learning rate anneal")
      ->type_name("N");
  app.add_option("--seed", seed, "seed of the run (default: 1)")
      ->type_name("N")
      ->check(cli::non_negative("a seed"));
  app.add_option("--set", sets,
                 "override configuration fields: --set latent_dim=5 policy_layers=[64,64]; "
                 "repeatable, applied after --config (see --list for every field)")
      ->type_name("KEY=VALUE");
  app.add_option("--config", config_file,
                 "JSON object of configuration fields ({\"latent_dim\": 5, ...}; a run's "
                 "config.json works too), applied before --set")
      ->type_name("FILE");
  app.add_option("--threads", threads,
                 "threads of an iteration: the environments, PPO's minibatch shards and the "
                 "VAE's decoder grid (results do not depend on it; default: 1)")
      ->type_name("N");
  app.add_option("--out", out, "run directory (default: runs/<env>_<method>_s<seed>)")
      ->type_name("DIR");
  app.add_flag("--overwrite", overwrite,
               "start a new run in --out even if it holds one (its run files are replaced)");
  app.add_option("--resume", resume,
                 "continue the run in DIR from its checkpoint with its own configuration "
                 "(not combinable with --env, --method, --seed, --set, --config, --out); with "
                 "--frames F, extend it to F frames in all (the bonuses' annealing and the "
                 "learning-rate schedule then run over F)")
      ->type_name("DIR");
  app.add_option("--keep", keep,
                 "also keep the last K checkpoints (checkpoint/iteration_<n>/) and the one of the "
                 "best evaluation (checkpoint/best/); default 0: the newest only, or the run's "
                 "own with --resume")
      ->type_name("K")
      ->check(cli::non_negative("a count"));
  app.add_flag("--tensorboard", tensorboard,
               "also write TensorBoard event files to DIR/tensorboard/ (every metric, under the "
               "reference's tags; a resumed run keeps writing them)");
  app.add_flag("--list", do_list,
               "print the environments, the methods and every configuration field with its "
               "default per preset, then exit");
  app.footer(
      "Examples:\n"
      "  hyperx-train --env treasure_mountain --method hyperx --frames 2e6 --seed 1 --out runs/tm\n"
      "  hyperx-train --env point_robot --method varibad --set latent_dim=10 eval_interval=10\n"
      "  hyperx-train --resume runs/tm          # after a crash or Ctrl-C\n"
      "  hyperx-train --resume runs/tm --frames 4e6   # train a finished run on, to 4e6 frames\n"
      "  hyperx-eval --run runs/tm --tasks 100  # evaluate the last checkpoint\n"
      "Exit status: 0 done, 2 invalid arguments or configuration or a file that cannot be\n"
      "written (the message names it), 3 training diverged (a non-finite loss, gradient or\n"
      "parameter; the last checkpoint is intact), 130/143 stopped by a signal.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  try {
    if (do_list) {
      list();
      return 0;
    }
    cli::Options o;
    std::optional<files::DirectoryLock> lock;
    o.mode = cli::Options::Mode::train;
    o.communicator = communicator;
    for (int i = 0; i < argc; ++i) o.command += (i ? " " : "") + std::string(argv[i]);
    cli::check_threads("--threads", threads);
    o.threads = threads;
    // A HYPERX_REGISTER_KERNEL the CPU cannot run is refused here, before any file is touched.
    (void)nn::register_kernel::chosen();
    if (!resume.empty()) {
      std::string conflicts;
      for (const char* name :
           {"--env", "--method", "--seed", "--set", "--config", "--out", "--overwrite"})
        if (app.get_option(name)->count() > 0) conflicts += std::string(" ") + name;
      detail::require(conflicts.empty(), "--resume continues a run with the configuration in ",
                      (fs::path(resume) / "config.json").string(), "; it cannot be combined with",
                      conflicts);
      const cli::RunInfo run = cli::read_run(resume);
      // The products of the kernel the run was trained with, so that it goes on bit-exactly.
      const cli::ResumedKernel kernel = cli::resume_register_kernel(run);
      if (!kernel.note.empty() && o.rank() == 0)
        std::printf("hyperx-train: %s\n", kernel.note.c_str());
      o.trained_kernel = kernel.trained;
      // One trainer per run folder: a second one fails here, naming the first one's PID.
      if (o.rank() == 0) {
        lock.emplace(resume);
        remove_stale_temporaries(resume);
      }
      detail::require(train::has_checkpoint(fs::path(resume) / "checkpoint"), "'", resume,
                      "' has no checkpoint yet (checkpoint/agent.bin): nothing to resume");
      o.env = run.env;
      o.method = run.method;
      o.seed = run.seed;
      if (app.get_option("--threads")->count() == 0) o.threads = run.threads;
      o.keep = app.get_option("--keep")->count() > 0 ? keep : run.keep;
      o.tensorboard = tensorboard || run.tensorboard;
      // The checkpoint's own configuration: config.json may lag behind it (an extension
      // interrupted between the two).
      o.config =
          train::from_json(train::read_checkpoint_header(fs::path(resume) / "checkpoint").config);
      if (!frames.empty()) {
        train::AgentConfig extended = o.config;
        train::set_field(extended, "num_frames", frames);
        o.extend_to = extended.run.num_frames;
      }
      o.dir = resume;
      o.resume = true;
      o.run_processes = run.processes;
      detail::require(run.processes == o.processes(), "'", resume, "' was trained by ",
                      run.processes, " processes (mpirun -np ", run.processes,
                      "); resume it with as many, not ", o.processes());
    } else {
      o.env = env;
      o.method = method;
      o.seed = seed;
      o.keep = keep;
      o.tensorboard = tensorboard;
      cli::check_method(method);
      o.config = presets::by_name(env, method);
      if (!config_file.empty()) cli::apply_json_config(o.config, config_file);
      for (const std::string& kv : sets) train::set_field(o.config, kv);
      if (!frames.empty()) train::set_field(o.config, "num_frames", frames);
      train::check_ranges(o.config);
      o.config.validate();
      o.dir = out.empty() ? fs::path("runs") / (env + "_" + method + "_s" + std::to_string(seed))
                          : fs::path(out);
      // Rank 0 alone locks, looks at and clears the folder (the others would race its
      // config.json).
      if (o.rank() == 0) {
        lock.emplace(o.dir);
        remove_stale_temporaries(o.dir);
      }
      if (o.rank() == 0) {
        // Any file of a run, even of one killed before its configuration was written.
        bool holds_run = false;
        for (const char* name : {"config.json", "checkpoint", "metrics.csv", "iterations.jsonl"})
          holds_run = holds_run || fs::exists(o.dir / name);
        if (holds_run && !overwrite) {
          throw Error("'" + o.dir.string() + "' already holds a run; continue it with --resume " +
                      o.dir.string() + ", or pass --overwrite to start again");
        }
        if (overwrite) remove_run_files(o.dir);
      }
    }
    return cli::run(o);
  } catch (const Diverged& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return fail(3);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "%s: out of memory: the configuration needs more memory than this "
                 "machine has (see the sizes in --list)\n",
                 who.c_str());
    return fail(2);
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return fail(2);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", who.c_str(), e.what());
    return fail(1);
  }
}
