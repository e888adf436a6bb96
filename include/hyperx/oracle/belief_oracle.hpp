// The belief oracle (HyperX appendix B.4, Fig. 9A; the authors' cds_belief_oracle.py): the
// policy and the hyper-state bonus get the environment's exact belief b_t (env::HasBelief)
// instead of a learned one. Nothing is trained: it isolates the exploration problem in
// hyper-state space from the problem of learning the belief.
#pragma once

#include <cstdint>
#include <vector>

#include "hyperx/core/archive.hpp"
#include "hyperx/core/error.hpp"
#include "hyperx/vae/belief.hpp"
#include "hyperx/vae/config.hpp"

namespace hyperx::oracle {

/// A belief model (train::BeliefEncoder) whose belief is the environment's own. The agent
/// reads env.belief() after every step and hands it to `from_environment`
/// (train::ReadsEnvironmentBelief); the belief is the vector itself, so `Belief::mean` holds
/// it and `Belief::logvar` has no rows. `latent_dim` of the config is the belief's length (the
/// agent sets it from the environment).
template <class Scalar>
class BeliefOracle {
 public:
  using scalar_type = Scalar;

  BeliefOracle(const vae::VaeConfig& c, Index, Index, std::uint64_t) : dim_(c.latent_dim) {
    detail::require_positive("BeliefOracle: latent_dim (the belief's length)", dim_);
  }

  /// The belief as the environment reports it (one column per environment).
  void from_environment(const Matrix<double>& beliefs, vae::Belief<Scalar>& out) const {
    detail::require(beliefs.rows() == dim_, "BeliefOracle: the environment's belief has ",
                    beliefs.rows(), " entries, expected ", dim_);
    out.mean = beliefs.template cast<Scalar>();
    out.logvar.resize(0, beliefs.cols());
  }

  /// The uniform belief over dim tasks. The agent starts every meta-episode from the
  /// environment's belief after its reset instead (the exact prior of that environment).
  [[nodiscard]] vae::Belief<Scalar> prior(Index n) const {
    return {Matrix<Scalar>::Constant(dim_, n, Scalar(1) / Scalar(dim_)), Matrix<Scalar>(0, n)};
  }
  /// No recurrent state.
  [[nodiscard]] Index hidden_size() const { return 0; }
  /// The belief does not follow from (a, s', r) alone: the agent asks the environment
  /// (from_environment), so calling this is a usage error.
  void step(const Matrix<Scalar>&, const Matrix<Scalar>&, const Matrix<Scalar>&, Matrix<Scalar>&,
            vae::Belief<Scalar>&) const {
    throw Error(
        "BeliefOracle::step: the oracle's belief comes from the environment; call "
        "from_environment(env beliefs, out)");
  }
  void reset_hidden(Matrix<Scalar>&, const RowVector<double>&) const {}
  /// The exact belief does not depend on a model: nothing to re-encode.
  void encode_running(vae::Belief<Scalar>&, Matrix<Scalar>&) {}
  /// Keeps no data.
  void observe(const Matrix<Scalar>&, const Matrix<Scalar>&, const Matrix<Scalar>&,
               const Matrix<Scalar>&, const RowVector<double>&, const Matrix<Scalar>&,
               const std::vector<Index>&) {}
  [[nodiscard]] bool ready() const { return true; }
  /// Nothing to train: the losses are zero.
  vae::ElboLosses update() { return {}; }
  /// Saves or restores the belief's length, checked against the configuration's.
  template <class Archive>
  void serialize(Archive& ar) {
    Index dim = dim_;
    ar("belief_dim", dim);
    detail::require(dim == dim_, "BeliefOracle: the checkpoint's belief has ", dim,
                    " entries, this oracle ", dim_);
  }

 private:
  Index dim_;
};

}  // namespace hyperx::oracle
