// The manipulation scene builder and environment (section 6.2, A.7.1). See scene.h.
#include "dynamics/scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace skillspace::dynamics {

using SimTK::Rotation;
using SimTK::Stage;
using SimTK::Transform;
using SimTK::Vec3;

namespace {
constexpr double kTableHalfX = 0.10;  // m, half the table's 20 cm depth along x (its width along y is 24 cm)
}  // namespace

const std::vector<std::string>& getSceneNames() {
  static const std::vector<std::string> names = {"spring-to-goal", "wall-to-goal", "push-to-goal", "lift",
                                                 "rail-lift",      "table-push",   "spring-wall",  "l-wall",
                                                 "rail-push"};
  return names;
}

std::vector<std::string> getTaskSetScenes(const std::string& task_set) {
  if (task_set == "pretrain-spring-wall") return {"spring-to-goal", "wall-to-goal"};
  if (task_set == "pretrain-l-wall") return {"push-to-goal", "lift"};
  if (task_set == "pretrain-rail-push") return {"rail-lift", "table-push"};
  const auto& names = getSceneNames();
  if (std::find(names.begin(), names.end(), task_set) != names.end()) return {task_set};
  throw std::invalid_argument("env.task_set: unknown task set \"" + task_set + "\"");
}

void SceneConfig::validate() const {
  arm.validate();
  contact.validate();
  if (integrator == Integrator::kSemiExplicitEuler && physics_step > control_period)
    throw std::invalid_argument("env.physics_step must be <= env.control_period (" + std::to_string(control_period) +
                                ") for the fixed-step integrator, got " + std::to_string(physics_step));
  const auto scenes = getTaskSetScenes(task_set);
  if (std::find(scenes.begin(), scenes.end(), "table-push") != scenes.end()) {
    if (goal_radius >= table_spawn_half_width)
      throw std::invalid_argument("env.goal_radius (" + std::to_string(goal_radius) +
                                  ") must be below env.table_spawn_half_width (" + std::to_string(table_spawn_half_width) +
                                  ") for table-push: the block spawns in that square outside the goal region");
    if (table_spawn_half_width + block_half > kTableHalfX)
      throw std::invalid_argument("env.table_spawn_half_width + env.block_half (" +
                                  std::to_string(table_spawn_half_width + block_half) + ") must be at most " +
                                  std::to_string(kTableHalfX) + " m, the table's half-depth, so the block spawns on it");
  }
}

namespace {

// A tension-only string between a ground anchor and the block's centre:
//   F = −k (ℓ − L) ℓ̂ for ℓ > L, 0 otherwise;   PE = ½ k (ℓ − L)² for ℓ > L.
class StringForce : public SimTK::Force::Custom::Implementation {
 public:
  StringForce(const SimTK::MobilizedBody& block, const Vec3& anchor, double length, double k)
      : block_(block), anchor_(anchor), L_(length), k_(k) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces, SimTK::Vector_<Vec3>&,
                 SimTK::Vector&) const override {
    const Vec3 d = block_.getBodyOriginLocation(s) - anchor_;
    const double l = d.norm();
    if (l <= L_) return;
    block_.applyBodyForce(s, SimTK::SpatialVec(Vec3(0), -k_ * (l - L_) * d / l), body_forces);
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State& s) const override {
    const double l = (block_.getBodyOriginLocation(s) - anchor_).norm();
    return l > L_ ? 0.5 * k_ * (l - L_) * (l - L_) : 0.0;
  }
  bool dependsOnlyOnPositions() const override { return true; }

 private:
  const SimTK::MobilizedBody& block_;
  Vec3 anchor_;
  double L_, k_;
};

}  // namespace

struct ManipulationScene::Impl : SimbodyEnvironment::Simulation {
  SceneConfig config;
  std::vector<SceneTask> tasks;
  std::vector<StaticBox> boxes;

  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  ArmModel arm;
  SimTK::MobilizedBody::Free block;
  SimTK::Force::DiscreteForces applied{forces, matter};
  ArmJointForces* joint_forces = nullptr;
  ManipulationContact* contact = nullptr;
  SimTK::Force::TwoPointLinearSpring spring;
  SimTK::Force::Custom string;
  SimTK::Constraint::PointOnLine rail_line;
  SimTK::Constraint::ConstantOrientation rail_orientation;
  double dissipated = 0;   // ∫ P_diss dt (track_energy): trapezoid over the integrator's internal steps
  double power = 0;        // P_diss at the current state
  std::unique_ptr<SimTK::Integrator> integ;
  std::unique_ptr<SimTK::TimeStepper> stepper;
  SimTK::State default_state;
  mutable SimTK::State scratch;  // forward kinematics and gravity compensation

