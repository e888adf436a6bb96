// A belief model of your own inside hyperx::Agent (docs/extending.md walks through it):
// MeanEncoder, a bag-of-transitions encoder, trained with the HyperX bonuses on Treasure
// Mountain for a small budget.  Usage: hyperx-custom-belief-model [--frames N]
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <hyperx/agent.hpp>

namespace {

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
using In = hyperx::MatrixRef<float>;
using Done = Eigen::Ref<const hyperx::RowVector<double>>;

/// After n transitions x_k = (a, s', r) of a meta-episode: mean = P avg_k tanh(E x_k) with
/// fixed random E and P, logvar = log(1 / (n + 1)) (the uncertainty shrinks with evidence).
/// Hidden state, one column per environment: [sum_k tanh(E x_k); n]. The HyperX error bonus
/// is the squared error of a linear reward predictor r ~ w . [mean; s'; 1]. There is no
/// replay_hyper_states: the novelty bonus trains on its own ring of hyper-states instead.
class MeanEncoder {
 public:
  using scalar_type = float;
  using Belief = hyperx::vae::Belief<float>;

  MeanEncoder(const hyperx::vae::VaeConfig& c, Index num_envs, Index /*horizon*/,
              std::uint64_t seed)
      : rew_coeff_(c.rew_loss_coeff) {
    hyperx::Rng rng(seed);
    const auto random = [&](Index rows, Index cols) {  // unit-variance outputs for unit inputs
      Mat m(rows, cols);
      for (Index i = 0; i < m.size(); ++i) m(i) = float(rng.normal() / std::sqrt(double(cols)));
      return m;
    };
    embed_ = random(c.action_embedding_size + c.state_embedding_size + c.reward_embedding_size,
                    c.action_dim + c.state_dim + 1);
    project_ = random(c.latent_dim, embed_.rows());
    running_ = Mat::Zero(embed_.rows() + 1, num_envs);
    const Index d = c.latent_dim + c.state_dim + 1;
    xx_ = hyperx::Matrix<double>::Zero(d, d);
    xy_ = w_ = hyperx::Vector<double>::Zero(d);
  }

  // train::BeliefEncoder, in the order one iteration of the Agent calls it.
  // The Agent starts hidden states at zero, so a zero column must be "nothing seen": n = 0.
  Belief prior(Index n) const { return belief_of(Mat::Zero(hidden_size(), n)); }
  Index hidden_size() const { return running_.rows(); }
  // A learned encoder would re-embed the stored meta-episodes here; ours never changes, so
  // the running sums kept by observe() are already what it would compute.
  void encode_running(Belief& belief, Mat& hidden) {
    hidden = running_;
    belief = belief_of(hidden);
  }
  void step(const In& a, const In& s, const In& r, Mat& hidden, Belief& out) const {
    Mat x(embed_.cols(), r.cols());
    x << a, s, r;
    hidden.topRows(embed_.rows()) += (embed_ * x).array().tanh().matrix();
    hidden.bottomRows(1).array() += 1.0f;
    out = belief_of(hidden);
  }
  // The model's own copy of each running meta-episode, and the reward predictor's data.
  void observe(const In&, const In& a, const In& r, const In& s, const Done& done, const In&,
               const std::vector<Index>&) {
    Belief b;
    step(a, s, r, running_, b);
    const hyperx::Matrix<double> x = features(b, s);
    xx_ += x * x.transpose();
    xy_ += x * r.transpose().cast<double>();
    yy_ += double(r.squaredNorm());
    seen_ += r.cols();
    reset_hidden(running_, done);
  }
  void reset_hidden(Mat& hidden, const Done& done) const {
    for (Index i = 0; i < done.size(); ++i)
      if (done(i) != 0) hidden.col(i).setZero();
  }
  bool ready() const { return seen_ >= xx_.rows(); }  // at least as many rewards as weights
  // Refits w to every transition seen so far (ridge least squares: no learning rate to tune,
  // and a repeated call changes nothing); reports the fit's mean squared error.
  hyperx::vae::ElboLosses update() {
    const auto ridge = hyperx::Matrix<double>::Identity(xx_.rows(), xx_.cols()) * 1e-3;
    w_ = (xx_ + ridge).ldlt().solve(xy_);
    hyperx::vae::ElboLosses l;
    l.reward = std::max(0.0, yy_ - 2 * w_.dot(xy_) + w_.dot(xx_ * w_)) / double(seen_);
    l.total = rew_coeff_ * l.reward;
    return l;
  }
  template <class Archive>
  void serialize(Archive& ar) {
    ar("embed", embed_);
    ar("project", project_);
    ar("running", running_);
    ar("xx", xx_);
    ar("xy", xy_);
    ar("yy", yy_);
    ar("seen", seen_);
    ar("w", w_);
  }

