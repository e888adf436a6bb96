// Reading the PyTorch fixtures (tests/data/*.json, written by the tools/make_*fixture*.py
// scripts) and comparing with them. Tensors are stored in torch's layout: (B, F) for a batch,
// (T, B, F) for a sequence; hyperx is features x batch with time-major columns t * B + b.
#pragma once

#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <hyperx/core/types.hpp>
#include <hyperx/nn/parameter_arena.hpp>
#include <hyperx/vae/config.hpp>

namespace hyperx::test::fixture {

using Json = nlohmann::json;
using Mat = Matrix<float>;
using Vec = Vector<float>;
using RowVec = RowVector<float>;

/// The tolerance of every fixture comparison: |got - want| <= 1e-5 * max(1, |want|).
inline constexpr double kTolerance = 1e-5;

inline void require(bool condition, const std::string& message) {
  if (!condition) throw std::runtime_error(message);
}

/// Parses tests/data/<file>. A missing or malformed fixture throws, which fails the test.
inline Json load_fixture(const std::string& file,
                         const std::string& generator = "tools/make_fixtures.py") {
  const std::string path = std::string(HYPERX_TEST_DATA_DIR) + "/" + file;
  std::ifstream in(path);
  require(in.good(),
          "cannot open fixture " + path + " (regenerate with /usr/bin/python3 " + generator + ")");
  return Json::parse(in);
}

/// A (rows, cols) nested list as a rows x cols matrix (of floats unless S says otherwise).
template <class S = float>
Matrix<S> matrix(const Json& j) {
  require(j.is_array() && !j.empty() && j.at(0).is_array(), "expected a non-empty 2-D list");
  const auto rows = j.size(), cols = j.at(0).size();
  Matrix<S> m(static_cast<Index>(rows), static_cast<Index>(cols));
  for (std::size_t r = 0; r < rows; ++r) {
    require(j.at(r).size() == cols, "ragged 2-D list");
    for (std::size_t c = 0; c < cols; ++c) m(Index(r), Index(c)) = j.at(r).at(c).get<S>();
  }
  return m;
}

/// A 1-D list as a column vector.
template <class S = float>
Vector<S> vector(const Json& j) {
  require(j.is_array() && !j.empty() && !j.at(0).is_array(), "expected a non-empty 1-D list");
  Vector<S> v(static_cast<Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) v(Index(i)) = j.at(i).get<S>();
  return v;
}

/// A 1-D list as a column vector of doubles (running statistics are kept in double).
inline Vector<double> vector_double(const Json& j) {
  require(j.is_array() && !j.empty(), "expected a non-empty 1-D list");
  Vector<double> v(static_cast<Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) v(Index(i)) = j.at(i).get<double>();
  return v;
}

inline RowVec row(const Json& j) { return vector(j).transpose(); }

/// A torch batch (B, F) as F x B.
template <class S = float>
Matrix<S> batch(const Json& j) {
  return matrix<S>(j).transpose();
}

/// A torch sequence (T, B, F) as F x TB, column t * B + b.
template <class S = float>
Matrix<S> sequence(const Json& j) {
  require(j.is_array() && !j.empty(), "expected a non-empty 3-D list");
  const Index T = static_cast<Index>(j.size());
  const Matrix<S> first = batch<S>(j.at(0));
  const Index F = first.rows(), B = first.cols();
  Matrix<S> m(F, T * B);
  for (Index t = 0; t < T; ++t) {
    const Matrix<S> step = batch<S>(j.at(static_cast<std::size_t>(t)));
    require(step.rows() == F && step.cols() == B, "ragged 3-D list");
    m.middleCols(t * B, B) = step;
  }
  return m;
}

/// A torch parameter (1-D bias or 2-D weight) in the arena's shape (N x 1 or out x in).
template <class S = float>
Matrix<S> parameter(const Json& j) {
  return j.at(0).is_array() ? matrix<S>(j) : Matrix<S>(vector<S>(j));
}

/// The belief encoder's sizes of a fixture's configuration (every one must be present): what
/// the VAE and the RL2 fixtures share.
inline void read_encoder_sizes(const Json& j, vae::VaeConfig& c) {
  c.state_dim = j.at("state_dim").get<Index>();
  c.action_dim = j.at("action_dim").get<Index>();
  c.action_embedding_size = j.at("action_embedding_size").get<Index>();
  c.state_embedding_size = j.at("state_embedding_size").get<Index>();
  c.reward_embedding_size = j.at("reward_embedding_size").get<Index>();
  c.encoder_layers_before_gru = j.at("encoder_layers_before_gru").get<std::vector<Index>>();
  c.encoder_gru_hidden_size = j.at("encoder_gru_hidden_size").get<Index>();
  c.encoder_layers_after_gru = j.at("encoder_layers_after_gru").get<std::vector<Index>>();
  c.latent_dim = j.at("latent_dim").get<Index>();
  c.squash_actions = j.at("squash_actions").get<bool>();
}

/// Copies the fixture's parameters into the arena by name, one-to-one: a tensor missing on
/// either side, or of another shape, fails.
template <class S>
void load_parameters(nn::ParameterArena<S>& arena, const Json& params) {
  require(arena.entries().size() == params.size(),
          "the fixture has " + std::to_string(params.size()) + " tensors, the arena " +
              std::to_string(arena.entries().size()));
  for (const auto& entry : arena.entries()) {
    require(params.contains(entry.name), "the fixture has no tensor " + entry.name);
    const Matrix<S> value = parameter<S>(params.at(entry.name));
    require(value.rows() == entry.param.rows && value.cols() == entry.param.cols,
            entry.name + ": the fixture's shape differs from the arena's");
    arena.value(entry.param) = value;
  }
  arena.zero_grad();
}

/// The worst scaled error |got - want| / max(1, |want|) over all entries (NaN counts as
/// infinite), and where it is.
struct WorstEntry {
  double error = -1;
  Index row = 0, col = 0;
};
inline WorstEntry worst_entry(const Mat& got, const Mat& want) {
  WorstEntry w;
  for (Index c = 0; c < got.cols(); ++c)
    for (Index r = 0; r < got.rows(); ++r) {
      const double g = got(r, c), x = want(r, c);
      double e = std::abs(g - x) / std::max(1.0, std::abs(x));
      if (std::isnan(e)) e = std::numeric_limits<double>::infinity();
      if (e > w.error) w = {e, r, c};
    }
  return w;
}

/// |got - want| <= kTolerance * max(1, |want|) for every entry. The message names the worst
/// entry; its scaled error is recorded as a test property (see --gtest_output=json) and, when
/// `worst` is not null, stored there.
inline testing::AssertionResult matches(const std::string& what, const Mat& got, const Mat& want,
                                        double* worst = nullptr) {
  if (got.rows() != want.rows() || got.cols() != want.cols())
    return testing::AssertionFailure() << what << ": shape " << got.rows() << "x" << got.cols()
                                       << ", torch has " << want.rows() << "x" << want.cols();
  const WorstEntry w = worst_entry(got, want);
  if (worst) *worst = w.error;
  std::ostringstream text;
  text << std::scientific << std::setprecision(2) << w.error;
  testing::Test::RecordProperty(what, text.str());
  if (w.error <= kTolerance) return testing::AssertionSuccess();
  // Formatted here: gtest's own stream would print every float with 17 digits.
  std::ostringstream message;
  message << what << ": worst entry (" << w.row << ", " << w.col << ") is " << std::setprecision(9)
          << got(w.row, w.col) << ", torch has " << want(w.row, w.col) << " (scaled error "
          << text.str() << " > " << kTolerance << ")";
  return testing::AssertionFailure() << message.str();
}

}  // namespace hyperx::test::fixture