  bool has_spring = false, has_string = false, has_rail = false;
  bool rail_engaged = false;
  // Reset writes into the integrator's state instead of re-initializing it: only for the fixed-step
  // integrator (the error-controlled ones would keep the previous episode's step size), after a first
  // full initialize, and never after a failure (the state may hold NaN or a half-taken step).
  bool in_place_reset = false;
  bool integ_ready = false;
  double rest_z = 0;

  explicit Impl(const SceneConfig& c) : config(c) {
    config.validate();
    buildTasks();
    arm = addArm(matter, config.arm);
    const double h = config.block_half;
    SimTK::Body::Rigid block_body(
        SimTK::MassProperties(config.block_mass, Vec3(0), SimTK::UnitInertia::brick(h, h, h)));
    block = SimTK::MobilizedBody::Free(matter.Ground(), Transform(), block_body, Transform());
    const double tilt = config.gravity_tilt_deg * M_PI / 180.0;
    SimTK::Force::Gravity(forces, matter, SimTK::UnitVec3(0, std::sin(tilt), -std::cos(tilt)), config.gravity);
    joint_forces = new ArmJointForces(arm, config.arm, config.lossless);
    SimTK::Force::Custom(forces, joint_forces);
    contact = new ManipulationContact(matter, config.contact, arm.spheres, block.getMobilizedBodyIndex(), Vec3(h),
                                      boxes);
    contact->setLossless(config.lossless);
    contact->enableStiction(true);  // advanceTo updates the anchors after every step
    SimTK::Force::Custom(forces, contact);
    for (const auto& t : tasks) {
      has_spring |= t.spring;
      has_string |= t.string;
      has_rail |= t.rail;
    }
    const SceneTask* anchored = nullptr;
    for (const auto& t : tasks)
      if (t.spring || t.string) anchored = &t;
    if (has_spring)
      spring = SimTK::Force::TwoPointLinearSpring(forces, matter.Ground(), anchored->anchor, block, Vec3(0),
                                                  config.spring_stiffness, 0.0);
    if (has_string)
      string = SimTK::Force::Custom(forces, new StringForce(block, anchored->anchor, config.string_length,
                                                            config.string_stiffness));
    if (has_rail) {
      rail_line = SimTK::Constraint::PointOnLine(matter.Ground(), SimTK::UnitVec3(SimTK::ZAxis),
                                                 Vec3(config.rail_x, config.centre_y, 0), block, Vec3(0));
      rail_orientation = SimTK::Constraint::ConstantOrientation(matter.Ground(), Rotation(), block, Rotation());
    }
    system.realizeTopology();
    default_state = system.getDefaultState();
    system.realizeModel(default_state);
    system.realize(default_state, Stage::Instance);
    scratch = default_state;

    integ = makeIntegrator(system, config.integrator, config.accuracy, config.physics_step);
    integ->setReturnEveryInternalStep(true);  // advanceTo updates the stiction anchors after every step
    in_place_reset = config.integrator == Integrator::kSemiExplicitEuler && config.reset_in_place;
    stepper = std::make_unique<SimTK::TimeStepper>(system, *integ);
    rest_z = h;
  }

  EnvSpec makeSpec() const {
    EnvSpec spec;
    spec.name = "manipulation/" + config.task_set;
    spec.observation_size = kObsSize;
    spec.action_size = kArmDofs;
    spec.action_low.resize(kArmDofs);
    spec.action_high.resize(kArmDofs);
    for (int j = 0; j < kArmDofs; ++j) {
      spec.action_low[j] = -config.arm.torque_limits[j];
      spec.action_high[j] = config.arm.torque_limits[j];
    }
    spec.task_count = static_cast<int>(tasks.size());
    spec.horizon = config.horizon;
    spec.control_period = config.control_period;
    return spec;
  }

  int addBox(const std::string& name, const Vec3& centre, const Vec3& half) {
    for (std::size_t i = 0; i < boxes.size(); ++i)
      if (boxes[i].name == name) return static_cast<int>(i);
    boxes.push_back({name, Transform(centre), half});
    return static_cast<int>(boxes.size()) - 1;
  }

