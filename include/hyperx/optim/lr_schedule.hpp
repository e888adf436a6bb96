// Learning-rate schedules.
#pragma once

#include <cmath>

#include "hyperx/core/error.hpp"

namespace hyperx::optim {

/// Linear decay to zero over `total` updates, as the reference's update_linear_schedule:
///   lr(k) = lr_0 - lr_0 * k / total.
class LinearSchedule {
 public:
  LinearSchedule(double initial_lr, long long total) : initial_(initial_lr), total_(total) {
    detail::require(initial_lr >= 0 && std::isfinite(initial_lr),
                    "LinearSchedule: initial_lr must be finite and >= 0, got ", initial_lr);
    detail::require(total > 0, "LinearSchedule: total must be positive, got ", total);
  }

  /// The learning rate for update k (0-based); never below zero past the end.
  [[nodiscard]] double operator()(long long k) const {
    detail::require(k >= 0, "LinearSchedule: update index must be >= 0, got ", k);
    const double lr = initial_ - initial_ * (static_cast<double>(k) / static_cast<double>(total_));
    return lr > 0 ? lr : 0.0;
  }

  [[nodiscard]] double initial() const { return initial_; }
  [[nodiscard]] long long total() const { return total_; }

 private:
  double initial_;
  long long total_;
};

}  // namespace hyperx::optim
