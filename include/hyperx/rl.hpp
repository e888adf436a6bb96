// Reinforcement learning: the belief-conditioned actor-critic, rollout storage with GAE, PPO.
#pragma once

#include "hyperx/rl/actor_critic.hpp"
#include "hyperx/rl/ppo.hpp"
#include "hyperx/rl/rollout_storage.hpp"
