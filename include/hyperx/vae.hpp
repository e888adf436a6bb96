// The VariBAD belief model: encoder, decoders, ELBO, trajectory buffer.
#pragma once

#include "hyperx/vae/belief.hpp"
#include "hyperx/vae/config.hpp"
#include "hyperx/vae/decoders.hpp"
#include "hyperx/vae/elbo_plan.hpp"
#include "hyperx/vae/encoder.hpp"
#include "hyperx/vae/feature_extractor.hpp"
#include "hyperx/vae/split_input_mlp.hpp"
#include "hyperx/vae/trajectory_batch.hpp"
#include "hyperx/vae/trajectory_buffer.hpp"
#include "hyperx/vae/varibad.hpp"
