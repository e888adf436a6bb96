// Observation and action spaces.
#pragma once

#include <variant>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::env {

/// A box [low, high] in R^n (bounds may be infinite).
struct Box {
  Vector<double> low;
  Vector<double> high;

  Box(Vector<double> lo, Vector<double> hi) : low(std::move(lo)), high(std::move(hi)) {
    detail::require(low.size() == high.size() && low.size() > 0,
                    "Box: low and high must have the same positive size, got ", low.size(), " and ",
                    high.size());
    detail::require((low.array() <= high.array()).all(), "Box: expected low <= high everywhere");
  }
  /// The cube [low, high]^n.
  static Box cube(Index n, double low, double high) {
    return Box(Vector<double>::Constant(n, low), Vector<double>::Constant(n, high));
  }
  [[nodiscard]] Index dim() const { return low.size(); }
  [[nodiscard]] bool contains(const Vector<double>& x) const {
    return x.size() == dim() && (x.array() >= low.array()).all() &&
           (x.array() <= high.array()).all();
  }
  /// x clipped into the box, entry by entry (what the reference does with every Box action).
  [[nodiscard]] Vector<double> clip(const Vector<double>& x) const {
    return x.cwiseMax(low).cwiseMin(high);
  }
};

/// The actions {0, ..., n - 1}.
struct Discrete {
  Index n;
  explicit Discrete(Index count) : n(count) { detail::require_positive("Discrete: n", count); }
  [[nodiscard]] bool contains(Index a) const { return a >= 0 && a < n; }
};

}  // namespace hyperx::env
