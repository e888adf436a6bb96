// Element-wise activations and their derivatives.
#pragma once

#include <string>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::nn {

enum class Activation { Identity, ReLU, Tanh, ELU };

/// Parses "identity", "relu", "tanh" or "elu" (the names the reference configs use).
inline Activation activation_from_string(const std::string& name) {
  if (name == "identity" || name == "linear") return Activation::Identity;
  if (name == "relu") return Activation::ReLU;
  if (name == "tanh") return Activation::Tanh;
  if (name == "elu") return Activation::ELU;
  throw Error(
      detail::concat("activation: expected one of identity, relu, tanh, elu; got \"", name, "\""));
}

inline const char* to_string(Activation a) {
  switch (a) {
    case Activation::Identity: return "identity";
    case Activation::ReLU: return "relu";
    case Activation::Tanh: return "tanh";
    case Activation::ELU: return "elu";
  }
  return "?";
}

/// y = f(x), in place. ELU uses alpha = 1: f(x) = x for x > 0, exp(x) - 1 otherwise.
template <class Derived>
void activate(Activation a, Eigen::MatrixBase<Derived>& x) {
  using S = typename Derived::Scalar;
  auto v = x.array();
  switch (a) {
    case Activation::Identity: break;
    case Activation::ReLU: v = v.max(S(0)); break;
    case Activation::Tanh: v = v.tanh(); break;
    case Activation::ELU: v = (v > S(0)).select(v, v.exp() - S(1)); break;
  }
}

/// dy <- dy * f'(x), in place, with f' written in terms of the output y = f(x):
/// ReLU: [y > 0]; tanh: 1 - y^2; ELU: 1 for y > 0, y + 1 otherwise.
template <class DerivedY, class DerivedG>
void activation_backward(Activation a, const Eigen::MatrixBase<DerivedY>& y,
                         Eigen::MatrixBase<DerivedG>& dy) {
  using S = typename DerivedG::Scalar;
  auto g = dy.array();
  const auto yv = y.array();
  switch (a) {
    case Activation::Identity: break;
    case Activation::ReLU: g = (yv > S(0)).select(g, S(0)); break;
    case Activation::Tanh: g *= S(1) - yv.square(); break;
    case Activation::ELU: g = (yv > S(0)).select(g, g * (yv + S(1))); break;
  }
}

}  // namespace hyperx::nn
