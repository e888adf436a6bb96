// The methods on Sparse HalfCheetahDir, the belief oracle among them: hyperx-train's and
// hyperx-eval's driver (run_sparse_cheetah_dir) and the Python module's agents
// (make_sparse_cheetah_dir), one translation unit per environment: the agent templates are heavy.
// Built with MuJoCo only.
#include "any_agent_model.hpp"

int hyperx::cli::run_sparse_cheetah_dir(const Options& o) {
  return run_on<env::SparseHalfCheetahDir>(o);
}

std::unique_ptr<hyperx::cli::AnyAgent> hyperx::cli::make_sparse_cheetah_dir(const AgentSpec& spec) {
  return make_any<env::SparseHalfCheetahDir>(spec);
}
