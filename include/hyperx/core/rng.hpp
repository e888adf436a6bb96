// The one random number generator of hyperx: xoshiro256** seeded through splitmix64.
//
// Why our own instead of <random>: the standard distributions are implementation-defined, so
// std::normal_distribution gives different numbers on different standard libraries. Every
// draw here is specified bit for bit, so a seed names one run on every platform.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#include "hyperx/core/error.hpp"

namespace hyperx {

namespace detail {
/// splitmix64 (Steele, Lea, Flood 2014): a bijective mixer, used to expand seeds.
constexpr std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace detail

/// Seeded generator with independent derived streams.
///
/// `Rng(seed).stream(k)` depends only on the seed and k, never on how many numbers have
/// been drawn, so each environment or sampler can own its stream and the results do not
/// change when another component draws more or less.
class Rng {
 public:
  using result_type = std::uint64_t;
  using State = std::array<std::uint64_t, 4>;

  explicit Rng(std::uint64_t seed = 0) : key_(seed) {
    std::uint64_t x = seed;
    for (auto& word : state_) word = detail::splitmix64(x);
  }

  /// An independent generator for sub-stream `id` (environment index, sampler, ...).
  [[nodiscard]] Rng stream(std::uint64_t id) const {
    std::uint64_t x = key_ ^ (0xD1B54A32D192ED03ull * (id + 1));
    return Rng(detail::splitmix64(x));
  }

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }

  /// Next 64 random bits (xoshiro256**, Blackman and Vigna 2018).
  result_type operator()() {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  /// Uniform in [0, 1): the top 53 bits as a double.
  double uniform() { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }

  /// Uniform in [low, high).
  double uniform(double low, double high) { return low + (high - low) * uniform(); }

  /// Uniform integer in [0, n), without modulo bias (rejection of the incomplete last block).
  std::uint64_t below(std::uint64_t n) {
    detail::require(n > 0, "Rng::below: expected n > 0, got ", n);
    const std::uint64_t limit = max() - max() % n;  // largest multiple of n, exclusive
    for (;;) {
      const std::uint64_t x = (*this)();
      if (x < limit) return x % n;
    }
  }

  /// Standard normal by the Box-Muller transform; one draw uses two uniforms.
  double normal() {
    const double u1 = 1.0 - uniform();  // in (0, 1], so log is finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

  double normal(double mean, double stddev) { return mean + stddev * normal(); }

  /// The full generator state, for checkpoints; `set_state` restores it exactly.
  [[nodiscard]] State state() const { return state_; }
  [[nodiscard]] std::uint64_t key() const { return key_; }
  void set_state(const State& s, std::uint64_t key) {
    detail::require(s[0] | s[1] | s[2] | s[3], "Rng::set_state: the all-zero state is invalid");
    state_ = s;
    key_ = key;
  }

  /// Saves or restores the generator state (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("state", state_);
    ar("key", key_);
  }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::uint64_t key_;
  State state_{};
};

}  // namespace hyperx
