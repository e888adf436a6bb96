// The methods on Sparse AntGoal (one translation unit per environment: the agent templates are
// heavy). Built with MuJoCo only.
#include "trainer.hpp"

int hyperx::cli::run_sparse_ant_goal(const Options& o) { return run_on<env::SparseAntGoal>(o); }
