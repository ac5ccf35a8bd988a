// The point-mass world (section 6.1, appendix A.6). See point_mass.h.
#include "dynamics/point_mass.h"

#include <cmath>
#include <stdexcept>

#include "Simbody.h"

namespace skillspace::dynamics {

using SimTK::MobilizerQIndex;
using SimTK::MobilizerUIndex;

void PointMassConfig::validate() const {
  const int n = static_cast<int>(directions_deg.size());
  if (n < 1) throw std::invalid_argument("directions_deg must hold at least one direction, got []");
  const int needed = task_set == "multigoal" || task_set == "four-directions" ? 4
                     : task_set == "duplicate"                             ? 3
                     : task_set == "two-goal"                              ? 3
                                                                           : 1;
  if (n < needed)
    throw std::invalid_argument("directions_deg must hold at least " + std::to_string(needed) +
                                " directions for task_set \"" + task_set + "\", got " + std::to_string(n));
  if (task_set == "sequence") {
    if (sequence_first >= n || sequence_second >= n)
      throw std::invalid_argument("sequence_first and sequence_second must index directions_deg "
                                  "(0.." + std::to_string(n - 1) + "), got " + std::to_string(sequence_first) +
                                  " and " + std::to_string(sequence_second));
    if (sequence_first == sequence_second)
      throw std::invalid_argument("sequence_first and sequence_second must differ, both are " +
                                  std::to_string(sequence_first));
  }
  if (integrator == Integrator::kSemiExplicitEuler && physics_step > control_period)
    throw std::invalid_argument("physics_step must be <= control_period (" +
                                std::to_string(control_period) + ") for the fixed-step integrator, got " +
                                std::to_string(physics_step));
}

TaskLayout makeTaskLayout(const PointMassConfig& c) {
  auto goalAt = [&](double deg) {
    const double a = deg * M_PI / 180.0;
    return Goal{c.goal_distance * std::cos(a), c.goal_distance * std::sin(a)};
  };
  TaskLayout layout;
  const auto& d = c.directions_deg;
  if (c.task_set == "multigoal") {
    for (int i = 0; i < 4; ++i) layout.goals.push_back(goalAt(d[i]));
    layout.rewarding = {{0, 1, 2, 3}};
  } else if (c.task_set == "four-directions") {
    for (int i = 0; i < 4; ++i) layout.goals.push_back(goalAt(d[i]));
    layout.rewarding = {{0}, {1}, {2}, {3}};
  } else if (c.task_set == "duplicate") {
    // Three distinct goals; tasks 0 and 2 (1 and 3 in the paper's numbering) share goal 0.
    for (int i = 0; i < 3; ++i) layout.goals.push_back(goalAt(d[i]));
    layout.rewarding = {{0}, {1}, {0}, {2}};
  } else if (c.task_set == "two-goal") {
    // Goals right and left of the start: directions 0 and 2 (0° and 180° by default).
    layout.goals = {goalAt(d[0]), goalAt(d[2])};
    layout.rewarding = {{0}, {1}};
  } else if (c.task_set == "diagonal") {
    layout.goals = {goalAt(c.diagonal_deg)};
    layout.rewarding = {{0}};
  } else if (c.task_set == "sequence") {
    layout.goals = {goalAt(d[c.sequence_first]), goalAt(d[c.sequence_second])};
    layout.rewarding = {{0, 1}};
    layout.sequence = true;
  } else {
    throw std::invalid_argument("task_set: unknown task set \"" + c.task_set + "\"");
  }
  return layout;
}

namespace {

// The soft arena wall, with stiffness k and half width (or radius) w:
//   square: F_i = −k (|p_i| − w) sign(p_i) on each axis i beyond |p_i| > w;
//   circle: F = −k (|p| − w) p/|p| beyond |p| > w;
//   diamond: F = −k pen n beyond |x| + |y| > w, with pen = (|x| + |y| − w)/√2 the distance to the edge and
//            n = (sign x, sign y)/√2 its normal (on an axis, sign 0 = 0: the two edges' normals average).
// Each is the gradient of the potential ½ k pen², pen the penetration.
class ArenaWall : public SimTK::Force::Custom::Implementation {
 public:
  ArenaWall(const SimTK::MobilizedBody& mob, ArenaShape shape, double half_width, double stiffness)
      : mob_(mob), shape_(shape), w_(half_width), k_(stiffness) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&, SimTK::Vector_<SimTK::Vec3>&,
                 SimTK::Vector& mobility_forces) const override {
    double f[2];
    wall(s, f);
    for (int i = 0; i < 2; ++i)
      if (f[i] != 0) mob_.applyOneMobilityForce(s, MobilizerUIndex(i), f[i], mobility_forces);
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State& s) const override {
    double f[2];
    return wall(s, f);
  }

