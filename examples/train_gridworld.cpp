// The five methods on the Multi-Stage GridWorld (one translation unit per environment: the agent
// templates are heavy).
#include "trainer.hpp"

int hyperx::cli::run_gridworld(const Options& o) { return run_on<env::MultiStageGridWorld>(o); }
