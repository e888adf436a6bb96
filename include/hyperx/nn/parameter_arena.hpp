// One contiguous block of parameters (and one of their gradients) per model.
#pragma once

#include <string>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::nn {

/// Where one parameter tensor lives in its arena: an offset and a rows x cols shape.
struct Param {
  Index offset = 0;
  Index rows = 0;
  Index cols = 0;
  [[nodiscard]] Index size() const { return rows * cols; }
};

/// Where a backward pass accumulates parameter gradients: a buffer laid out like the arena's
/// gradients from offset `begin` on. The arena's own gradients are the target {grads, 0}. A
/// parallel loop gives each of its shards a zeroed buffer covering one model's range and adds
/// the buffers into the arena in shard order afterwards, so that the sum does not depend on
/// how many threads computed the shards.
template <class Scalar>
struct GradientTarget {
  Scalar* data = nullptr;
  Index begin = 0;
  [[nodiscard]] MatrixMap<Scalar> operator()(const Param& p) const {
    return MatrixMap<Scalar>(data + (p.offset - begin), p.rows, p.cols);
  }
};

/// The parameters of one model as one flat values vector and one flat gradients vector.
///
/// Layers register their tensors with `add` and keep the returned `Param`; they read and
/// write them through `value(p)` and `grad(p)`, which are `Eigen::Map` views into the flat
/// vectors. The optimizer, gradient clipping and checkpoints then work on `values()` and
/// `grads()` as single vectors. Views are made on demand, so registering more tensors (which
/// may move the storage) never leaves a layer with a dangling view; the arena itself must
/// outlive its layers and not move while they use it.
///
/// Named groups (`GroupScope`) mark contiguous ranges, such as one layer or one sub-model,
/// for logging (gradient norms per group) and checkpoints. Names nest with dots:
/// "encoder.gru.weight_ih".
template <class Scalar>
class ParameterArena {
 public:
  struct Entry {
    std::string name;
    Param param;
  };
  struct Group {
    std::string name;
    Index offset = 0;
    Index size = 0;
  };

  /// Registers a rows x cols tensor (zero-initialised) under the current group path.
  Param add(const std::string& name, Index rows, Index cols) {
    detail::require(!name.empty(), "ParameterArena::add: the name must not be empty");
    detail::require(rows > 0 && cols > 0, "ParameterArena::add(\"", name,
                    "\"): expected a positive shape, got ", rows, "x", cols);
    const Param p{values_.size(), rows, cols};
    const Index n = p.offset + p.size();
    values_.conservativeResize(n);
    grads_.conservativeResize(n);
    values_.tail(p.size()).setZero();
    grads_.tail(p.size()).setZero();
    entries_.push_back({qualified(name), p});
    return p;
  }

  [[nodiscard]] MatrixMap<Scalar> value(const Param& p) {
    return MatrixMap<Scalar>(values_.data() + p.offset, p.rows, p.cols);
  }
  [[nodiscard]] ConstMatrixMap<Scalar> value(const Param& p) const {
    return ConstMatrixMap<Scalar>(values_.data() + p.offset, p.rows, p.cols);
  }
  [[nodiscard]] MatrixMap<Scalar> grad(const Param& p) {
    return MatrixMap<Scalar>(grads_.data() + p.offset, p.rows, p.cols);
  }
  [[nodiscard]] ConstMatrixMap<Scalar> grad(const Param& p) const {
    return ConstMatrixMap<Scalar>(grads_.data() + p.offset, p.rows, p.cols);
  }

  /// The arena's own gradients as the target of a backward pass.
  [[nodiscard]] GradientTarget<Scalar> gradient_target() { return {grads_.data(), 0}; }

  /// All parameter values, one flat vector.
  [[nodiscard]] Vector<Scalar>& values() { return values_; }
  [[nodiscard]] const Vector<Scalar>& values() const { return values_; }
  /// All gradients, laid out like `values()`.
  [[nodiscard]] Vector<Scalar>& grads() { return grads_; }
  [[nodiscard]] const Vector<Scalar>& grads() const { return grads_; }

  [[nodiscard]] Index size() const { return values_.size(); }
  void zero_grad() { grads_.setZero(); }

  /// Saves or restores the parameter values, one entry per registered tensor under its
  /// qualified name, so a checkpoint of another architecture fails at the first tensor that
  /// differs (see core/archive.hpp). Gradients are not saved: they are zeroed before every use.
  template <class Archive>
  void serialize(Archive& ar) {
    for (const Entry& e : entries_) {
      Matrix<Scalar> m = value(e.param);
      ar(e.name, m);
      if constexpr (!Archive::saving) {
        detail::require(m.allFinite(), "checkpoint entry '", e.name,
                        "': the parameters are not all finite");
        value(e.param) = m;
      }
    }
  }

  /// Every registered tensor with its qualified name, in registration order.
  [[nodiscard]] const std::vector<Entry>& entries() const { return entries_; }
  /// Every closed group, in the order they were closed (inner groups first).
  [[nodiscard]] const std::vector<Group>& groups() const { return groups_; }

  /// The group called `name` (its full dotted path); throws if there is none.
  [[nodiscard]] const Group& group(const std::string& name) const {
    for (const auto& g : groups_)
      if (g.name == name) return g;
    throw Error(detail::concat("ParameterArena::group: no group named \"", name, "\""));
  }

  /// Opens a named group for as long as it lives; every tensor added meanwhile belongs to it.
  class GroupScope {
   public:
    GroupScope(ParameterArena& arena, const std::string& name) : arena_(arena) {
      detail::require(!name.empty() && name.find('.') == std::string::npos,
                      "ParameterArena::GroupScope: expected a non-empty name without dots, got \"",
                      name, "\"");
      arena_.open_.push_back({arena_.qualified(name), arena_.values_.size(), 0});
    }
    ~GroupScope() {
      Group g = arena_.open_.back();
      arena_.open_.pop_back();
      g.size = arena_.values_.size() - g.offset;
      arena_.groups_.push_back(g);
    }
    GroupScope(const GroupScope&) = delete;
    GroupScope& operator=(const GroupScope&) = delete;

   private:
    ParameterArena& arena_;
  };

 private:
  [[nodiscard]] std::string qualified(const std::string& name) const {
    return open_.empty() ? name : open_.back().name + "." + name;
  }

  Vector<Scalar> values_;
  Vector<Scalar> grads_;
  std::vector<Entry> entries_;
  std::vector<Group> groups_;
  std::vector<Group> open_;
};

}  // namespace hyperx::nn
