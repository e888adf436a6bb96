// Matrix aliases. Convention: one sample per column, a batch is features x batch; a sequence
// batch is time-major (column t * B + b), so each time step is a contiguous block of B columns.
#pragma once

#include <Eigen/Core>

namespace hyperx {

using Index = Eigen::Index;

template <class Scalar>
using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
template <class Scalar>
using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
template <class Scalar>
using RowVector = Eigen::Matrix<Scalar, 1, Eigen::Dynamic>;

template <class Scalar>
using MatrixMap = Eigen::Map<Matrix<Scalar>>;
template <class Scalar>
using ConstMatrixMap = Eigen::Map<const Matrix<Scalar>>;
template <class Scalar>
using VectorMap = Eigen::Map<Vector<Scalar>>;
template <class Scalar>
using ConstVectorMap = Eigen::Map<const Vector<Scalar>>;

/// Read-only view of any column-major matrix expression that is already evaluated.
template <class Scalar>
using MatrixRef = Eigen::Ref<const Matrix<Scalar>>;

}  // namespace hyperx
