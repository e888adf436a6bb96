// Environments: the Environment concept, the paper's navigation tasks, the BAMDP wrapper, the
// vector runner and reward normalisation.
#pragma once

#include "hyperx/env/bamdp.hpp"
#include "hyperx/env/environment.hpp"
#include "hyperx/env/multi_stage_gridworld.hpp"
#include "hyperx/env/point_robot.hpp"
#include "hyperx/env/reward_normaliser.hpp"
#include "hyperx/env/spaces.hpp"
#include "hyperx/env/treasure_mountain.hpp"
#include "hyperx/env/vec_env.hpp"
