// Optimisation: Adam, gradient-norm clipping, learning-rate schedules.
#pragma once

#include "hyperx/optim/adam.hpp"
#include "hyperx/optim/clip_grad_norm.hpp"
#include "hyperx/optim/lr_schedule.hpp"
