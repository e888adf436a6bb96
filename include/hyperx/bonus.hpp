// The HyperX exploration bonuses: random prior functions, novelty and error bonuses, and their
// composition.
#pragma once

#include "hyperx/bonus/belief_model.hpp"
#include "hyperx/bonus/bonus_batch.hpp"
#include "hyperx/bonus/compose.hpp"
#include "hyperx/bonus/config.hpp"
#include "hyperx/bonus/hyper_state_buffer.hpp"
#include "hyperx/bonus/hyperx.hpp"
#include "hyperx/bonus/novelty.hpp"
#include "hyperx/bonus/rnd.hpp"
