// RL2 (Duan et al. 2016; Wang et al. 2016): the recurrent core trained through the PPO loss.
#pragma once

#include "hyperx/rl2/rl2.hpp"
