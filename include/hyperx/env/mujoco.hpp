// The MuJoCo tasks in one include: HalfCheetahDir and AntGoal with their sparse forms, and the
// half-cheetah's strategy metrics (train/strategy_mujoco.hpp). Needs
// MuJoCo (Debian: libmujoco-dev 2.2.2); link mujoco::mujoco besides hyperx::hyperx.
#pragma once

#include "hyperx/env/ant_goal.hpp"
#include "hyperx/env/half_cheetah_dir.hpp"
#include "hyperx/train/strategy_mujoco.hpp"
