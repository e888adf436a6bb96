// A MuJoCo simulation as the gym MujocoEnv base class has it: one compiled model shared
// read-only by every copy of an environment, one mjData per copy, the action written to the
// controls and frame_skip physics steps per environment step. Needs MuJoCo (Debian:
// libmujoco-dev 2.2.2, C API); link mujoco::mujoco.
#pragma once

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "hyperx/core/archive.hpp"
#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::env::mujoco {

/// A compiled MJCF model. Loaded from a string through MuJoCo's virtual file system (no file
/// on disk); copies share the one mjModel, which nothing writes after loading.
class Model {
 public:
  /// Compiles `xml`; throws hyperx::Error with MuJoCo's message if it does not compile.
  Model(const char* xml, const std::string& name) {
    const std::string file = name + ".xml";
    const auto vfs = std::make_unique<mjVFS>();  // ~2 MB of name slots: not on the stack
    mj_defaultVFS(vfs.get());
    const int size = int(std::strlen(xml));
    detail::require(mj_makeEmptyFileVFS(vfs.get(), file.c_str(), size) == 0,
                    "mujoco::Model: cannot create ", file, " in MuJoCo's virtual file system");
    const int slot = mj_findFileVFS(vfs.get(), file.c_str());
    std::memcpy(vfs->filedata[slot], xml, std::size_t(size));
    char error[1000] = "";
    mjModel* m = mj_loadXML(file.c_str(), vfs.get(), error, sizeof error);
    mj_deleteVFS(vfs.get());
    detail::require(m != nullptr, "mujoco::Model: the model ", name, " does not compile: ", error);
    model_.reset(m, mj_deleteModel);
  }

  [[nodiscard]] const mjModel& get() const { return *model_; }

  /// The id of the body `name`; throws if the model has none.
  [[nodiscard]] int body(const char* name) const {
    const int id = mj_name2id(model_.get(), mjOBJ_BODY, name);
    detail::require(id >= 0, "mujoco::Model: no body named '", name, "'");
    return id;
  }

 private:
  std::shared_ptr<mjModel> model_;
};

/// One simulation state (mjData) of a shared Model. Copyable: a copy continues exactly as the
/// original would.
class Simulation {
 public:
  using ConstVectorView = Eigen::Map<const Vector<double>>;

  explicit Simulation(Model model) : model_(std::move(model)), data_(make(m())) {
    mj_forward(&m(), data_.get());
  }
  Simulation(const Simulation& o) : model_(o.model_), data_(make(m())) {
    mj_copyData(data_.get(), &m(), o.data_.get());
  }
  Simulation& operator=(const Simulation& o) {
    if (this != &o) {
      model_ = o.model_;
      data_ = make(m());
      mj_copyData(data_.get(), &m(), o.data_.get());
    }
    return *this;
  }
  Simulation(Simulation&&) noexcept = default;
  Simulation& operator=(Simulation&&) noexcept = default;

  [[nodiscard]] const Model& model() const { return model_; }
  [[nodiscard]] const mjModel& m() const { return model_.get(); }
  [[nodiscard]] const mjData& d() const { return *data_; }
  [[nodiscard]] Index nq() const { return m().nq; }
  [[nodiscard]] Index nv() const { return m().nv; }
  [[nodiscard]] Index nu() const { return m().nu; }
  /// The model's timestep times frame_skip: the duration of one environment step.
  [[nodiscard]] double dt(int frame_skip) const { return m().opt.timestep * frame_skip; }

  // Views of the simulator's arrays (valid until the next step or reset; copy to keep).
  [[nodiscard]] ConstVectorView qpos() const { return map(data_->qpos, m().nq); }
  [[nodiscard]] ConstVectorView qvel() const { return map(data_->qvel, m().nv); }
  [[nodiscard]] ConstVectorView qpos0() const { return map(m().qpos0, m().nq); }
  /// The frame origin of body `id` (data.xpos, gym's get_body_com) as the last physics step
  /// left it: the kinematics are not recomputed after the step, as in the reference.
  [[nodiscard]] ConstVectorView body_position(int id) const { return map(data_->xpos + 3 * id, 3); }
  /// data.cfrc_ext, nbody x 6 (rotational part first), row-major into one vector.
  [[nodiscard]] ConstVectorView external_forces() const {
    return map(data_->cfrc_ext, 6 * m().nbody);
  }

  /// gym's sim.reset() then set_state(qpos, qvel): fresh data, the state written, the
  /// kinematics computed (mj_forward).
  void set_state(const Vector<double>& qpos, const Vector<double>& qvel) {
    detail::require(qpos.size() == m().nq && qvel.size() == m().nv,
                    "mujoco::Simulation::set_state: expected qpos of ", m().nq, " and qvel of ",
                    m().nv, " values, got ", qpos.size(), " and ", qvel.size());
    detail::require(qpos.allFinite() && qvel.allFinite(),
                    "mujoco::Simulation::set_state: the state is not finite");
    mj_resetData(&m(), data_.get());
    std::copy(qpos.data(), qpos.data() + qpos.size(), data_->qpos);
    std::copy(qvel.data(), qvel.data() + qvel.size(), data_->qvel);
    mj_forward(&m(), data_.get());
  }

