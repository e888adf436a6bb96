// Running mean and variance of a stream of vectors, merged batch by batch.
#pragma once

#include <cmath>
#include <span>

#include "hyperx/core/communicator.hpp"
#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx {

/// Per-feature running mean and (population) variance.
///
/// Each batch (features x samples) is merged with the parallel update of Chan, Golub and
/// LeVeque (1979): with delta = mean_B - mean_A and n = n_A + n_B,
///   mean = mean_A + delta * n_B / n
///   M2   = var_A * n_A + var_B * n_B + delta^2 * n_A * n_B / n,   var = M2 / n.
/// Statistics are kept in double whatever the data's scalar type. The count starts at
/// `initial_count` (1e-4 in the baselines' VecNormalize, which the reference uses) so that
/// the first normalisation is defined.
class RunningMeanStd {
 public:
  explicit RunningMeanStd(Index dim, double initial_count = 1e-4)
      : mean_(Vector<double>::Zero(dim)), var_(Vector<double>::Ones(dim)), count_(initial_count) {
    detail::require_positive("RunningMeanStd: dim", dim);
    detail::require(initial_count > 0, "RunningMeanStd: initial_count must be > 0, got ",
                    initial_count);
  }

  /// How a batch's own variance is estimated before the merge: population (divide by n, numpy's
  /// default, used by the baselines' VecNormalize) or sample (divide by n - 1, torch's default,
  /// used by the reference policy's input normalisation).
  enum class BatchVariance { Population, Sample };

  /// Merge a batch, one sample per column. With a communicator of K > 1 processes, the K
  /// processes' batches are merged in rank order (each process passes its own), so every
  /// process keeps the same statistics, those of all the processes' data.
  template <class Derived>
  void update(const Eigen::MatrixBase<Derived>& batch,
              BatchVariance kind = BatchVariance::Population, Communicator* comm = nullptr) {
    detail::require_rows("RunningMeanStd::update: batch", batch, dim());
    detail::require(batch.cols() > 0, "RunningMeanStd::update: batch must have >= 1 column");
    detail::require_finite("RunningMeanStd::update: batch", batch);
    // The batch (in double) and its moments go into storage kept between updates, which
    // allocates nothing once sized. The batch is copied, not read through the cast: Eigen's
    // vectorised row sums add in another order than its scalar ones.
    batch_ = batch.template cast<double>();
    const Matrix<double>& x = batch_;
    const double n_b = static_cast<double>(x.cols());
    batch_mean_ = x.rowwise().mean();
    const double denominator = kind == BatchVariance::Sample && n_b > 1 ? n_b - 1 : n_b;
    batch_var_ = (x.colwise() - batch_mean_).array().square().rowwise().sum() / denominator;
    if (!comm || comm->size() == 1) {
      merge(batch_mean_, batch_var_, n_b);
      return;
    }
    // [mean; var; count] of every process, merged in rank order.
    const Index d = dim(), K = comm->size();
    moments_.resize(2 * d + 1);
    moments_ << batch_mean_, batch_var_, n_b;
    all_.resize((2 * d + 1) * K);
    comm->gather(std::span<const double>(moments_.data(), std::size_t(moments_.size())),
                 std::span<double>(all_.data(), std::size_t(all_.size())));
    for (Index k = 0; k < K; ++k) {
      const auto m = all_.segment(k * (2 * d + 1), 2 * d + 1);
      batch_mean_ = m.head(d);
      batch_var_ = m.segment(d, d);
      merge(batch_mean_, batch_var_, m(2 * d));
    }
  }

  /// Merge precomputed batch moments (mean, population variance, count).
  void merge(const Vector<double>& mean_b, const Vector<double>& var_b, double n_b) {
    detail::require_shape("RunningMeanStd::merge: mean", mean_b, dim(), 1);
    detail::require_shape("RunningMeanStd::merge: var", var_b, dim(), 1);
    detail::require(n_b > 0, "RunningMeanStd::merge: count must be > 0, got ", n_b);
    delta_ = mean_b - mean_;
    const double n = count_ + n_b;
    mean_ += delta_ * (n_b / n);
    var_ =
        (var_ * count_ + var_b * n_b + delta_.array().square().matrix() * (count_ * n_b / n)) / n;
    count_ = n;
  }

  [[nodiscard]] Index dim() const { return mean_.size(); }
  [[nodiscard]] const Vector<double>& mean() const { return mean_; }
  [[nodiscard]] const Vector<double>& var() const { return var_; }
  [[nodiscard]] double count() const { return count_; }

  /// Restore saved statistics (checkpoints).
  void set(const Vector<double>& mean, const Vector<double>& var, double count) {
    detail::require_shape("RunningMeanStd::set: mean", mean, dim(), 1);
    detail::require_shape("RunningMeanStd::set: var", var, dim(), 1);
    detail::require(count > 0, "RunningMeanStd::set: count must be > 0, got ", count);
    mean_ = mean;
    var_ = var;
    count_ = count;
  }

  /// Saves or restores the statistics (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("mean", mean_);
    ar("var", var_);
    ar("count", count_);
    if constexpr (!Archive::saving) {
      detail::require(mean_.size() == var_.size() && mean_.allFinite() && var_.allFinite() &&
                          (var_.array() >= 0).all() && std::isfinite(count_) && count_ >= 0,
                      "RunningMeanStd: the checkpoint holds statistics that no data gives "
                      "(a non-finite mean or variance, a negative variance or count)");
    }
  }

 private:
  Vector<double> mean_;
  Vector<double> var_;
  double count_;
  // Scratch of update and merge, not state.
  Matrix<double> batch_;
  Vector<double> batch_mean_, batch_var_, delta_, moments_, all_;
};

}  // namespace hyperx
