// Neural-network building blocks with hand-written, gradient-checked backward passes.
#pragma once

#include "hyperx/core.hpp"
#include "hyperx/nn/activation.hpp"
#include "hyperx/nn/categorical.hpp"
#include "hyperx/nn/diag_gaussian.hpp"
#include "hyperx/nn/gaussian.hpp"
#include "hyperx/nn/gru.hpp"
#include "hyperx/nn/init.hpp"
#include "hyperx/nn/linear.hpp"
#include "hyperx/nn/loss.hpp"
#include "hyperx/nn/mlp.hpp"
#include "hyperx/nn/parameter_arena.hpp"
