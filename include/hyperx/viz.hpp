// Pictures: SVG scenes of the environments with rollouts, and PNG learning curves.
#pragma once

#include "hyperx/viz/plot.hpp"
#include "hyperx/viz/png.hpp"
#include "hyperx/viz/scenes.hpp"
#include "hyperx/viz/svg.hpp"