  // The scene builder: one SceneTask per scene of the task set; shared obstacles are added once.
  void buildTasks() {
    const SceneConfig& c = config;
    const double h = c.block_half, cx = c.centre_x, cy = c.centre_y, wall_h = 0.04;
    const Vec3 start(cx, cy - 0.12, h), goal(cx, cy + 0.12, h);
    // The table: near edge 2 cm beyond the centre line's rail gap, 20 cm × 24 cm, top at table_height.
    const double tx0 = c.rail_x + h + 0.005, tx1 = tx0 + 2 * kTableHalfX;
    const Vec3 table_centre(0.5 * (tx0 + tx1), cy, 0.5 * c.table_height);
    const Vec3 table_half(0.5 * (tx1 - tx0), 0.12, 0.5 * c.table_height);
    const Vec3 table_top(table_centre[0], cy, c.table_height + h);
    for (const std::string& name : getTaskSetScenes(c.task_set)) {
      SceneTask t;
      t.scene = name;
      t.start = start, t.goal = goal, t.anchor = start;
      if (name == "spring-to-goal") {
        t.reward = SceneReward::kGoalShaped, t.spring = true;
      } else if (name == "wall-to-goal") {
        t.reward = SceneReward::kGoalShaped;
        t.boxes.push_back(addBox("wall", Vec3(cx, cy, wall_h), Vec3(0.06, 0.01, wall_h)));
      } else if (name == "spring-wall") {
        t.reward = SceneReward::kSparse, t.string = true;
        t.boxes.push_back(addBox("wall", Vec3(cx, cy, wall_h), Vec3(0.06, 0.01, wall_h)));
      } else if (name == "push-to-goal" || name == "l-wall") {
        t.reward = name == "l-wall" ? SceneReward::kSparse : SceneReward::kGoalShaped;
        t.goal = Vec3(cx, cy, h);
        t.start = Vec3(cx - c.ring_radius, cy, h);
        t.ring_start = true;
        if (name == "l-wall") {
          // Two legs, north (+y) and east (+x) of the goal, 8 cm from it.
          t.boxes.push_back(addBox("l-wall-north", Vec3(cx, cy + 0.08, wall_h), Vec3(0.09, 0.01, wall_h)));
          t.boxes.push_back(addBox("l-wall-east", Vec3(cx + 0.08, cy, wall_h), Vec3(0.01, 0.09, wall_h)));
        }
      } else if (name == "lift") {
        t.reward = SceneReward::kLiftShaped;
        t.start = Vec3(cx, cy, h);
        t.goal = Vec3(cx, cy, h + c.lift_height);
      } else if (name == "rail-lift" || name == "rail-push") {
        t.rail = true;
        t.start = Vec3(c.rail_x, cy, h);
        if (name == "rail-lift") {
          t.reward = SceneReward::kLiftShaped;
          t.goal = Vec3(c.rail_x, cy, c.table_height + h);
        } else {
          t.reward = SceneReward::kRailPush;
          t.goal = table_top;
          t.boxes.push_back(addBox("table", table_centre, table_half));
        }
      } else if (name == "table-push") {
        t.reward = SceneReward::kGoalShaped;
        t.goal = table_top;
        t.start = table_top;
        t.on_table = true;
        t.boxes.push_back(addBox("table", table_centre, table_half));
      }
      tasks.push_back(t);
    }
  }

  const SimTK::State& getState() const { return integ->getState(); }
  double calcPower(const SimTK::State& s) const {
    return joint_forces->calcDissipatedPower(s) + contact->calcDissipatedPower(s);
  }

  // SimbodyEnvironment::Simulation: the torques are DiscreteForces inputs on the arm's and fingers' joints.
  SimTK::Integrator& updIntegrator() override { return *integ; }
  void applyAction(SimTK::State& s, const Eigen::VectorXd& torque) override {
    for (int j = 0; j < kArmDofs; ++j)
      applied.setOneMobilityForce(s, arm.joints[j], SimTK::MobilizerUIndex(0), torque[j]);
  }
  // One control period. With track_energy the integrator returns after every internal step and
  // E_diss += ½ (P_k + P_k+1) Δt (trapezoid; the error is O(Δt²) of the error-controlled steps).
  // The contact's stiction anchors are a discrete state updated after every accepted internal step
  // (ManipulationContact::updateAnchors), so the integrator returns after each one. t_end is also its
  // advance limit (as TimeStepper::stepTo sets it): an error-controlled integrator must not step past it
  // and return an interpolated state, since the next action is written into its advanced state.
  void advanceTo(double t_end) override {
    while (integ->getTime() < t_end - 1e-12) {
      const double t0 = integ->getTime();
      integ->stepTo(t_end, t_end);
      contact->updateAnchors(integ->getState());
      if (!config.track_energy) continue;
      const double p = calcPower(integ->getState());
      dissipated += 0.5 * (power + p) * (integ->getTime() - t0);
      power = p;
    }
  }

