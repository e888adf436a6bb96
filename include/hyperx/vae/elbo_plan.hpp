// Which ELBO terms and which decodes enter one VAE loss, and with what weight.
#pragma once

#include <algorithm>
#include <numeric>
#include <vector>

#include "hyperx/core/rng.hpp"
#include "hyperx/vae/config.hpp"
#include "hyperx/vae/split_input_mlp.hpp"

namespace hyperx::vae {

/// The terms of
///   ELBO = sum_b [ sum_t KL(q_t || q_{t-1}) (q_{-1} = N(0, I)),
///                  sum_t sum_k -log p(r_{k+1}, s_{k+1} | s_k, a_k, m_t) ]
/// selected for one batch: for trajectory b of length L_b the ELBO terms are t = 0..L_b (b_0
/// the prior) and each decodes the transitions k = 0..L_b - 1, past and future; padded steps
/// take no part. Weights realise the reductions of the reference: over ELBO terms (average
/// or sum), over decodes (average or sum), over trajectories (average for reconstructions;
/// the reference sums KL and task terms, `Reduction`).
template <class Scalar>
struct ElboPlan {
  std::vector<Index> elbo_col;    ///< column t * B + b of the beliefs b_0..b_T
  std::vector<Index> elbo_t;      ///< t of that term
  std::vector<Index> elbo_traj;   ///< b of that term
  std::vector<Scalar> kl_weight;  ///< weight of KL(q_t || q_{t-1}) (also used for the task loss)
  std::vector<Scalar> task_weight;
  DecodePairs<Scalar> decodes;  ///< (belief column, transition column k * B + b, weight)

  /// Builds the plan for trajectories of the given lengths in a batch of T steps.
  /// Subsampling (vae_subsample_elbos / _decodes) draws from `rng` as the reference does:
  /// with equal lengths, terms and decodes uniformly with replacement; with unequal lengths,
  /// terms per trajectory without replacement (unless more are asked than exist) and decodes
  /// with replacement.
  /// The decodes of each trajectory form one shard (DecodePairs), so the decoder grid runs in
  /// parallel over trajectories.
  static ElboPlan build(const std::vector<Index>& lengths, Index T, const VaeConfig& c, Rng& rng) {
    ElboPlan p;
    p.assign(lengths, T, c, rng);
    return p;
  }

  /// The same in place, reusing this plan's storage.
  void assign(const std::vector<Index>& lengths, Index T, const VaeConfig& c, Rng& rng) {
    const Index B = Index(lengths.size());
    detail::require(B > 0, "ElboPlan: expected at least one trajectory");
    const bool equal =
        std::adjacent_find(lengths.begin(), lengths.end(), std::not_equal_to<>()) == lengths.end();
    ElboPlan& p = *this;
    for (auto* v : {&elbo_col, &elbo_t, &elbo_traj}) v->clear();
    kl_weight.clear();
    task_weight.clear();
    decodes.clear();
    const Scalar per_traj_rec = Scalar(1) / Scalar(B);
    const Scalar per_traj_kl =
        c.kl_over_trajectories == Reduction::Mean ? Scalar(1) / Scalar(B) : Scalar(1);
    const Scalar per_traj_task =
        c.task_loss_over_trajectories == Reduction::Mean ? Scalar(1) / Scalar(B) : Scalar(1);
    for (Index b = 0; b < B; ++b) {
      const Index L = lengths[std::size_t(b)];
      detail::require(L >= 0 && L <= T, "ElboPlan: lengths[", b, "] = ", L, " is outside [0, ", T,
                      "]");
      // ELBO terms of this trajectory.
      p.decodes.begin_shard();
      std::vector<Index>& terms = terms_;
      terms.clear();
      if (c.vae_subsample_elbos) {
        const Index n = *c.vae_subsample_elbos;
        if (equal || n > L + 1) {
          for (Index i = 0; i < n; ++i) terms.push_back(Index(rng.below(std::uint64_t(L + 1))));
        } else {
          std::vector<Index>& all = all_;
          all.resize(static_cast<std::size_t>(L + 1));
          std::iota(all.begin(), all.end(), Index(0));
          for (Index i = 0; i < n; ++i)
            std::swap(all[std::size_t(i)],
                      all[std::size_t(i + Index(rng.below(std::uint64_t(L + 1 - i))))]);
          terms.assign(all.begin(), all.begin() + n);
        }
      } else {
        terms.resize(std::size_t(L + 1));
        std::iota(terms.begin(), terms.end(), Index(0));
      }
      const Scalar w_elbo = c.vae_avg_elbo_terms ? Scalar(1) / Scalar(terms.size()) : Scalar(1);
      for (Index t : terms) {
        const Index col = t * B + b;
        p.elbo_col.push_back(col);
        p.elbo_t.push_back(t);
        p.elbo_traj.push_back(b);
        p.kl_weight.push_back(w_elbo * per_traj_kl);
        p.task_weight.push_back(w_elbo * per_traj_task);
        if (L == 0) continue;  // nothing to decode
        if (c.vae_subsample_decodes) {
          const Index n = *c.vae_subsample_decodes;
          const Scalar w = w_elbo * per_traj_rec *
                           (c.vae_avg_reconstruction_terms ? Scalar(1) / Scalar(n) : Scalar(1));
          for (Index i = 0; i < n; ++i)
            p.decodes.push(col, Index(rng.below(std::uint64_t(L))) * B + b, w);
        } else {
          const Scalar w = w_elbo * per_traj_rec *
                           (c.vae_avg_reconstruction_terms ? Scalar(1) / Scalar(L) : Scalar(1));
          for (Index k = 0; k < L; ++k) p.decodes.push(col, k * B + b, w);
        }
      }
    }
  }

 private:
  std::vector<Index> terms_, all_;  // scratch of assign
};

}  // namespace hyperx::vae