  /// qpos0 + U(-scale, scale) on every position, scale * N(0, 1) on every velocity (gym's
  /// HalfCheetah and Ant reset_model; the free joint's quaternion is not renormalised).
  /// The state is written in place (mj_resetData leaves qpos = qpos0, qvel = 0), the same
  /// numbers set_state(qpos0 + noise, noise) would write.
  void reset_with_noise(Rng& rng, double scale) {
    mj_resetData(&m(), data_.get());
    for (int i = 0; i < m().nq; ++i) data_->qpos[i] = m().qpos0[i] + rng.uniform(-scale, scale);
    for (int i = 0; i < m().nv; ++i) data_->qvel[i] = scale * rng.normal();
    mj_forward(&m(), data_.get());
  }

  /// gym's do_simulation: ctrl = action (MuJoCo clamps it to ctrlrange inside the step,
  /// without writing it back), then frame_skip physics steps. MuJoCo answers a diverged state
  /// (a position, velocity or acceleration not finite or beyond 1e10) by resetting the data
  /// and counting a warning; that is reported here as an error naming `where`, never passed on.
  /// `who` and `step` (of the episode) name the step in an error.
  void step(const Vector<double>& action, int frame_skip, const std::string& who, Index step) {
    const auto where = [&] { return who + "::step " + std::to_string(step) + " of the episode"; };
    if (action.size() != m().nu)  // the message is built only for the error
      throw Error(detail::concat(where(), ": expected an action of ", m().nu, " values, got ",
                                 action.size()));
    std::copy(action.data(), action.data() + action.size(), data_->ctrl);
    const int before = diverged_count();
    for (int k = 0; k < frame_skip; ++k) mj_step(&m(), data_.get());
    if (diverged_count() != before || !map(data_->qpos, m().nq).allFinite() ||
        !map(data_->qvel, m().nv).allFinite())
      throw Error(where() + ": the simulation diverged (" + divergence() +
                  "); MuJoCo reset its state, so the episode cannot continue");
  }

  /// cfrc_ext and the other post-constraint quantities. MuJoCo >= 2.0 computes them only when
  /// a sensor needs them, so without this call they stay zero (gym issues #1541, #1711).
  void compute_contact_forces() { mj_rnePostConstraint(&m(), data_.get()); }

  /// Saves or restores what the next step depends on: the state, the controls, the solver's
  /// warm start and the time (see core/archive.hpp). Derived quantities are recomputed.
  template <class Archive>
  void serialize(Archive& ar) {
    Vector<double> qp = qpos(), qv = qvel(), ctrl = map(data_->ctrl, m().nu),
                   warm = map(data_->qacc_warmstart, m().nv);
    double time = data_->time;
    ar("qpos", qp);
    ar("qvel", qv);
    ar("ctrl", ctrl);
    ar("qacc_warmstart", warm);
    ar("time", time);
    if constexpr (!Archive::saving) {
      detail::require(qp.size() == m().nq && qv.size() == m().nv && ctrl.size() == m().nu &&
                          warm.size() == m().nv,
                      "mujoco::Simulation: the checkpoint's state does not fit the model");
      set_state(qp, qv);
      // mj_forward normalises free-joint quaternions in qpos, which can move the last bit of an
      // already normalised one: the saved qpos is written back so the next step is the same.
      std::copy(qp.data(), qp.data() + qp.size(), data_->qpos);
      std::copy(ctrl.data(), ctrl.data() + ctrl.size(), data_->ctrl);
      std::copy(warm.data(), warm.data() + warm.size(), data_->qacc_warmstart);
      data_->time = time;
    }
  }

 private:
  struct DataDeleter {
    void operator()(mjData* d) const { mj_deleteData(d); }
  };
  using Data = std::unique_ptr<mjData, DataDeleter>;
  static Data make(const mjModel& m) {
    mjData* d = mj_makeData(&m);
    detail::require(d != nullptr, "mujoco::Simulation: cannot allocate mjData");
    return Data(d);
  }
  static ConstVectorView map(const mjtNum* p, Index n) { return ConstVectorView(p, n); }
  [[nodiscard]] int diverged_count() const {
    return data_->warning[mjWARN_BADQPOS].number + data_->warning[mjWARN_BADQVEL].number +
           data_->warning[mjWARN_BADQACC].number;
  }
  [[nodiscard]] std::string divergence() const {
    if (data_->warning[mjWARN_BADQACC].number) return "bad acceleration";
    if (data_->warning[mjWARN_BADQVEL].number) return "bad velocity";
    if (data_->warning[mjWARN_BADQPOS].number) return "bad position";
    return "state not finite";
  }

  Model model_;
  Data data_;
};

}  // namespace hyperx::env::mujoco
