// What training and evaluation report: per-iteration statistics, per-phase timings, and the
// per-episode returns of an evaluation with their confidence intervals.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "hyperx/core/types.hpp"
#include "hyperx/rl/ppo.hpp"
#include "hyperx/vae/varibad.hpp"

namespace hyperx::train {

/// Wall time of one iteration by phase, in seconds.
struct PhaseTimes {
  double rollout = 0;  ///< acting, stepping, one encoder step per env step, storing
  double bonus = 0;    ///< the bonuses of the whole rollout (RND forward, VAE error)
  double ppo = 0;      ///< returns and the PPO epochs
  double vae = 0;      ///< num_vae_updates ELBO steps (and re-encoding the running trajectories)
  double rnd = 0;      ///< the RND predictor update
  [[nodiscard]] double total() const { return rollout + bonus + ppo + vae + rnd; }
  PhaseTimes& operator+=(const PhaseTimes& o) {
    rollout += o.rollout, bonus += o.bonus, ppo += o.ppo, vae += o.vae, rnd += o.rnd;
    return *this;
  }
};

/// One meta-training iteration.
struct IterationStats {
  Index iteration = 0;           ///< iterations completed, this one included
  double frames = 0;             ///< frames after it
  bool updated = false;          ///< false while precollecting or pre-fitting the RND predictor
  double reward_raw = 0;         ///< mean environment reward of the rollout
  double reward_normalised = 0;  ///< mean of the normalised reward (what PPO sees, bonus aside)
  double belief_mean = 0;        ///< mean over the rollout of the posterior means' entries
  double belief_logvar = 0;      ///< mean over the rollout of the posterior log-variances
  double bonus = 0;              ///< mean total bonus of the rollout (after weights and annealing)
  std::vector<std::pair<std::string, double>> bonus_parts;  ///< mean of each named part
  rl::PpoStats ppo;
  vae::ElboLosses vae;  ///< of the last VAE update
  double rnd_loss = 0;  ///< of the last predictor update (0 without a novelty bonus)
  PhaseTimes times;
};

/// Mean, sample standard deviation and a 95% normal-approximation confidence half-width.
struct Summary {
  double mean = 0, stddev = 0, ci95 = 0;
  Index count = 0;
};

inline Summary summarise(const std::vector<double>& xs) {
  Summary s;
  s.count = Index(xs.size());
  if (xs.empty()) return s;
  for (double x : xs) s.mean += x;
  s.mean /= double(xs.size());
  if (xs.size() > 1) {
    double ss = 0;
    for (double x : xs) ss += (x - s.mean) * (x - s.mean);
    s.stddev = std::sqrt(ss / double(xs.size() - 1));
    s.ci95 = 1.96 * s.stddev / std::sqrt(double(xs.size()));
  }
  return s;
}

/// One recorded meta-episode of an evaluation (for pictures and strategy metrics).
struct EpisodeRecord {
  Vector<double> task;
  Matrix<double> observations;  ///< obs_dim x (steps + 1): the first observation, then each step's
  std::vector<double> rewards;  ///< per step
  std::vector<Index> episode;   ///< the MDP episode (0..k-1) of each step
};

/// Named numbers that tell strategies apart (train/strategy.hpp), in a fixed order per
/// environment.
using StrategyMetrics = std::vector<std::pair<std::string, double>>;

/// An evaluation on fresh tasks: one meta-episode of k MDP episodes per task, deterministic
/// actions, the belief updated online from the prior.
struct EvalReport {
  double frames = 0;
  Index iteration = 0;
  Matrix<double> returns;  ///< k x tasks: return of each MDP episode
  Matrix<double> success;  ///< k x tasks: 1 if the episode succeeded (empty if undefined)
  std::vector<EpisodeRecord> records;
  StrategyMetrics strategy;  ///< filled by Agent::train from all its tasks' records

  [[nodiscard]] Index tasks() const { return returns.cols(); }
  [[nodiscard]] Index episodes() const { return returns.rows(); }
  [[nodiscard]] bool has_success() const { return success.size() > 0; }
  /// Return of episode k over tasks.
  [[nodiscard]] Summary episode_return(Index k) const {
    std::vector<double> xs;
    for (Index j = 0; j < returns.cols(); ++j) xs.push_back(returns(k, j));
    return summarise(xs);
  }
  [[nodiscard]] double success_rate(Index k) const {
    return has_success() ? success.row(k).mean() : std::nan("");
  }
  /// The return of a whole meta-episode (all k episodes), the quantity meta-training maximises.
  [[nodiscard]] Summary meta_return() const {
    std::vector<double> xs;
    for (Index j = 0; j < returns.cols(); ++j) xs.push_back(returns.col(j).sum());
    return summarise(xs);
  }
};

}  // namespace hyperx::train
