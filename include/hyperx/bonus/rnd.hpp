// Random network distillation with randomised prior functions (HyperX appendix A.1):
// B fixed random prior networks f_j and trained predictors g_j.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hyperx/bonus/config.hpp"
#include "hyperx/core/running_mean_std.hpp"
#include "hyperx/core/thread_pool.hpp"
#include "hyperx/nn/mlp.hpp"
#include "hyperx/optim/adam.hpp"

namespace hyperx::bonus {

/// Inputs come in parts (state part, belief part, ...), each features x n.
template <class Scalar>
using InputParts = std::vector<Matrix<Scalar>>;

/// An ensemble of B (prior, predictor) pairs on multi-part inputs x = (x_1, ..., x_P).
///
/// Prior f_j: each part embedded by its own linear layer (width rpf_embedding_dim), ReLU after
/// the concatenation, ReLU layers `layers_rpf_prior`, linear output; every parameter multiplied
/// by rpf_init_weight_scale; never trained. Predictor g_j: an MLP on the concatenated parts
/// (`layers_rpf_predictor`, ReLU), trained with Adam (lr_rpf) on the mean squared error.
/// Per input, e_j = mean_d (f_j - g_j)_d^2 and the bonus is eq. (8):
///   r = max(0, mean_j e_j + beta var_j e_j - sigma_A^2)
/// (var the sample variance over the B pairs; 0 for B = 1).
template <class Scalar>
class RndEnsemble {
 public:
  RndEnsemble(const BonusConfig& c, const std::vector<Index>& part_dims, std::uint64_t seed)
      : config_((c.validate(), c)),
        dims_(part_dims),
        prior_arena_(std::make_unique<nn::ParameterArena<Scalar>>()),
        predictor_arena_(std::make_unique<nn::ParameterArena<Scalar>>()) {
    detail::require(!part_dims.empty(), "RndEnsemble: expected at least one input part");
    Index total = 0;
    for (std::size_t p = 0; p < part_dims.size(); ++p) {
      detail::require(part_dims[p] > 0, "RndEnsemble: input part ", p, " has size ", part_dims[p],
                      "; expected > 0");
      total += part_dims[p];
      rms_.emplace_back(part_dims[p]);
    }
    Rng rng(seed);
    for (Index j = 0; j < c.rpf_ensemble_size; ++j) {
      Prior prior;
      {
        typename nn::ParameterArena<Scalar>::GroupScope scope(*prior_arena_,
                                                              "prior" + std::to_string(j));
        for (std::size_t p = 0; p < part_dims.size(); ++p)
          prior.embed.emplace_back(*prior_arena_, "embed" + std::to_string(p), part_dims[p],
                                   c.rpf_embedding_dim, rng);
        std::vector<Index> widths{c.rpf_embedding_dim * Index(part_dims.size())};
        widths.insert(widths.end(), c.layers_rpf_prior.begin(), c.layers_rpf_prior.end());
        widths.push_back(c.rpf_output_dim);
        prior.mlp.emplace(*prior_arena_, "mlp", widths, nn::Activation::ReLU, rng);
      }
      priors_.push_back(std::move(prior));
      std::vector<Index> widths{total};
      widths.insert(widths.end(), c.layers_rpf_predictor.begin(), c.layers_rpf_predictor.end());
      widths.push_back(c.rpf_output_dim);
      predictors_.emplace_back(*predictor_arena_, "predictor" + std::to_string(j), widths,
                               nn::Activation::ReLU, rng);
    }
    if (c.rpf_use_orthogonal_init)
      for (auto* arena : {prior_arena_.get(), predictor_arena_.get()})
        for (const auto& e : arena->entries()) {
          if (e.name.find("weight") != std::string::npos)
            nn::init::orthogonal(arena->value(e.param), 1.0, rng);
          else
            nn::init::constant(arena->value(e.param), 0.0);
        }
    prior_arena_->values() *= Scalar(c.rpf_init_weight_scale);
    adam_.emplace(predictor_arena_->size(), optim::AdamOptions{.lr = c.lr_rpf});
  }

  [[nodiscard]] Index ensemble_size() const { return Index(priors_.size()); }
  [[nodiscard]] const nn::ParameterArena<Scalar>& prior_parameters() const { return *prior_arena_; }
  [[nodiscard]] nn::ParameterArena<Scalar>& predictor_parameters() { return *predictor_arena_; }

  /// Updates the running std of each input part (used when rpf_norm_inputs).
  void update_normalisation(const InputParts<Scalar>& x) {
    check(x);
    for (std::size_t p = 0; p < x.size(); ++p)
      rms_[p].update(x[p], RunningMeanStd::BatchVariance::Sample, comm_);
  }