  // Applies the task's Instance-stage choices (obstacles, spring, string, rail) to s. An element is only
  // switched when its state differs: each switch invalidates the Instance stage (a re-realization).
  void applyTask(int t, SimTK::State& s) {
    const SceneTask& tk = tasks[t];
    for (std::size_t b = 0; b < boxes.size(); ++b)
      contact->setBoxActive(static_cast<int>(b), std::find(tk.boxes.begin(), tk.boxes.end(), b) != tk.boxes.end());
    const auto set = [&s](auto& element, bool on) {
      if (element.isDisabled(s) != on) return;
      if (on) element.enable(s); else element.disable(s);
    };
    if (has_spring) set(spring, tk.spring);
    if (has_string) set(string, tk.string);
    if (has_rail) set(rail_line, tk.rail), set(rail_orientation, tk.rail);
    rail_engaged = tk.rail;
  }

  // The episode's first state: task t's elements, arm pose q at rest, block at X_GK at rest, no torques.
  void setEpisodeState(int t, const std::array<double, kArmDofs>& q, const Transform& X_GK, SimTK::State& s) {
    s.setTime(0);
    applyTask(t, s);
    setArmPose(arm, s, q);
    block.setQToFitTransform(s, X_GK);
    block.setUToFitVelocity(s, SimTK::SpatialVec(Vec3(0), Vec3(0)));
    applied.clearAllForces(s);
  }

  // Sets the episode's first state; `healthy`: the previous episode did not fail.
  void start(int t, const std::array<double, kArmDofs>& q, const Transform& X_GK, bool healthy) {
    contact->clearAnchors();  // before the first realization: both reset paths start without stiction state
    if (in_place_reset && integ_ready && healthy) {
      // Reset in place (fixed-step integrator, healthy previous episode): overwrite every q, u, time and
      // discrete input of the integrator's own state and restart its continuous interval. This skips
      // Integrator::initialize's two State copies, forced projection, initialization events and two
      // realizations to Acceleration (~95 µs of ~100 µs; README, "Speed"). The system is never rebuilt and
      // the episode is the same as after a full initialize (SceneReset test).
      SimTK::State& s = integ->updAdvancedState();
      setEpisodeState(t, q, X_GK, s);
      if (tasks[t].rail) system.project(s, integ->getConstraintToleranceInUse());  // a block off the rail
      system.realize(s, Stage::Velocity);
      integ->reinitialize(Stage::Instance, false);
      integ->resetAllStatistics();
    } else {
      SimTK::State s = default_state;
      setEpisodeState(t, q, X_GK, s);
      stepper->initialize(s);
      integ_ready = true;
    }
    dissipated = 0;
    if (config.track_energy) power = calcPower(getState());
    rest_z = X_GK.p()[2];
    if (tasks[t].rail || tasks[t].on_table) rest_z = tasks[t].start[2];
  }

  Eigen::VectorXd observe(int t) const override {
    const SimTK::State& s = getState();
    Eigen::VectorXd o(kObsSize);
    for (int j = 0; j < kArmJoints; ++j) {
      o[kObsArmQ + j] = arm.joints[j].getOneQ(s, 0);
      o[kObsArmU + j] = arm.joints[j].getOneU(s, 0);
    }
    for (int j = 0; j < kFingerJoints; ++j) {
      o[kObsFingerQ + j] = arm.joints[kArmJoints + j].getOneQ(s, 0);
      o[kObsFingerU + j] = arm.joints[kArmJoints + j].getOneU(s, 0);
    }
    const Vec3 p_GE = arm.hand.findStationLocationInGround(s, arm.p_HE);
    const Transform& X_GK = block.getBodyTransform(s);
    const SimTK::Quaternion quat = X_GK.R().convertRotationToQuaternion();
    const Vec3 v_GK = block.getBodyOriginVelocity(s);
    const Vec3& g = tasks[t].goal;
    for (int i = 0; i < 3; ++i) {
      o[kObsEndEffector + i] = p_GE[i];
      o[kObsBlockPosition + i] = X_GK.p()[i];
      o[kObsBlockVelocity + i] = v_GK[i];
      o[kObsGoal + i] = g[i];
    }
    for (int i = 0; i < 4; ++i) o[kObsBlockQuaternion + i] = quat[i];
    return o;
  }

