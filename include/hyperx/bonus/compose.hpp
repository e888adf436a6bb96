// Composing bonuses by type: Normalised<B>, Sum<B...>, Annealed<B>, None, and the BonusModel
// concept the agent is written against. Combinators nest freely (Normalised<Sum<...>>,
// Annealed<Normalised<...>>); every bonus names the parts it reports in one static
// part_names(), the metrics' bonus columns.
#pragma once

#include <cmath>
#include <concepts>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "hyperx/bonus/belief_model.hpp"
#include "hyperx/bonus/bonus_batch.hpp"
#include "hyperx/bonus/config.hpp"
#include "hyperx/core/archive.hpp"
#include "hyperx/core/running_mean_std.hpp"

namespace hyperx::bonus {

/// A reward bonus over rollout batches, for a belief model of type Model: built from
/// (config, dims, seed); `reward(batch, model, rng)` gives the bonus of every step with its
/// parts, in the order of the static `part_names()`; `update(frames, model, rng)` trains or
/// anneals it; `serialize` saves and restores its state (checkpoints).
template <class B, class Scalar, class Model = NoBeliefModel>
concept BonusModel =
    std::constructible_from<B, const BonusConfig&, const BonusDims&, std::uint64_t> &&
    requires(B b, const BonusBatch<Scalar>& batch, Model* model, Rng& rng, ArchiveWriter& w,
             ArchiveReader& r) {
  { b.reward(batch, model, rng) } -> std::same_as<BonusValue<Scalar>>;
  b.update(1.0, model, rng);
  { B::part_names() } -> std::same_as<std::vector<std::string>>;
  b.serialize(w);
  b.serialize(r);
};

namespace compose_detail {

/// A bonus's weight in the config where it has one (Inner::weight), else 1.
template <class B>
double weight(const BonusConfig& c) {
  if constexpr (requires { B::weight(c); })
    return B::weight(c);
  else
    return 1.0;
}

/// The name of a normalised bonus's part: the inner bonus's name where it has one.
template <class B>
std::string normalised_label() {
  if constexpr (requires { B::name; })
    return B::name;
  else
    return "normalised";
}

inline std::vector<std::string> append(std::vector<std::string> v, std::string name) {
  v.push_back(std::move(name));
  return v;
}

}  // namespace compose_detail

/// Writes b's bonus of `batch` into `out`: out.total, and b's parts from out.used on. Uses b's
/// in-place `reward(batch, model, rng, out)` where it has one (every bonus of the library: no
/// allocation once `out` has its size), else its value form.
template <class B, class Scalar, class Model>
void reward_into(B& b, const BonusBatch<Scalar>& batch, Model* model, Rng& rng,
                 BonusValue<Scalar>& out) {
  if constexpr (requires { b.reward(batch, model, rng, out); }) {
    b.reward(batch, model, rng, out);
  } else {
    const BonusValue<Scalar> v = b.reward(batch, model, rng);
    out.total = v.total;
    for (const auto& [name, x] : v.parts) out.push_part(name, x);
  }
}

/// The whole bonus of `batch` into `out`, reusing its storage from the last call.
template <class B, class Scalar, class Model>
void bonus_of(B& b, const BonusBatch<Scalar>& batch, Model* model, Rng& rng,
              BonusValue<Scalar>& out) {
  out.restart();
  reward_into(b, batch, model, rng, out);
  out.finish();
}

/// The value form of a bonus with an in-place form (what BonusModel asks for).
template <class B, class Scalar, class Model>
BonusValue<Scalar> value_of(B& b, const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
  BonusValue<Scalar> v;
  bonus_of(b, batch, model, rng, v);
  return v;
}

/// No bonus (VariBAD).
template <class Scalar>
class None {
 public:
  None(const BonusConfig&, const BonusDims&, std::uint64_t) {}
  template <class Model>
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
    return value_of(*this, batch, model, rng);
  }
  template <class Model>
  void reward(const BonusBatch<Scalar>& batch, Model*, Rng&, BonusValue<Scalar>& out) {
    out.total.setZero(batch.size());
  }
  template <class Model>
  void update(double, Model*, Rng&) {}
  static std::vector<std::string> part_names() { return {}; }
  /// Stateless: saves nothing.
  template <class Archive>
  void serialize(Archive&) {}
};

/// b / sqrt(var(R_b) + 1e-8), clipped at intrinsic_rew_clip_rewards, times the inner bonus's
/// weight (1 for an inner bonus without one, such as a Sum), where R_b is the bonus's own
/// discounted return per environment (gamma; restarted where a meta-episode ends) and var its
/// running variance over environments and steps.
template <class Inner>
class Normalised {
 public:
  Normalised(const BonusConfig& c, const BonusDims& d, std::uint64_t seed)
      : inner_(c, d, seed),
        weight_(compose_detail::weight<Inner>(c)),
        gamma_(c.gamma),
        clip_(c.intrinsic_rew_clip_rewards),
        ret_(Vector<double>::Zero(d.num_envs)),
        rms_(1),
        label_(compose_detail::normalised_label<Inner>()) {
    detail::require(d.num_envs > 0, "Normalised: num_envs must be positive, got ", d.num_envs);
  }

  [[nodiscard]] Inner& inner() { return inner_; }
  [[nodiscard]] const RunningMeanStd& return_statistics() const { return rms_; }
  static std::vector<std::string> part_names() {
    return compose_detail::append(Inner::part_names(), compose_detail::normalised_label<Inner>());
  }

