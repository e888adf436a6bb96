// The methods on Treasure Mountain: hyperx-train's and hyperx-eval's driver (run_treasure_mountain)
// and the Python module's agents (make_treasure_mountain), one translation unit per environment:
// the agent templates are heavy.
#include "any_agent_model.hpp"

int hyperx::cli::run_treasure_mountain(const Options& o) {
  return run_on<env::TreasureMountain>(o);
}

std::unique_ptr<hyperx::cli::AnyAgent> hyperx::cli::make_treasure_mountain(const AgentSpec& spec) {
  return make_any<env::TreasureMountain>(spec);
}
