// hyperx-eval: evaluates the last checkpoint of a hyperx-train run on fresh tasks.
//
//   hyperx-eval --run runs/tm --tasks 100 [--seed S] [--render] [--threads N]
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include <hyperx/core/allocator.hpp>

#include "cli.hpp"

int main(int argc, char** argv) {
  using namespace hyperx;
  keep_freed_memory();
  CLI::App app{
      "Evaluates the checkpoint of a hyperx-train run (rebuilt from its config.json) on fresh\n"
      "tasks: one meta-episode per task, deterministic actions, the belief updated online.\n"
      "Prints the return of each MDP episode (mean and 95% confidence interval), the success\n"
      "rate where the environment defines one, and the return of the whole meta-episode.",
      "hyperx-eval"};
  std::string run;
  std::string tasks_text = "100";
  std::uint64_t seed = 1;
  unsigned threads = 0;
  bool render = false;
  app.add_option("--run", run, "run directory written by hyperx-train")
      ->type_name("DIR")
      ->required();
  app.add_option("--tasks", tasks_text,
                 "number of fresh tasks (meta-episodes; default: 100; 1e3 works too)")
      ->type_name("N");
  app.add_option("--seed", seed, "seed of the tasks (default: 1)")
      ->type_name("S")
      ->check(cli::non_negative("a seed"));
  app.add_flag("--render", render,
               "draw the first 8 tasks' meta-episodes into DIR/eval/task<j>.svg");
  app.add_option("--threads", threads,
                 "threads of the evaluation's environment steps (default: the run's; results "
                 "do not depend on it)")
      ->type_name("N");
  app.footer(
      "Example:\n"
      "  hyperx-eval --run runs/tm --tasks 100 --render\n"
      "Exit status: 0 done, 2 invalid arguments or an unreadable run directory.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    Index tasks = 0;  // an integer, written as 1000 or 1e3 (as --frames)
    train::field_text::parse("--tasks", tasks_text, tasks);
    detail::require(tasks > 0 && tasks <= 1'000'000,
                    "--tasks: expected a number of tasks in [1, 1e6], got ", tasks_text);
    const cli::RunInfo info = cli::read_run(run);
    cli::Options o;
    o.mode = cli::Options::Mode::evaluate;
    o.env = info.env;
    o.method = info.method;
    o.seed = info.seed;
    o.threads = app.get_option("--threads")->count() > 0 ? threads : info.threads;
    cli::check_threads("--threads", o.threads);
    o.config = info.config;
    o.dir = run;
    o.eval_tasks = Index(tasks);
    o.eval_seed = seed;
    o.render = render;
    return cli::run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hyperx-eval: %s\n", e.what());
    return 2;
  }
}
