// The configuration by name: one table of every field's flat name (the reference's argument
// name), its place in AgentConfig and its documentation. `--set key=value`, `--config file`,
// config.json and `--list` all go through it, so a field added here is settable, printed and
// documented everywhere at once.
#pragma once

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "hyperx/train/config.hpp"

namespace hyperx::train {

/// Calls v(name, field, doc) for every field of `c` (const or not), in a fixed order.
template <class Config, class Visitor>
void visit_fields(Config& c, Visitor&& v) {
  auto& r = c.run;
  auto& p = c.policy;
  auto& o = c.ppo;
  auto& e = c.vae;
  auto& b = c.bonus;
  // -- the loop
  v("num_frames", r.num_frames, "frames of meta-training (steps summed over all processes)");
  v("num_processes", r.num_processes, "environments stepped in lock-step");
  v("policy_num_steps", r.policy_num_steps, "steps per environment between updates");
  v("max_rollouts_per_task", r.max_rollouts_per_task, "MDP episodes per task (meta-episode)");
  v("precollect_len", r.precollect_len, "frames collected before the first update");
  v("num_vae_updates", r.num_vae_updates, "VAE updates per iteration");
  v("eval_interval", r.eval_interval, "iterations between evaluations");
  v("save_interval", r.save_interval, "iterations between checkpoints");
  v("eval_tasks", r.eval_tasks, "fresh tasks per evaluation");
  // -- the policy
  v("pass_state_to_policy", p.pass_state_to_policy, "policy sees the state");
  v("pass_latent_to_policy", p.pass_latent_to_policy, "policy sees the belief (mean, logvar)");
  v("pass_task_to_policy", p.pass_task_to_policy, "policy sees the true task (oracle)");
  v("norm_state_for_policy", p.norm_state_for_policy, "normalise the state input");
  v("norm_latent_for_policy", p.norm_latent_for_policy, "normalise the belief input");
  v("norm_task_for_policy", p.norm_task_for_policy, "normalise the task input");
  v("policy_state_embedding_dim", p.policy_state_embedding_dim, "tanh embedding of the state");
  v("policy_latent_embedding_dim", p.policy_latent_embedding_dim, "tanh embedding of the belief");
  v("policy_task_embedding_dim", p.policy_task_embedding_dim, "tanh embedding of the task");
  v("policy_layers", p.policy_layers, "hidden widths of actor and critic (tanh)");
  v("policy_init_std", p.policy_init_std, "initial std of the Gaussian policy");
  v("norm_actions_pre_sampling", p.norm_actions_pre_sampling, "tanh on the Gaussian mean");
  v("norm_actions_post_sampling", p.norm_actions_post_sampling, "tanh on the sampled action");
  v("policy_gamma", p.policy_gamma, "discount (also of the bonuses' own returns)");
  v("policy_tau", p.policy_tau, "GAE lambda");
  v("use_proper_time_limits", p.use_proper_time_limits, "bootstrap through time-limit ends");
  v("norm_rew_for_policy", p.norm_rew_for_policy, "normalise rewards by the return's std");
  v("norm_rew_clip_param", p.norm_rew_clip_param, "clip of the normalised reward");
  // -- PPO
  v("lr_policy", o.lr, "Adam learning rate of the policy");
  v("policy_eps", o.eps, "Adam epsilon of the policy");
  v("ppo_clip_param", o.clip_param, "PPO ratio and value clip");
  v("policy_value_loss_coef", o.value_loss_coef, "value loss coefficient");
  v("policy_entropy_coef", o.entropy_coef, "entropy bonus coefficient");
  v("policy_max_grad_norm", o.max_grad_norm, "gradient norm clip");
  v("ppo_num_epochs", o.num_epochs, "PPO epochs per update");
  v("ppo_num_minibatch", o.num_minibatch, "minibatches per epoch");
  v("policy_anneal_lr", o.anneal_lr, "decay the policy learning rate linearly to 0");
  // -- the belief model (VariBAD)
  v("action_embedding_size", e.action_embedding_size, "encoder action embedding (0: no action)");
  v("state_embedding_size", e.state_embedding_size, "encoder/decoder state embedding");
  v("reward_embedding_size", e.reward_embedding_size, "encoder reward embedding");
  v("encoder_layers_before_gru", e.encoder_layers_before_gru, "ReLU layers before the GRU");
  v("encoder_gru_hidden_size", e.encoder_gru_hidden_size, "GRU hidden size");
  v("encoder_layers_after_gru", e.encoder_layers_after_gru, "ReLU layers after the GRU");
  v("latent_dim", e.latent_dim, "size of the latent task variable m");
  v("tbptt_stepsize", e.tbptt_stepsize, "truncated BPTT window of the VAE (none: full)");
  v("add_nonlinearity_to_latent", e.add_nonlinearity_to_latent,
    "ReLU on the latent heads (rl2 only)");
  v("decode_reward", e.decode_reward, "reward decoder p(r | s, a, s', m)");
  v("decode_state", e.decode_state, "state decoder p(s' | s, a, m)");
  v("decode_task", e.decode_task, "task decoder p(task | m)");
  v("reward_decoder_layers", e.reward_decoder_layers, "reward decoder widths");
  v("state_decoder_layers", e.state_decoder_layers, "state decoder widths");
  v("task_decoder_layers", e.task_decoder_layers, "task decoder widths");
  v("input_prev_state", e.input_prev_state, "reward decoder sees s besides s'");
  v("input_action", e.input_action, "reward decoder sees a");
  v("task_pred_type", e.task_pred_type, "task decoder target: task_id or task_description");
  v("rew_loss_coeff", e.rew_loss_coeff, "reward loss coefficient (also in the error bonus)");
  v("state_loss_coeff", e.state_loss_coeff, "state loss coefficient (also in the error bonus)");
  v("task_loss_coeff", e.task_loss_coeff, "task loss coefficient");
  v("kl_weight", e.kl_weight, "weight of the KL terms");
  v("normalise_rew_targets", e.normalise_rew_targets, "divide reward targets by max |r| seen");
  v("vae_avg_elbo_terms", e.vae_avg_elbo_terms, "average (else sum) over ELBO terms");
  v("vae_avg_reconstruction_terms", e.vae_avg_reconstruction_terms,
    "average (else sum) over decoded transitions");
  v("vae_subsample_elbos", e.vae_subsample_elbos, "ELBO terms drawn per trajectory (none: all)");
  v("vae_subsample_decodes", e.vae_subsample_decodes, "decodes drawn per ELBO term (none: all)");
  v("kl_over_trajectories", e.kl_over_trajectories, "sum (reference) or mean of the KL terms");
  v("task_loss_over_trajectories", e.task_loss_over_trajectories, "sum or mean of task terms");
  v("lr_vae", e.lr_vae, "learning rate of the belief model (VAE, or the RL2 core)");
  v("vae_batch_num_trajs", e.vae_batch_num_trajs, "trajectories per VAE update");
  v("size_vae_buffer", e.size_vae_buffer, "meta-episodes kept for the VAE");
  // -- the exploration bonuses (HyperX)
  v("layers_rpf_prior", b.layers_rpf_prior, "RND prior network widths");
  v("layers_rpf_predictor", b.layers_rpf_predictor, "RND predictor widths");
  v("rpf_output_dim", b.rpf_output_dim, "RND output size");
  v("rpf_init_weight_scale", b.rpf_init_weight_scale, "scale of the prior's parameters");
  v("rpf_embedding_dim", b.rpf_embedding_dim, "width of the prior's per-input embeddings");
  v("rpf_norm_inputs", b.rpf_norm_inputs, "divide RND inputs by their running std");
  v("rpf_use_orthogonal_init", b.rpf_use_orthogonal_init, "orthogonal RND initialisation");
  v("rpf_ensemble_size", b.rpf_ensemble_size, "B prior/predictor pairs (eq. 7-8)");
  v("rpf_beta", b.rpf_beta, "weight of the ensemble variance (eq. 8)");
  v("rpf_aleatoric_noise", b.rpf_aleatoric_noise, "sigma_A^2 (eq. 8)");
  v("lr_rpf", b.lr_rpf, "Adam learning rate of the RND predictor");
  v("rpf_batch_size", b.rpf_batch_size, "hyper-states per predictor update");
  v("rpf_update_frequency", b.rpf_update_frequency, "iterations between predictor updates");
  v("size_rpf_buffer", b.size_rpf_buffer, "hyper-states kept (without re-encoding)");
  v("state_expl_idx", b.state_expl_idx,
    "observation entries the novelty bonuses see (none: all; cheetah [0] = x, ant [0, 1] = x, y)");
  v("intrinsic_rew_clip_rewards", b.intrinsic_rew_clip_rewards, "clip of each normalised bonus");
  v("weight_exploration_bonus_hyperstate", b.weight_exploration_bonus_hyperstate,
    "weight of the hyper-state novelty bonus");
  v("weight_exploration_bonus_state", b.weight_exploration_bonus_state,
    "weight of the state novelty bonus");
  v("weight_exploration_bonus_belief", b.weight_exploration_bonus_belief,
    "weight of the belief novelty bonus");
  v("weight_exploration_bonus_vae_error", b.weight_exploration_bonus_vae_error,
    "weight of the VAE-error bonus");
  v("anneal_exploration_bonus_weights", b.anneal_exploration_bonus_weights,
    "anneal the bonuses to 0 over num_frames");
}

/// The valid range of a numeric field (of each entry of a list field): a size that fits a
/// machine's memory, a count that finishes, a rate that is a rate. Fields not listed here are
/// not numbers (flags, choices).
struct FieldRange {
  const char* name;
  double lo, hi;
};

// The bounds are an order of magnitude or more beyond every preset and every configuration of
// the reference; a value outside is a typo or an exponent too many.
inline constexpr FieldRange field_ranges[] = {
    {"num_frames", 1, 1e12},
    {"num_processes", 1, 4096},
    {"policy_num_steps", 1, 1e5},
    {"max_rollouts_per_task", 1, 1000},
    {"precollect_len", 0, 1e8},
    {"num_vae_updates", 0, 1000},
    {"eval_interval", 1, 1e9},
    {"save_interval", 1, 1e9},
    {"eval_tasks", 1, 1e5},
    {"policy_state_embedding_dim", 1, 8192},
    {"policy_latent_embedding_dim", 1, 8192},
    {"policy_task_embedding_dim", 1, 8192},
    {"policy_layers", 1, 8192},
    {"policy_init_std", 1e-12, 1e3},
    {"policy_gamma", 0, 1},
    {"policy_tau", 0, 1},
    {"norm_rew_clip_param", 1e-12, 1e12},
    {"lr_policy", 1e-12, 1e3},
    {"policy_eps", 1e-30, 1},
    {"ppo_clip_param", 1e-12, 100},
    {"policy_value_loss_coef", 0, 1e6},
    {"policy_entropy_coef", 0, 1e6},
    {"policy_max_grad_norm", 1e-12, 1e12},
    {"ppo_num_epochs", 1, 1000},
    {"ppo_num_minibatch", 1, 1e6},
    {"action_embedding_size", 0, 8192},
    {"state_embedding_size", 0, 8192},
    {"reward_embedding_size", 0, 8192},
    {"encoder_layers_before_gru", 1, 8192},
    {"encoder_gru_hidden_size", 1, 8192},
    {"encoder_layers_after_gru", 1, 8192},
    {"latent_dim", 1, 4096},
    {"tbptt_stepsize", 1, 1e6},
    {"reward_decoder_layers", 1, 8192},
    {"state_decoder_layers", 1, 8192},
    {"task_decoder_layers", 1, 8192},
    {"rew_loss_coeff", 0, 1e12},
    {"state_loss_coeff", 0, 1e12},
    {"task_loss_coeff", 0, 1e12},
    {"kl_weight", 0, 1e12},
    {"vae_subsample_elbos", 1, 1e6},
    {"vae_subsample_decodes", 1, 1e6},
    {"lr_vae", 1e-12, 1e3},
    {"vae_batch_num_trajs", 1, 1e4},
    {"size_vae_buffer", 1, 1e6},
    {"layers_rpf_prior", 1, 8192},
    {"layers_rpf_predictor", 1, 8192},
    {"rpf_output_dim", 1, 8192},
    {"rpf_init_weight_scale", 0, 1e6},
    {"rpf_embedding_dim", 1, 8192},
    {"rpf_ensemble_size", 1, 100},
    {"rpf_beta", 0, 1e6},
    {"rpf_aleatoric_noise", 0, 1e6},
    {"lr_rpf", 1e-12, 1e3},
    {"rpf_batch_size", 1, 1e7},
    {"rpf_update_frequency", 1, 1e6},
    {"size_rpf_buffer", 1, 1e8},
    {"state_expl_idx", 0, 1e6},
    {"intrinsic_rew_clip_rewards", 1e-12, 1e12},
    {"weight_exploration_bonus_hyperstate", 0, 1e6},
    {"weight_exploration_bonus_state", 0, 1e6},
    {"weight_exploration_bonus_belief", 0, 1e6},
    {"weight_exploration_bonus_vae_error", 0, 1e6},
};

/// The range of field `name`, or null for a field that is not a number.
inline const FieldRange* range_of(std::string_view name) {
  for (const FieldRange& r : field_ranges)
    if (name == r.name) return &r;
  return nullptr;
}

namespace field_range_detail {

inline void check(const FieldRange& r, double v, const char* what = "") {
  hyperx::detail::require(std::isfinite(v) && v >= r.lo && v <= r.hi, r.name,
                          ": expected a value in [", r.lo, ", ", r.hi, "]", what, ", got ", v);
}
inline void check(const FieldRange& r, Index v) { check(r, double(v)); }
inline void check(const FieldRange& r, const std::vector<Index>& v) {
  for (const Index x : v) check(r, double(x), " for every entry");
}
template <class T>
void check(const FieldRange& r, const std::optional<T>& v) {
  if (v) check(r, *v);
}
template <class T>
void check(const FieldRange&, const T&) {}  // flags and choices

}  // namespace field_range_detail

/// Throws hyperx::Error naming the first numeric field outside its range (field_ranges), with
/// its value and the range: before anything is sized from the configuration.
template <class Config>
void check_ranges(const Config& c) {
  visit_fields(c, [](const char* name, const auto& field, const char*) {
    if (const FieldRange* r = range_of(name)) field_range_detail::check(*r, field);
  });
}

namespace field_text {

inline std::string trim(std::string_view s) {
  const auto a = s.find_first_not_of(" \t\r\n");
  if (a == std::string_view::npos) return {};
  const auto z = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(a, z - a + 1));
}

inline bool is_none(const std::string& s) { return s == "none" || s == "None" || s == "null"; }

inline void parse(const std::string& key, const std::string& text, bool& out) {
  if (text == "true" || text == "True" || text == "1") {
    out = true;
  } else if (text == "false" || text == "False" || text == "0") {
    out = false;
  } else {
    throw Error(key + ": expected true or false, got '" + text + "'");
  }
}

inline void parse(const std::string& key, const std::string& text, double& out) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  hyperx::detail::require(used == text.size() && !text.empty() && std::isfinite(v), key,
                          ": expected a finite number, got '", text, "'");
  out = v;
}