  // d (block to goal: in the plane, 3-D for the table tasks) and h (block height above its rest height)
  // with the task's lift threshold h_lift (rail-lift: the release height).
  struct Measures {
    double d, e, h, h_lift;
  };
  Measures measure(int t, const Eigen::VectorXd& o) const {
    const SceneTask& tk = tasks.at(t);
    const Eigen::Vector3d p = o.segment<3>(kObsBlockPosition), g = o.segment<3>(kObsGoal),
                          ee = o.segment<3>(kObsEndEffector);
    const bool three_d = tk.scene == "table-push" || tk.scene == "rail-push";
    return {three_d ? (p - g).norm() : (p - g).head<2>().norm(), (ee - p).norm(), p[2] - rest_z,
            tk.scene == "rail-lift" ? config.table_height : config.lift_height};
  }

  double calcReward(int t, const Eigen::VectorXd& o) const {
    const SceneReward reward = tasks.at(t).reward;
    const Measures m = measure(t, o);
    const double reach = 0.1 * (1 - std::tanh(10 * m.e));
    const double rho = config.goal_radius;
    if (reward == SceneReward::kGoalShaped) return (m.d <= rho ? 1.0 : 0.0) + 0.5 * (1 - std::tanh(10 * m.d)) + reach;
    if (reward == SceneReward::kSparse) return m.d <= rho ? 1.0 : 0.0;
    if (reward == SceneReward::kRailPush) return (m.d <= rho ? 1.0 : 0.0) + 0.2 * (1 - std::tanh(10 * m.d));
    return std::min(std::max(m.h / m.h_lift, 0.0), 1.0) + (m.h >= m.h_lift ? 1.0 : 0.0) + reach;
  }

  bool isSuccess(int t, const Eigen::VectorXd& o) const {
    const Measures m = measure(t, o);
    if (tasks.at(t).reward == SceneReward::kLiftShaped) return m.h >= m.h_lift;
    return m.d <= config.goal_radius;
  }

  // The rail lets go once the block's bottom reaches the table top (an Instance-stage change).
  void releaseRailIfHigh() {
    if (!rail_engaged) return;
    SimTK::State& s = integ->updAdvancedState();
    if (block.getBodyOriginLocation(s)[2] - config.block_half < config.table_height) return;
    rail_line.disable(s);
    rail_orientation.disable(s);
    rail_engaged = false;
    system.realize(s, Stage::Velocity);
    integ->reinitialize(Stage::Instance, false);
  }

  void finishStep(int t, StepResult& r) override {
    releaseRailIfHigh();
    r.reward = calcReward(t, r.observation);
  }
};

ManipulationScene::ManipulationScene(const SceneConfig& config)
    : SimbodyEnvironment("ManipulationScene"), impl_(std::make_unique<Impl>(config)) {
  setSimulation(*impl_, impl_->makeSpec());
}
ManipulationScene::~ManipulationScene() = default;

const SceneConfig& ManipulationScene::getConfig() const { return impl_->config; }
const SceneTask& ManipulationScene::getTask(int t) const { return impl_->tasks.at(t); }
const std::vector<StaticBox>& ManipulationScene::getBoxes() const { return impl_->boxes; }
const ArmModel& ManipulationScene::getArm() const { return impl_->arm; }
const SimTK::State& ManipulationScene::getState() const { return impl_->getState(); }
const SimTK::MultibodySystem& ManipulationScene::getSystem() const { return impl_->system; }
const ManipulationContact& ManipulationScene::getContact() const { return *impl_->contact; }
const SimTK::Integrator& ManipulationScene::getIntegrator() const { return *impl_->integ; }
Eigen::VectorXd ManipulationScene::observe() const { return impl_->observe(task()); }
double ManipulationScene::calcReward(int t, const Eigen::VectorXd& o) const { return impl_->calcReward(t, o); }
bool ManipulationScene::isSuccess(int t, const Eigen::VectorXd& o) const { return impl_->isSuccess(t, o); }
bool ManipulationScene::isRailEngaged() const { return impl_->rail_engaged; }
std::unique_ptr<Environment> ManipulationScene::clone() const {
  return std::make_unique<ManipulationScene>(impl_->config);
}