  template <class Scalar, class Model>
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
    return value_of(*this, batch, model, rng);
  }
  template <class Scalar, class Model>
  void reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng, BonusValue<Scalar>& out) {
    reward_into(inner_, batch, model, rng, out);
    RowVector<Scalar>& b = out.total;
    const Index N = ret_.size();
    detail::require(batch.size() % N == 0 && batch.done.size() == batch.size(),
                    "Normalised: the batch has ", batch.size(), " steps and ", batch.done.size(),
                    " done flags; expected a multiple of ", N);
    // R_i <- gamma R_i + b_i step by step, merging each step's N returns into the statistics.
    for (Index t = 0; t < batch.size() / N; ++t) {
      for (Index i = 0; i < N; ++i) ret_(i) = gamma_ * ret_(i) + double(b(t * N + i));
      rms_.update(ret_.transpose(), RunningMeanStd::BatchVariance::Sample);
      for (Index i = 0; i < N; ++i)
        if (batch.done(t * N + i) != 0) ret_(i) = 0;
    }
    b *= Scalar(1.0 / std::sqrt(rms_.var()(0) + 1e-8));
    if (clip_) b = b.cwiseMax(Scalar(-*clip_)).cwiseMin(Scalar(*clip_));
    b *= Scalar(weight_);
    out.push_part(label_, b);
  }

  template <class Model>
  void update(double frames, Model* model, Rng& rng) {
    inner_.update(frames, model, rng);
  }

  /// Saves or restores the inner bonus and the bonus returns with their statistics; weight,
  /// gamma and clip are the configuration's (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("inner", inner_);
    ar("ret", ret_);
    ar("rms", rms_);
  }

 private:
  Inner inner_;
  double weight_, gamma_;
  std::optional<double> clip_;
  Vector<double> ret_;
  RunningMeanStd rms_;
  std::string label_;
};

/// The sum of several bonuses; each reports its parts.
template <class... Bs>
class Sum {
 public:
  static constexpr std::size_t size = sizeof...(Bs);

  Sum(const BonusConfig& c, const BonusDims& d, std::uint64_t seed)
      : parts_(make(c, d, seed, std::index_sequence_for<Bs...>{})) {}

  template <std::size_t I>
  [[nodiscard]] auto& part() {
    return std::get<I>(parts_);
  }
  static std::vector<std::string> part_names() {
    std::vector<std::string> v;
    (
        [&] {
          for (auto& n : Bs::part_names()) v.push_back(n);
        }(),
        ...);
    return v;
  }

  template <class Scalar, class Model>
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
    return value_of(*this, batch, model, rng);
  }
  template <class Scalar, class Model>
  void reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng, BonusValue<Scalar>& out) {
    // The running total lives in out.sums[d] (by index: a nested Sum may grow the vector).
    const std::size_t d = out.depth++;
    if (out.sums.size() <= d) out.sums.resize(d + 1);
    out.sums[d].setZero(batch.size());
    std::apply(
        [&](auto&... b) {
          (
              [&] {
                reward_into(b, batch, model, rng, out);
                out.sums[d] += out.total;
              }(),
              ...);
        },
        parts_);
    out.total = out.sums[d];
    --out.depth;
  }

  template <class Model>
  void update(double frames, Model* model, Rng& rng) {
    std::apply([&](auto&... b) { (b.update(frames, model, rng), ...); }, parts_);
  }

  /// Saves or restores each part as "part0", "part1", ... (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    std::size_t i = 0;  // the comma fold runs left to right
    std::apply([&](auto&... b) { (ar("part" + std::to_string(i++), b), ...); }, parts_);
  }

 private:
  template <std::size_t... I>
  static std::tuple<Bs...> make(const BonusConfig& c, const BonusDims& d, std::uint64_t seed,
                                std::index_sequence<I...>) {
    // Each part draws its random networks from its own stream of the seed.
    return std::tuple<Bs...>(Bs(c, d, Rng(seed).stream(I)())...);
  }
  std::tuple<Bs...> parts_;
};

/// The inner bonus times w = 1 - frames / num_frames (never below 0), updated by `update`;
/// with anneal_exploration_bonus_weights false, w stays 1.
template <class Inner>
class Annealed {
 public:
  static constexpr const char* label = "annealed_total";

  Annealed(const BonusConfig& c, const BonusDims& d, std::uint64_t seed)
      : inner_(c, d, seed),
        anneal_(c.anneal_exploration_bonus_weights),
        num_frames_(c.num_frames) {}

  [[nodiscard]] Inner& inner() { return inner_; }
  [[nodiscard]] double weight() const { return weight_; }
  /// A new annealing horizon (a run extended to more frames): from the next update on,
  /// w = 1 - frames / num_frames.
  void set_num_frames(double num_frames) {
    detail::require(num_frames > 0 && std::isfinite(num_frames),
                    "Annealed::set_num_frames: expected a positive horizon, got ", num_frames);
    num_frames_ = num_frames;
  }
  static std::vector<std::string> part_names() {
    return compose_detail::append(Inner::part_names(), label);
  }

  template <class Scalar, class Model>
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
    return value_of(*this, batch, model, rng);
  }
  template <class Scalar, class Model>
  void reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng, BonusValue<Scalar>& out) {
    reward_into(inner_, batch, model, rng, out);
    out.total *= Scalar(weight_);
    out.push_part(label, out.total);
  }

  template <class Model>
  void update(double frames, Model* model, Rng& rng) {
    if (anneal_) weight_ = std::max(0.0, 1.0 - frames / num_frames_);
    inner_.update(frames, model, rng);
  }

  /// Saves or restores the inner bonus and the current weight (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("inner", inner_);
    ar("weight", weight_);
  }

 private:
  Inner inner_;
  bool anneal_;
  double num_frames_;
  double weight_ = 1.0;
};

}  // namespace hyperx::bonus
