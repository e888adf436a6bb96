// The methods on Sparse HalfCheetahDir, the belief oracle among them (one translation unit per
// environment: the agent templates are heavy). Built with MuJoCo only.
#include "trainer.hpp"

int hyperx::cli::run_sparse_cheetah_dir(const Options& o) {
  return run_on<env::SparseHalfCheetahDir>(o);
}