 private:
  // The wall's force on x and y into f, and its potential energy.
  double wall(const SimTK::State& s, double f[2]) const {
    const double q[2] = {mob_.getOneQ(s, MobilizerQIndex(0)), mob_.getOneQ(s, MobilizerQIndex(1))};
    const auto sign = [](double v) { return v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0; };
    f[0] = f[1] = 0;
    if (shape_ == ArenaShape::kSquare) {
      double e = 0;
      for (int i = 0; i < 2; ++i) {
        const double pen = std::abs(q[i]) - w_;
        if (pen > 0) f[i] = -k_ * pen * sign(q[i]), e += 0.5 * k_ * pen * pen;
      }
      return e;
    }
    const double r = std::hypot(q[0], q[1]);
    const double pen = shape_ == ArenaShape::kCircle ? r - w_ : (std::abs(q[0]) + std::abs(q[1]) - w_) / std::sqrt(2.0);
    if (pen <= 0) return 0;
    for (int i = 0; i < 2; ++i)  // along the outward normal: p/|p| (circle), (sign x, sign y)/√2 (diamond)
      f[i] = shape_ == ArenaShape::kCircle ? -k_ * pen * q[i] / r : -k_ * pen * (sign(q[i]) / std::sqrt(2.0));
    return 0.5 * k_ * pen * pen;
  }

  const SimTK::MobilizedBody& mob_;
  ArenaShape shape_;
  double w_, k_;
};

}  // namespace

struct PointMass::Impl : SimbodyEnvironment::Simulation {
  PointMassConfig config;
  TaskLayout layout;

  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::MobilizedBody::Translation mob;
  SimTK::Force::DiscreteForces applied{forces, matter};
  std::unique_ptr<SimTK::Integrator> integ;
  std::unique_ptr<SimTK::TimeStepper> stepper;
  SimTK::State default_state;

  bool first_reached = false;
  bool first_paid = false;

  explicit Impl(const PointMassConfig& c) : config(c) {
    config.validate();
    layout = makeTaskLayout(config);
    const double m = config.mass;
    SimTK::Body::Rigid body(SimTK::MassProperties(m, SimTK::Vec3(0), SimTK::UnitInertia(1)));
    mob = SimTK::MobilizedBody::Translation(matter.Ground(), SimTK::Transform(), body, SimTK::Transform());
    // In the plane without a constraint: no force acts along z (no gravity, the wall and the actions act on
    // x and y only) and u_z starts at 0, so q_z stays 0 exactly. A ConstantCoordinate(q_z = 0) constraint
    // made every realization solve for its multiplier (loop forward dynamics: half of a step's time) while
    // giving the same x and y (tests/point_mass_test.cpp: closed forms and the CVODES cross-check).
    if (config.damping > 0)
      for (int i = 0; i < 2; ++i) SimTK::Force::MobilityLinearDamper(forces, mob, MobilizerUIndex(i), config.damping);
    if (config.wall_stiffness > 0)
      SimTK::Force::Custom(forces, new ArenaWall(mob, config.arena_shape, config.arena_half_width, config.wall_stiffness));
    system.realizeTopology();
    default_state = system.getDefaultState();
    system.realizeModel(default_state);

    integ = makeIntegrator(system, config.integrator, config.accuracy, config.physics_step);
    integ->setReturnEveryInternalStep(false);
    stepper = std::make_unique<SimTK::TimeStepper>(system, *integ);
  }

  int observationSize() const { return layout.sequence ? 5 : 4; }

  EnvSpec makeSpec() const {
    EnvSpec spec;
    spec.name = "pointmass/" + config.task_set;
    spec.observation_size = observationSize();
    spec.action_size = 2;
    spec.action_low = Eigen::VectorXd::Constant(2, -config.force_bound);
    spec.action_high = Eigen::VectorXd::Constant(2, config.force_bound);
    spec.task_count = static_cast<int>(layout.rewarding.size());
    spec.horizon = config.horizon;
    spec.control_period = config.control_period;
    return spec;
  }

  Eigen::VectorXd observe(int) const override {
    const SimTK::State& s = integ->getState();
    Eigen::VectorXd o(observationSize());
    for (int i = 0; i < 2; ++i) {
      o[i] = mob.getOneQ(s, MobilizerQIndex(i));
      o[2 + i] = mob.getOneU(s, MobilizerUIndex(i));
    }
    if (layout.sequence) o[4] = first_reached ? 1.0 : 0.0;
    return o;
  }

  double distance(int goal, const Eigen::Vector2d& p) const {
    const Goal& g = layout.goals[goal];
    return std::hypot(p.x() - g.x, p.y() - g.y);
  }
  bool inside(int goal, const Eigen::Vector2d& p) const { return distance(goal, p) <= config.goal_radius; }

