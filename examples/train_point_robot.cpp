// The methods on the sparse point robot: hyperx-train's and hyperx-eval's driver (run_point_robot)
// and the Python module's agents (make_point_robot), one translation unit per environment: the
// agent templates are heavy.
#include "any_agent_model.hpp"

int hyperx::cli::run_point_robot(const Options& o) { return run_on<env::SparsePointRobot>(o); }

std::unique_ptr<hyperx::cli::AnyAgent> hyperx::cli::make_point_robot(const AgentSpec& spec) {
  return make_any<env::SparsePointRobot>(spec);
}
