// The methods on Sparse AntGoal: hyperx-train's and hyperx-eval's driver (run_sparse_ant_goal) and
// the Python module's agents (make_sparse_ant_goal), one translation unit per environment: the
// agent templates are heavy. Built with MuJoCo only.
#include "any_agent_model.hpp"

int hyperx::cli::run_sparse_ant_goal(const Options& o) { return run_on<env::SparseAntGoal>(o); }

std::unique_ptr<hyperx::cli::AnyAgent> hyperx::cli::make_sparse_ant_goal(const AgentSpec& spec) {
  return make_any<env::SparseAntGoal>(spec);
}
