// Uses the installed headers: one Mlp forward/backward and an Adam step.
#include <hyperx/nn.hpp>
#include <hyperx/optim.hpp>

#include <cstdio>

int main() {
  hyperx::Rng rng(7);
  hyperx::nn::ParameterArena<float> arena;
  hyperx::nn::Mlp<float> mlp(arena, "mlp", {4, 8, 2}, hyperx::nn::Activation::ReLU, rng);
  hyperx::optim::Adam<float> adam(arena.size());
  hyperx::nn::MlpCache<float> cache;
  const hyperx::Matrix<float> x = hyperx::Matrix<float>::Ones(4, 3);
  const auto& y = mlp.forward(x, cache);
  hyperx::Matrix<float> grad;
  const float before = hyperx::nn::mse_loss<float>(y, hyperx::Matrix<float>::Zero(2, 3), &grad);
  mlp.backward(grad, cache, nullptr);
  adam.step(arena.values(), arena.grads());
  const float after =
      hyperx::nn::mse_loss<float>(mlp.forward(x), hyperx::Matrix<float>::Zero(2, 3));
  std::printf("hyperx %s consumer: loss %.6f -> %.6f\n", hyperx::version_string, before, after);
  return after < before ? 0 : 1;
}