Eigen::VectorXd ManipulationScene::reset(int t, Rng& rng) {
  checkTask(t);
  const Impl& m = *impl_;
  std::normal_distribution<double> n(0.0, 1.0);
  const double sigma = m.config.start_noise;
  auto q = getHomePose();
  for (int j = 0; j < kArmJoints; ++j) q[j] += sigma * n(rng);
  const SceneTask& tk = m.tasks[t];
  Vec3 p = tk.start;
  if (tk.ring_start) {
    std::uniform_real_distribution<double> angle(-M_PI, M_PI);
    const double a = angle(rng);
    p = Vec3(m.config.centre_x + m.config.ring_radius * std::cos(a),
             m.config.centre_y + m.config.ring_radius * std::sin(a), tk.start[2]);
  } else if (tk.on_table) {
    // Uniform on the square minus the goal disc (rejection; SceneConfig::validate keeps the disc inside the
    // square, so at least 1 − π/4 of it is left). The goal is the table-top centre at the block's height.
    const double w = m.config.table_spawn_half_width;
    std::uniform_real_distribution<double> off(-w, w);
    double dx = 0, dy = 0;
    do {
      dx = off(rng), dy = off(rng);
    } while (std::hypot(dx, dy) <= m.config.goal_radius);
    p[0] += dx, p[1] += dy;
  } else if (!tk.rail) {
    p[0] += sigma * n(rng), p[1] += sigma * n(rng);
  }
  return resetTo(t, q, Transform(p));
}

Eigen::VectorXd ManipulationScene::resetTo(int t, const std::array<double, kArmDofs>& q, const Transform& X_GK) {
  checkTask(t);
  impl_->start(t, q, X_GK, !isFailed());
  beginEpisode(t);
  return impl_->observe(t);
}

SimTK::Transform ManipulationScene::getBlockTransform() const { return impl_->block.getBodyTransform(getState()); }
SimTK::Vec3 ManipulationScene::getEndEffectorPosition() const {
  return impl_->arm.hand.findStationLocationInGround(getState(), impl_->arm.p_HE);
}

double ManipulationScene::calcEnergy() const {
  SimTK::State& s = impl_->scratch;
  s = getState();
  impl_->system.realize(s, Stage::Dynamics);
  return impl_->system.calcEnergy(s);
}

double ManipulationScene::getDissipatedEnergy() const {
  return impl_->dissipated;
}

std::array<double, kArmDofs> ManipulationScene::calcGravityCompensation() const {
  const Impl& m = *impl_;
  SimTK::State& s = m.scratch;
  // The arm's q into the scratch state (not a State copy: ~40 µs); the block's pose and the task's
  // elements do not enter the arm's gravity torques. Not s.updQ() = ...: State's inline accessors
  // (StateImpl.h) differ with NDEBUG from Debian's Simbody build.
  const SimTK::State& current = getState();
  for (int j = 0; j < kArmDofs; ++j) m.arm.joints[j].setOneQ(s, 0, m.arm.joints[j].getOneQ(current, 0));
  m.system.realize(s, Stage::Position);
  // τ_g = −Jᵀ F_gravity: the mobility forces that balance gravity on every arm body.
  SimTK::Vector_<SimTK::SpatialVec> F(m.matter.getNumBodies(), SimTK::SpatialVec(Vec3(0), Vec3(0)));
  const double tilt = m.config.gravity_tilt_deg * M_PI / 180.0;
  const Vec3 g = m.config.gravity * Vec3(0, std::sin(tilt), -std::cos(tilt));
  for (int j = 0; j < kArmDofs; ++j) {
    const auto& mob = m.arm.joints[j];
    const auto& mp = mob.getBodyMassProperties(s);
    mob.applyForceToBodyPoint(s, mp.getMassCenter(), mp.getMass() * g, F);
  }
  SimTK::Vector f;
  m.matter.multiplyBySystemJacobianTranspose(s, F, f);
  std::array<double, kArmDofs> tau{};
  for (int j = 0; j < kArmDofs; ++j) tau[j] = -m.arm.joints[j].getOneFromUPartition(s, 0, f);
  return tau;
}

void ManipulationScene::calcForwardKinematics(const std::array<double, kArmDofs>& q, Vec3* p_GE, Rotation* R_GH) const {
  const Impl& m = *impl_;
  SimTK::State& s = m.scratch;
  for (int j = 0; j < kArmDofs; ++j) m.arm.joints[j].setOneQ(s, 0, q[j]);
  m.system.realize(s, Stage::Position);
  if (p_GE) *p_GE = m.arm.hand.findStationLocationInGround(s, m.arm.p_HE);
  if (R_GH) *R_GH = m.arm.hand.getBodyRotation(s);
}

}  // namespace skillspace::dynamics