  // The reward inside a goal region at distance d ≤ ρ from its centre: goal_reward (flat) or goal_reward (1 − d/ρ)
  // (cone). Outside every rewarding region the reward is 0.
  double rewardAt(double d) const {
    return config.goal_reward_profile == GoalRewardProfile::kCone ? config.goal_reward * (1.0 - d / config.goal_radius)
                                                                   : config.goal_reward;
  }

  double calcReward(int task, const Eigen::Vector2d& p, bool first) const {
    const auto& goals = layout.rewarding.at(task);
    if (layout.sequence) {
      const double d = distance(goals[1], p);
      return first && d <= config.goal_radius ? rewardAt(d) : 0.0;
    }
    // Goals that overlap pay the best of them, not their sum.
    double r = 0.0;
    bool any = false;
    for (int g : goals) {
      const double d = distance(g, p);
      if (d > config.goal_radius) continue;
      r = any ? std::max(r, rewardAt(d)) : rewardAt(d);
      any = true;
    }
    return r;
  }

  // SimbodyEnvironment::Simulation: the force is a DiscreteForces input on x and y.
  SimTK::Integrator& updIntegrator() override { return *integ; }
  void applyAction(SimTK::State& s, const Eigen::VectorXd& force) override {
    const double norm = force.norm();
    const double scale =
        config.force_limit == ForceLimit::kDisk && norm > config.force_bound ? config.force_bound / norm : 1.0;
    for (int i = 0; i < 2; ++i) applied.setOneMobilityForce(s, mob, MobilizerUIndex(i), scale * force[i]);
  }
  void advanceTo(double t_end) override { stepper->stepTo(t_end); }
  void finishStep(int task, StepResult& r) override {
    const Eigen::Vector2d p = r.observation.head<2>();
    if (layout.sequence && !first_reached && inside(layout.rewarding[0][0], p)) {
      first_reached = true;
      r.observation[4] = 1.0;
    }
    r.reward = calcReward(task, p, first_reached);
    if (layout.sequence && first_reached && !first_paid) {
      r.reward += config.sequence_first_reward;
      first_paid = true;
    }
  }
};

PointMass::PointMass(const PointMassConfig& config)
    : SimbodyEnvironment("PointMass"), impl_(std::make_unique<Impl>(config)) {
  setSimulation(*impl_, impl_->makeSpec());
}
PointMass::~PointMass() = default;

const PointMassConfig& PointMass::getConfig() const { return impl_->config; }
const TaskLayout& PointMass::getLayout() const { return impl_->layout; }
std::unique_ptr<Environment> PointMass::clone() const { return std::make_unique<PointMass>(impl_->config); }

Eigen::VectorXd PointMass::reset(int task, Rng& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const double sx = impl_->config.start_noise * n(rng);
  const double sy = impl_->config.start_noise * n(rng);
  return resetTo(task, Eigen::Vector2d(sx, sy), Eigen::Vector2d::Zero());
}

Eigen::VectorXd PointMass::resetTo(int task, const Eigen::Vector2d& p, const Eigen::Vector2d& v) {
  checkTask(task);
  Impl& m = *impl_;
  SimTK::State s = m.default_state;
  s.setTime(0);
  for (int i = 0; i < 2; ++i) {
    m.mob.setOneQ(s, MobilizerQIndex(i), p[i]);
    m.mob.setOneU(s, MobilizerUIndex(i), v[i]);
  }
  m.mob.setOneQ(s, MobilizerQIndex(2), 0.0);
  m.mob.setOneU(s, MobilizerUIndex(2), 0.0);
  m.applied.clearAllForces(s);
  m.stepper->initialize(s);
  m.first_reached = false;
  m.first_paid = false;
  beginEpisode(task);
  return m.observe(task);
}

double PointMass::calcReward(int task, const Eigen::Vector2d& p, bool first_reached) const {
  return impl_->calcReward(task, p, first_reached);
}

bool PointMass::taskReward(int task, const Eigen::Ref<const Eigen::VectorXd>& next_observation,
                           double& reward) const {
  const TaskLayout& layout = impl_->layout;
  if (layout.sequence || task < 0 || task >= static_cast<int>(layout.rewarding.size()) ||
      next_observation.size() != impl_->observationSize())
    return false;
  reward = impl_->calcReward(task, next_observation.head<2>(), false);
  return true;
}

Eigen::Vector2d PointMass::getPosition() const {
  const SimTK::State& s = impl_->integ->getState();
  return {impl_->mob.getOneQ(s, MobilizerQIndex(0)), impl_->mob.getOneQ(s, MobilizerQIndex(1))};
}
Eigen::Vector2d PointMass::getVelocity() const {
  const SimTK::State& s = impl_->integ->getState();
  return {impl_->mob.getOneU(s, MobilizerUIndex(0)), impl_->mob.getOneU(s, MobilizerUIndex(1))};
}
double PointMass::getTime() const { return impl_->integ->getState().getTime(); }

}  // namespace skillspace::dynamics
