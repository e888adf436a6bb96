// The five methods on Treasure Mountain (one translation unit per environment: the agent
// templates are heavy).
#include "trainer.hpp"

int hyperx::cli::run_treasure_mountain(const Options& o) {
  return run_on<env::TreasureMountain>(o);
}
