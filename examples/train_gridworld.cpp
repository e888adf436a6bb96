// The methods on the Multi-Stage GridWorld: hyperx-train's and hyperx-eval's driver (run_gridworld)
// and the Python module's agents (make_gridworld), one translation unit per environment: the agent
// templates are heavy.
#include "any_agent_model.hpp"

int hyperx::cli::run_gridworld(const Options& o) { return run_on<env::MultiStageGridWorld>(o); }

std::unique_ptr<hyperx::cli::AnyAgent> hyperx::cli::make_gridworld(const AgentSpec& spec) {
  return make_any<env::MultiStageGridWorld>(spec);
}
