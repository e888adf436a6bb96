// Core: errors and checks, matrix aliases, the seeded RNG, running statistics.
#pragma once

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/running_mean_std.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/version.hpp"
