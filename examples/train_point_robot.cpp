// The five methods on the sparse point robot (one translation unit per environment: the agent
// templates are heavy).
#include "trainer.hpp"

int hyperx::cli::run_point_robot(const Options& o) { return run_on<env::SparsePointRobot>(o); }