inline void parse(const std::string& key, const std::string& text, Index& out) {
  double v = 0;
  parse(key, text, v);  // accepts 1e6 as well as 1000000
  hyperx::detail::require(v == std::floor(v) && std::abs(v) < 9e15, key,
                          ": expected an integer, got '", text, "'");
  out = Index(v);
}

inline void parse(const std::string& key, const std::string& text, std::vector<Index>& out) {
  std::string s = trim(text);
  if (!s.empty() && s.front() == '[') {
    hyperx::detail::require(s.back() == ']', key, ": expected a list such as [64, 32], got '", text,
                            "'");
    s = s.substr(1, s.size() - 2);
  }
  std::vector<Index> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    item = trim(item);
    if (item.empty()) continue;
    Index x = 0;
    parse(key, item, x);
    v.push_back(x);
  }
  out = v;
}

template <class T>
void parse(const std::string& key, const std::string& text, std::optional<T>& out) {
  if (is_none(text)) {
    out.reset();
    return;
  }
  T v{};
  parse(key, text, v);
  out = v;
}

inline void parse(const std::string& key, const std::string& text, vae::TaskPrediction& out) {
  if (text == "task_id") {
    out = vae::TaskPrediction::Id;
  } else if (text == "task_description") {
    out = vae::TaskPrediction::Description;
  } else {
    throw Error(key + ": expected task_id or task_description, got '" + text + "'");
  }
}

