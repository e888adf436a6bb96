// Reward normalisation by the running standard deviation of the discounted return
// (the reference's VecNormalize, from OpenAI baselines).
#pragma once

#include <cmath>

#include "hyperx/core/error.hpp"
#include "hyperx/core/running_mean_std.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::env {

/// Per environment i: R_i <- gamma R_i + r_i; the running variance of R (over all environments
/// and steps) gives r_norm = clip(r / sqrt(var(R) + eps), -clip, clip); R_i <- 0 where the
/// meta-episode ended. Statistics update only while `training()`.
class RewardNormaliser {
 public:
  struct Options {
    double gamma = 0.99;
    double clip = 10.0;  ///< the reference's norm_rew_clip_param
    double epsilon = 1e-8;
  };

  RewardNormaliser(Index num_envs, Options options)
      : options_(options), ret_(Vector<double>::Zero(num_envs)), rms_(1) {
    detail::require_positive("RewardNormaliser: num_envs", num_envs);
    detail::require(options.gamma >= 0 && options.gamma <= 1,
                    "RewardNormaliser: gamma must be in [0, 1], got ", options.gamma);
    detail::require(options.clip > 0, "RewardNormaliser: clip must be positive, got ",
                    options.clip);
    detail::require(options.epsilon > 0, "RewardNormaliser: epsilon must be positive, got ",
                    options.epsilon);
  }

  /// Normalises one step's rewards (1 x N) given which meta-episodes ended (1 x N, 0 or 1).
  RowVector<double> operator()(const RowVector<double>& rewards, const RowVector<double>& done) {
    RowVector<double> out;
    (*this)(rewards, done, out);
    return out;
  }
  /// The same into `out` (its storage reused).
  void operator()(const RowVector<double>& rewards, const RowVector<double>& done,
                  RowVector<double>& out) {
    detail::require_shape("RewardNormaliser: rewards", rewards, 1, ret_.size());
    detail::require_shape("RewardNormaliser: done", done, 1, ret_.size());
    detail::require_finite("RewardNormaliser: rewards", rewards);
    ret_ = ret_ * options_.gamma + rewards.transpose();
    if (training_) rms_.update(ret_.transpose());
    const double scale = 1.0 / std::sqrt(rms_.var()(0) + options_.epsilon);
    out = (rewards * scale).cwiseMax(-options_.clip).cwiseMin(options_.clip);
    for (Index i = 0; i < ret_.size(); ++i)
      if (done(i) != 0) ret_(i) = 0;
  }

  /// Starts all returns afresh (all environments were reset).
  void reset() { ret_.setZero(); }

  void train() { training_ = true; }
  void eval() { training_ = false; }
  [[nodiscard]] bool training() const { return training_; }
  [[nodiscard]] const RunningMeanStd& return_statistics() const { return rms_; }
  [[nodiscard]] RunningMeanStd& return_statistics() { return rms_; }
  [[nodiscard]] const Vector<double>& returns() const { return ret_; }
  [[nodiscard]] const Options& options() const { return options_; }

  /// Saves or restores the running returns, their statistics and the training flag (see
  /// core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("ret", ret_);
    ar("rms", rms_);
    ar("training", training_);
  }

 private:
  Options options_;
  Vector<double> ret_;
  RunningMeanStd rms_;
  bool training_ = true;
};

}  // namespace hyperx::env