  /// Data-parallel training: the input statistics merge every process's inputs and the
  /// predictors' gradients are averaged over `comm`'s processes (null: this process alone).
  void set_communicator(Communicator* comm) { comm_ = comm; }

  /// Scoring runs on `pool` (null: the calling thread) in shards of columns; the errors do not
  /// depend on the number of threads.
  void set_thread_pool(ThreadPool* pool) { pool_ = pool; }

  /// Scoring cuts a batch of n inputs into score_shards(n) shards of consecutive columns, at
  /// most max_score_shards of at least min_score_shard_columns: fixed by n alone, so that every
  /// thread count computes the same numbers.
  static constexpr Index max_score_shards = 8;
  static constexpr Index min_score_shard_columns = 128;
  [[nodiscard]] static Index score_shards(Index n) {
    return std::clamp<Index>(n / min_score_shard_columns, 1, max_score_shards);
  }

  /// e_j for every pair j (rows) and input (columns): mean over outputs of (f_j - g_j)^2.
  [[nodiscard]] Matrix<Scalar> errors(const InputParts<Scalar>& raw) {
    Matrix<Scalar> e;
    errors(raw, e);
    return e;
  }
  /// The same into `e`, reusing the ensemble's storage.
  void errors(const InputParts<Scalar>& raw, Matrix<Scalar>& e) {
    Workspace& all = scoring_;
    prepare(raw, all);
    const Index n = all.predictor.a[0].cols(), S = score_shards(n);
    e.resize(ensemble_size(), n);
    if (Index(score_shards_.size()) < S) score_shards_.resize(std::size_t(S));
    // Shard s scores columns [s n / S, (s + 1) n / S): each column's error is its own, so the
    // shards write disjoint columns of e and nothing is summed across them.
    parallel_for(pool_, S, [&](Index s) {
      const Index c0 = s * n / S, cols = (s + 1) * n / S - c0;
      ShardWorkspace& w = score_shards_[std::size_t(s)];
      w.predictor.input() = all.predictor.a[0].middleCols(c0, cols);
      for (Index j = 0; j < ensemble_size(); ++j) {
        const Matrix<Scalar>& f = prior(j, all.x, c0, cols, w.prior, w.embedded);
        const Matrix<Scalar>& g = predictors_[std::size_t(j)].forward_cached(w.predictor);
        e.block(j, c0, 1, cols) = (f - g).array().square().colwise().mean().matrix();
      }
    });
  }

  /// The bonus of eq. (8) per input.
  [[nodiscard]] RowVector<Scalar> bonus(const InputParts<Scalar>& x) {
    RowVector<Scalar> out;
    bonus(x, out);
    return out;
  }
  /// The same into `out`.
  void bonus(const InputParts<Scalar>& x, RowVector<Scalar>& out) {
    Workspace& w = scoring_;
    errors(x, w.e);
    const Matrix<Scalar>& e = w.e;
    w.mean = e.colwise().mean();
    out = w.mean;
    if (ensemble_size() > 1 && config_.rpf_beta > 0)
      out += Scalar(config_.rpf_beta) *
             ((e.rowwise() - w.mean).array().square().colwise().sum() / Scalar(ensemble_size() - 1))
                 .matrix();
    out = (out.array() - Scalar(config_.rpf_aleatoric_noise)).max(Scalar(0)).matrix();
  }

  /// One Adam step of every predictor on L = mean_j mean_inputs e_j; returns L before the step.
  Scalar update(const InputParts<Scalar>& raw) {
    Workspace& w = training_;
    prepare(raw, w);
    const Index n = w.predictor.a[0].cols(), D = config_.rpf_output_dim, B = ensemble_size();
    predictor_arena_->zero_grad();
    double loss = 0;
    for (Index j = 0; j < B; ++j) {
      const Matrix<Scalar>& target = prior(j, w.x, 0, n, w.prior, w.embedded);
      const Matrix<Scalar>& g = predictors_[std::size_t(j)].forward_cached(w.predictor);
      w.diff = g - target;
      loss += double(w.diff.squaredNorm()) / double(n * D * B);
      w.diff *= Scalar(2) / Scalar(n * D * B);
      predictors_[std::size_t(j)].backward(w.diff, w.predictor, nullptr);
    }
    if (comm_)
      comm_->average(std::span<Scalar>(predictor_arena_->grads().data(),
                                       std::size_t(predictor_arena_->size())));
    adam_->step(predictor_arena_->values(), predictor_arena_->grads());
    return Scalar(loss);
  }