inline void parse(const std::string& key, const std::string& text, vae::Reduction& out) {
  if (text == "sum") {
    out = vae::Reduction::Sum;
  } else if (text == "mean") {
    out = vae::Reduction::Mean;
  } else {
    throw Error(key + ": expected sum or mean, got '" + text + "'");
  }
}

inline std::string format(bool v) { return v ? "true" : "false"; }
inline std::string format(Index v) { return std::to_string(v); }
inline std::string format(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest exact round trip
  std::string s(buf, r.ptr);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}
inline std::string format(const std::vector<Index>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}
template <class T>
std::string format(const std::optional<T>& v) {
  return v ? format(*v) : "null";
}
inline std::string format(vae::TaskPrediction v) {
  return v == vae::TaskPrediction::Id ? "\"task_id\"" : "\"task_description\"";
}
inline std::string format(vae::Reduction v) {
  return v == vae::Reduction::Sum ? "\"sum\"" : "\"mean\"";
}

/// A range's bound for people: 4096, 1e+12, 1e-12.
inline std::string format_bound(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// Edit distance, for "did you mean" suggestions.
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> d(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t prev = d[0];
    d[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

}  // namespace field_text

/// One field's name, current value (as JSON), documentation and valid range ("" if it is not
/// a number).
struct FieldInfo {
  std::string name, value, doc, range;
};

/// Every field of `c`, in the table's order.
inline std::vector<FieldInfo> describe(const AgentConfig& c) {
  std::vector<FieldInfo> out;
  visit_fields(c, [&](const char* name, const auto& field, const char* doc) {
    std::string range;
    if (const FieldRange* r = range_of(name))
      range = "[" + field_text::format_bound(r->lo) + ", " + field_text::format_bound(r->hi) + "]";
    out.push_back({name, field_text::format(field), doc, range});
  });
  return out;
}

/// Sets the field `key` from its text (JSON-like: true, 1e6, [64, 32], null/None, task_id).
/// Unknown keys and malformed values throw hyperx::Error naming the key (with a suggestion).
inline void set_field(AgentConfig& c, const std::string& key, const std::string& value) {
  bool found = false;
  const std::string text = field_text::trim(value);
  visit_fields(c, [&](const char* name, auto& field, const char*) {
    if (found || key != name) return;
    found = true;
    std::string t = text;
    if (t.size() >= 2 && t.front() == '"' && t.back() == '"') t = t.substr(1, t.size() - 2);
    field_text::parse(key, t, field);
    if (const FieldRange* r = range_of(name)) field_range_detail::check(*r, field);
  });
  if (found) return;
  std::string best;
  std::size_t best_d = 1000;
  visit_fields(c, [&](const char* name, const auto&, const char*) {
    const std::size_t d = field_text::edit_distance(key, name);
    if (d < best_d) best_d = d, best = name;
  });
  throw Error("unknown configuration key '" + key + "'" +
              (best_d <= 4 ? " (did you mean '" + best + "'?)" : "") +
              "; hyperx-train --list shows them all");
}

/// Applies "key=value".
inline void set_field(AgentConfig& c, const std::string& assignment) {
  const auto eq = assignment.find('=');
  hyperx::detail::require(eq != std::string::npos && eq > 0, "expected key=value, got '",
                          assignment, "'");
  set_field(c, field_text::trim(assignment.substr(0, eq)), assignment.substr(eq + 1));
}

/// The configuration as one JSON object of flat fields (what config.json holds).
inline std::string to_json(const AgentConfig& c, std::string_view indent = "  ") {
  std::string s = "{\n";
  s += std::string(indent) + "\"env_name\": \"" + c.env_name + "\"";
  for (const FieldInfo& f : describe(c))
    s += ",\n" + std::string(indent) + "\"" + f.name + "\": " + f.value;
  return s + "\n}";
}

/// The inverse of to_json: the configuration a flat JSON object of fields describes (what a
/// checkpoint records of its agent, and the "config" object of a run's config.json). Every key
/// goes through set_field, so an unknown key, a malformed value or one out of its range throws
/// hyperx::Error naming it; fields the object does not mention keep AgentConfig's defaults.
inline AgentConfig from_json(std::string_view json) {
  AgentConfig c;
  std::size_t i = 0;
  const auto fail = [&](const char* expected) {
    throw Error(detail::concat("from_json: expected ", expected, " at offset ", i, " of '",
                               json.substr(0, 60), json.size() > 60 ? "...'" : "'"));
  };
  const auto skip_space = [&] {
    while (i < json.size() && std::isspace(static_cast<unsigned char>(json[i]))) ++i;
  };
  skip_space();
  if (i == json.size() || json[i] != '{') fail("'{'");
  ++i;
  skip_space();
  // An empty object, or pairs separated by ',' up to the closing '}'.
  for (bool first = true; !(first && i < json.size() && json[i] == '}'); first = false) {
    skip_space();
    if (i == json.size() || json[i] != '"') fail("a quoted key");
    const std::size_t key_end = json.find('"', i + 1);
    if (key_end == std::string_view::npos) fail("the end of the key");
    const std::string key(json.substr(i + 1, key_end - i - 1));
    i = key_end + 1;
    skip_space();
    if (i == json.size() || json[i] != ':') fail("':' after the key");
    ++i;
    // The value runs to the next ',' or '}' outside brackets and quotes (flat fields only).
    const std::size_t begin = i;
    int depth = 0;
    bool quoted = false;
    for (; i < json.size(); ++i) {
      const char ch = json[i];
      if (ch == '"') quoted = !quoted;
      if (quoted) continue;
      if (ch == '[') ++depth;
      if (ch == ']') --depth;
      if (depth == 0 && (ch == ',' || ch == '}')) break;
      if (ch == '{') fail("a flat value (no nested objects)");
    }
    if (i == json.size()) fail("',' or '}' after the value");
    const std::string value = field_text::trim(json.substr(begin, i - begin));
    if (key == "env_name") {
      if (value.size() < 2 || value.front() != '"' || value.back() != '"')
        fail("a quoted env_name");
      c.env_name = value.substr(1, value.size() - 2);
    } else {
      set_field(c, key, value);
    }
    if (json[i] == '}') break;
    ++i;  // the ','
  }
  ++i;
  skip_space();
  if (i != json.size()) fail("the end of the text after '}'");
  return c;
}

}  // namespace hyperx::train