  // bonus::ScoresTransitions: what the error bonus (bonus::VaeError) reads.
  hyperx::RowVector<float> reconstruction_error(const Belief& b, const In&, const In&, const In& r,
                                                const In& s) const {
    const hyperx::RowVector<double> e = r.cast<double>() - w_.transpose() * features(b, s);
    return (rew_coeff_ * e.array().square()).matrix().cast<float>();
  }

 private:
  Belief belief_of(const Mat& hidden) const {
    const Index e = embed_.rows();
    const hyperx::RowVector<float> n = hidden.row(e);
    const Mat avg = hidden.topRows(e).array().rowwise() / n.array().max(1.0f);
    const hyperx::RowVector<float> logvar = -(n.array() + 1.0f).log();
    return {project_ * avg, logvar.replicate(project_.rows(), 1)};
  }
  static hyperx::Matrix<double> features(const Belief& b, const In& s) {
    hyperx::Matrix<double> x(b.mean.rows() + s.rows() + 1, s.cols());
    x << b.mean.cast<double>(), s.cast<double>(), hyperx::RowVector<double>::Ones(s.cols());
    return x;
  }

  double rew_coeff_;
  Mat embed_, project_, running_;
  hyperx::Matrix<double> xx_;
  hyperx::Vector<double> xy_, w_;
  double yy_ = 0;
  long long seen_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  double frames = 3000;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--frames" && i + 1 < argc) {
      const char* value = argv[++i];
      char* end = nullptr;
      frames = std::strtod(value, &end);
      if (end == value || *end != '\0' || !std::isfinite(frames) || frames < 1) {
        std::fprintf(stderr, "--frames: expected a positive number, got '%s'\n", value);
        return 2;
      }
    } else {
      std::fprintf(stderr, "unknown or incomplete argument '%s'; usage: %s [--frames N]\n",
                   arg.c_str(), argv[0]);
      return 2;
    }
  }

  using Agent = hyperx::Agent<MeanEncoder, hyperx::bonus::HyperX<float>, hyperx::optim::Adam<float>,
                              hyperx::env::TreasureMountain>;
  auto config = hyperx::presets::treasure_mountain();
  config.run.num_frames = frames;  // the preset's 8e7 frames, cut to a demonstration
  config.run.num_processes = 4;
  config.run.policy_num_steps = 50;
  try {
    Agent agent(config, /*seed=*/73);
    long updates = 0;
    while (!agent.done()) {
      const hyperx::train::IterationStats st = agent.iterate();
      updates += st.updated ? 1 : 0;  // false while precollecting and fitting the bonus
      std::printf("frames %6.0f  reward %7.3f  bonus %7.3f  reward-model mse %8.3f\n", st.frames,
                  st.reward_raw, st.bonus, st.vae.reward);
    }
    const hyperx::train::EvalReport report = agent.evaluate(/*tasks=*/16, /*seed=*/1);
    const hyperx::train::Summary ret = report.meta_return();
    std::printf("updates: %ld\nevaluation return: %.2f +- %.2f (%ld tasks)\n", updates, ret.mean,
                ret.ci95, long(ret.count));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