  /// Saves or restores the prior and predictor parameters, the predictors' Adam state and the
  /// input statistics (see core/archive.hpp). The prior never trains, but it is saved so that a
  /// checkpoint does not depend on the seed it was built from. The statistics are entered one
  /// by one under a count that must match (a RunningMeanStd cannot be default-constructed).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("prior", *prior_arena_);
    ar("predictor", *predictor_arena_);
    ar("adam", *adam_);
    auto n = std::uint64_t(rms_.size());
    ar("rms.size", n);
    detail::require(n == rms_.size(), "RndEnsemble: the checkpoint holds ", n,
                    " input parts, this ensemble has ", rms_.size());
    for (std::size_t p = 0; p < rms_.size(); ++p) ar("rms." + std::to_string(p), rms_[p]);
  }

 private:
  /// What the bonus and the update compute on the way, reused from call to call (one each:
  /// they see batches of different sizes).
  struct Workspace {
    InputParts<Scalar> x;  ///< the inputs, normalised
    nn::MlpCache<Scalar> prior, predictor;
    Matrix<Scalar> embedded, e, diff;
    RowVector<Scalar> mean;
  };

  struct Prior {
    std::vector<nn::Linear<Scalar>> embed;
    std::optional<nn::Mlp<Scalar>> mlp;
  };

  /// What one shard of a scoring call computes on the way (one per shard, reused).
  struct ShardWorkspace {
    nn::MlpCache<Scalar> prior, predictor;
    Matrix<Scalar> embedded;
  };

  /// f_j of columns [c0, c0 + cols) of the prepared inputs x: per-part embeddings, ReLU over
  /// their concatenation, then the MLP (its output kept in `cache` until the next call).
  const Matrix<Scalar>& prior(Index j, const InputParts<Scalar>& x, Index c0, Index cols,
                              nn::MlpCache<Scalar>& cache, Matrix<Scalar>& embedded) const {
    const Prior& f = priors_[std::size_t(j)];
    const Index w = config_.rpf_embedding_dim;
    Matrix<Scalar>& h = cache.input();
    h.resize(w * Index(x.size()), cols);
    for (std::size_t p = 0; p < x.size(); ++p) {
      f.embed[p].forward(x[p].middleCols(c0, cols), embedded);
      h.middleRows(Index(p) * w, w) = embedded;
    }
    nn::activate(nn::Activation::ReLU, h);
    return f.mlp->forward_cached(cache);
  }

  /// The inputs normalised (ws.x) and concatenated into the predictors' input.
  void prepare(const InputParts<Scalar>& raw, Workspace& ws) const {
    normalise(raw, ws.x);
    concat(ws.x, ws.predictor.input());
  }

  void check(const InputParts<Scalar>& x) const {
    detail::require(x.size() == dims_.size(), "RndEnsemble: expected ", dims_.size(),
                    " input parts, got ", x.size());
    for (std::size_t p = 0; p < x.size(); ++p) {
      detail::require_rows("RndEnsemble: input part", x[p], dims_[p]);
      detail::require(x[p].cols() == x.front().cols(),
                      "RndEnsemble: input parts have different batch sizes");
    }
  }

  /// x_p / sqrt(var_p + 1e-8) where var_p != 0, when rpf_norm_inputs (the reference divides
  /// by the running std without centring).
  void normalise(const InputParts<Scalar>& raw, InputParts<Scalar>& x) const {
    check(raw);
    x.resize(raw.size());
    for (std::size_t p = 0; p < raw.size(); ++p) x[p] = raw[p];
    if (!config_.rpf_norm_inputs) return;
    for (std::size_t p = 0; p < x.size(); ++p)
      for (Index r = 0; r < x[p].rows(); ++r) {
        const double var = rms_[p].var()(r);
        if (var != 0) x[p].row(r) /= Scalar(std::sqrt(var + 1e-8));
      }
  }

  static void concat(const InputParts<Scalar>& x, Matrix<Scalar>& out) {
    Index rows = 0;
    for (const auto& p : x) rows += p.rows();
    out.resize(rows, x.front().cols());
    Index r = 0;
    for (const auto& p : x) {
      out.middleRows(r, p.rows()) = p;
      r += p.rows();
    }
  }

  BonusConfig config_;
  std::vector<Index> dims_;
  std::unique_ptr<nn::ParameterArena<Scalar>> prior_arena_, predictor_arena_;
  std::vector<Prior> priors_;
  std::vector<nn::Mlp<Scalar>> predictors_;
  std::vector<RunningMeanStd> rms_;
  std::optional<optim::Adam<Scalar>> adam_;
  Workspace scoring_, training_;
  std::vector<ShardWorkspace> score_shards_;
  ThreadPool* pool_ = nullptr;
  Communicator* comm_ = nullptr;
};

}  // namespace hyperx::bonus
