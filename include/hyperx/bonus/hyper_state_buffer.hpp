// A ring buffer of hyper-states (state, belief) for training novelty predictors when the
// beliefs are not produced by an encoder (a belief oracle), so they need no re-encoding.
#pragma once

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::bonus {

template <class Scalar>
class HyperStateBuffer {
 public:
  /// Storage grows with use up to `capacity` (the grid-world preset keeps 10^7).
  HyperStateBuffer(Index capacity, Index state_dim, Index belief_dim)
      : capacity_(capacity), states_(state_dim, 0), beliefs_(belief_dim, 0) {
    detail::require_positive("HyperStateBuffer: capacity", capacity);
  }

  [[nodiscard]] Index size() const { return size_; }
  [[nodiscard]] Index capacity() const { return capacity_; }
  [[nodiscard]] Index state_dim() const { return states_.rows(); }
  [[nodiscard]] Index belief_dim() const { return beliefs_.rows(); }

  /// Appends every column of (states, beliefs); the oldest are overwritten first.
  void add(const MatrixRef<Scalar>& states, const MatrixRef<Scalar>& beliefs) {
    detail::require_rows("HyperStateBuffer::add: states", states, states_.rows());
    detail::require_shape("HyperStateBuffer::add: beliefs", beliefs, beliefs_.rows(),
                          states.cols());
    if (states_.cols() < capacity_ && size_ + states.cols() > states_.cols()) {
      const Index cols = std::min(capacity_, std::max(2 * states_.cols(), size_ + states.cols()));
      states_.conservativeResize(Eigen::NoChange, cols);
      beliefs_.conservativeResize(Eigen::NoChange, cols);
    }
    for (Index j = 0; j < states.cols(); ++j) {
      states_.col(next_) = states.col(j);
      beliefs_.col(next_) = beliefs.col(j);
      next_ = (next_ + 1) % capacity();
      size_ = std::min(size_ + 1, capacity());
    }
  }

  /// `count` hyper-states drawn uniformly with replacement.
  void sample(Index count, Rng& rng, Matrix<Scalar>& states, Matrix<Scalar>& beliefs) const {
    detail::require(size_ > 0, "HyperStateBuffer::sample: the buffer is empty");
    states.resize(states_.rows(), count);
    beliefs.resize(beliefs_.rows(), count);
    for (Index j = 0; j < count; ++j) {
      const Index i = Index(rng.below(std::uint64_t(size_)));
      states.col(j) = states_.col(i);
      beliefs.col(j) = beliefs_.col(i);
    }
  }

  /// Saves or restores the stored hyper-states and the ring position (see core/archive.hpp).
  /// Only the filled columns are saved (the rest of the storage is unwritten), with the number
  /// of allocated ones so that the storage grows as it would have.
  template <class Archive>
  void serialize(Archive& ar) {
    const Index state_rows = states_.rows(), belief_rows = beliefs_.rows();
    Index allocated = states_.cols();
    Matrix<Scalar> states(state_rows, 0), beliefs(belief_rows, 0);
    if constexpr (Archive::saving) {
      states = states_.leftCols(size_);
      beliefs = beliefs_.leftCols(size_);
    }
    ar("allocated", allocated);
    ar("size", size_);
    ar("next", next_);
    ar("states", states);
    ar("beliefs", beliefs);
    if constexpr (!Archive::saving) {
      detail::require(allocated >= 0 && allocated <= capacity_ && size_ >= 0 &&
                          size_ <= allocated && next_ >= 0 && next_ < capacity_ &&
                          states.rows() == state_rows && beliefs.rows() == belief_rows &&
                          states.cols() == size_ && beliefs.cols() == size_,
                      "HyperStateBuffer: the checkpoint does not fit a buffer of capacity ",
                      capacity_, " for ", state_rows, "-d states and ", belief_rows, "-d beliefs");
      states_.resize(state_rows, allocated);
      beliefs_.resize(belief_rows, allocated);
      states_.leftCols(size_) = states;
      beliefs_.leftCols(size_) = beliefs;
    }
  }

 private:
  Index capacity_;
  Matrix<Scalar> states_, beliefs_;
  Index size_ = 0, next_ = 0;
};

}  // namespace hyperx::bonus
