// hyperx::Error and the argument checks every public entry point uses.
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Core>

namespace hyperx {

/// Thrown for invalid configuration or input. The message names the offending
/// argument, the value it had and what was expected.
class Error : public std::invalid_argument {
 public:
  explicit Error(const std::string& what) : std::invalid_argument(what) {}
};

/// Training diverged: a loss, a gradient or a parameter became non-finite. The message names
/// the phase, the iteration and the setting to look at.
class Diverged : public Error {
 public:
  using Error::Error;
};

namespace detail {

template <class... Parts>
[[nodiscard]] std::string concat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

/// Throws hyperx::Error with the concatenated message unless `condition` holds.
template <class... Parts>
void require(bool condition, Parts&&... message) {
  if (!condition) throw Error(concat(std::forward<Parts>(message)...));
}

/// `what` must be a rows x cols matrix.
template <class Derived>
void require_shape(const char* what, const Eigen::DenseBase<Derived>& m, Eigen::Index rows,
                   Eigen::Index cols) {
  require(m.rows() == rows && m.cols() == cols, what, ": expected shape ", rows, "x", cols,
          ", got ", m.rows(), "x", m.cols());
}

/// `what` must have `rows` rows (any number of columns, i.e. any batch size).
template <class Derived>
void require_rows(const char* what, const Eigen::DenseBase<Derived>& m, Eigen::Index rows) {
  require(m.rows() == rows, what, ": expected ", rows, " rows (features), got ", m.rows(),
          " (shape ", m.rows(), "x", m.cols(), ")");
}

/// A size argument must be positive.
inline void require_positive(const char* what, Eigen::Index value) {
  require(value > 0, what, ": expected a positive size, got ", value);
}

/// Every entry of `what` must be finite; names the first bad entry.
template <class Derived>
void require_finite(const char* what, const Eigen::DenseBase<Derived>& m) {
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      if (!std::isfinite(static_cast<double>(m(r, c))))
        throw Error(
            concat(what, ": expected finite values, got ", m(r, c), " at (", r, ", ", c, ")"));
}

}  // namespace detail
}  // namespace hyperx
