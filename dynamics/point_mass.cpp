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
  if (integrator == "semi-explicit-euler" && physics_step > control_period)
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

// The soft arena wall: F = −k (|p| − w) sign(p) on each axis beyond the half width w.
class ArenaWall : public SimTK::Force::Custom::Implementation {
 public:
  ArenaWall(const SimTK::MobilizedBody& mob, double half_width, double stiffness)
      : mob_(mob), w_(half_width), k_(stiffness) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&, SimTK::Vector_<SimTK::Vec3>&,
                 SimTK::Vector& mobility_forces) const override {
    for (int i = 0; i < 2; ++i) {
      const double q = mob_.getOneQ(s, MobilizerQIndex(i));
      const double pen = std::abs(q) - w_;
      if (pen > 0) mob_.applyOneMobilityForce(s, MobilizerUIndex(i), -k_ * pen * (q > 0 ? 1 : -1), mobility_forces);
    }
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State& s) const override {
    double e = 0;
    for (int i = 0; i < 2; ++i) {
      const double pen = std::abs(mob_.getOneQ(s, MobilizerQIndex(i))) - w_;
      if (pen > 0) e += 0.5 * k_ * pen * pen;
    }
    return e;
  }

 private:
  const SimTK::MobilizedBody& mob_;
  double w_, k_;
};

}  // namespace

struct PointMass::Impl {
  PointMassConfig config;
  TaskLayout layout;
  EnvSpec spec;
  EnvCounters counters;

  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::MobilizedBody::Translation mob;
  SimTK::Force::DiscreteForces applied{forces, matter};
  std::unique_ptr<SimTK::Integrator> integ;
  std::unique_ptr<SimTK::TimeStepper> stepper;
  SimTK::State default_state;

  int task = 0;
  int step_count = 0;
  bool first_reached = false;
  bool first_paid = false;

  explicit Impl(const PointMassConfig& c) : config(c) {
    config.validate();
    layout = makeTaskLayout(config);
    const double m = config.mass;
    SimTK::Body::Rigid body(SimTK::MassProperties(m, SimTK::Vec3(0), SimTK::UnitInertia(1)));
    mob = SimTK::MobilizedBody::Translation(matter.Ground(), SimTK::Transform(), body, SimTK::Transform());
    // Held in the plane: q_z = 0.
    SimTK::Constraint::ConstantCoordinate(mob, MobilizerQIndex(2), 0.0);
    if (config.damping > 0)
      for (int i = 0; i < 2; ++i) SimTK::Force::MobilityLinearDamper(forces, mob, MobilizerUIndex(i), config.damping);
    if (config.wall_stiffness > 0)
      SimTK::Force::Custom(forces, new ArenaWall(mob, config.arena_half_width, config.wall_stiffness));
    system.realizeTopology();
    default_state = system.getDefaultState();
    system.realizeModel(default_state);

    if (config.integrator == "rk-merson") {
      auto* rk = new SimTK::RungeKuttaMersonIntegrator(system);
      rk->setAccuracy(config.accuracy);
      rk->setMaximumStepSize(config.physics_step);
      integ.reset(rk);
    } else {
      integ.reset(new SimTK::SemiExplicitEulerIntegrator(system, config.physics_step));
    }
    integ->setReturnEveryInternalStep(false);
    stepper = std::make_unique<SimTK::TimeStepper>(system, *integ);

    spec.name = "pointmass/" + config.task_set;
    spec.observation_size = layout.sequence ? 5 : 4;
    spec.action_size = 2;
    spec.action_low = Eigen::VectorXd::Constant(2, -config.force_bound);
    spec.action_high = Eigen::VectorXd::Constant(2, config.force_bound);
    spec.task_count = static_cast<int>(layout.rewarding.size());
    spec.horizon = config.horizon;
    spec.control_period = config.control_period;
  }

  Eigen::VectorXd observe() const {
    const SimTK::State& s = integ->getState();
    Eigen::VectorXd o(spec.observation_size);
    for (int i = 0; i < 2; ++i) {
      o[i] = mob.getOneQ(s, MobilizerQIndex(i));
      o[2 + i] = mob.getOneU(s, MobilizerUIndex(i));
    }
    if (layout.sequence) o[4] = first_reached ? 1.0 : 0.0;
    return o;
  }

  bool inside(int goal, const Eigen::Vector2d& p) const {
    const Goal& g = layout.goals[goal];
    return std::hypot(p.x() - g.x, p.y() - g.y) <= config.goal_radius;
  }
};

PointMass::PointMass(const PointMassConfig& config) : impl_(std::make_unique<Impl>(config)) {}
PointMass::~PointMass() = default;

const EnvSpec& PointMass::spec() const { return impl_->spec; }
const EnvCounters& PointMass::counters() const { return impl_->counters; }
int PointMass::task() const { return impl_->task; }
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
  Impl& m = *impl_;
  if (task < 0 || task >= m.spec.task_count)
    throw std::invalid_argument("PointMass::reset: task " + std::to_string(task) + " is outside [0, " +
                                std::to_string(m.spec.task_count) + ")");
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
  m.task = task;
  m.step_count = 0;
  m.first_reached = false;
  m.first_paid = false;
  ++m.counters.episodes;
  return m.observe();
}

double PointMass::calcReward(int task, const Eigen::Vector2d& p, bool first_reached) const {
  const Impl& m = *impl_;
  const auto& goals = m.layout.rewarding.at(task);
  if (m.layout.sequence) return first_reached && m.inside(goals[1], p) ? m.config.goal_reward : 0.0;
  for (int g : goals)
    if (m.inside(g, p)) return m.config.goal_reward;
  return 0.0;
}

StepResult PointMass::step(const Eigen::VectorXd& action) {
  Impl& m = *impl_;
  if (action.size() != 2)
    throw std::invalid_argument("PointMass::step: action must have 2 components, got " + std::to_string(action.size()));
  const double b = m.config.force_bound;
  bool clipped = false;
  SimTK::State& s = m.integ->updAdvancedState();
  for (int i = 0; i < 2; ++i) {
    double f = action[i];
    if (!(f >= -b && f <= b)) {  // also catches NaN, which is clipped to 0
      clipped = true;
      f = std::isnan(f) ? 0.0 : std::clamp(f, -b, b);
    }
    m.applied.setOneMobilityForce(s, m.mob, MobilizerUIndex(i), f);
  }
  if (clipped) ++m.counters.clipped_steps;
  ++m.counters.steps;

  StepResult r;
  try {
    m.integ->reinitialize(SimTK::Stage::Dynamics, false);
    m.stepper->stepTo(s.getTime() + m.config.control_period);
  } catch (const std::exception& e) {
    ++m.counters.simulation_errors;
    r.observation = Eigen::VectorXd::Zero(m.spec.observation_size);
    r.truncated = true;
    r.truncation_reason = "simulation-error";
    return r;
  }
  ++m.step_count;
  r.observation = m.observe();
  if (!r.observation.allFinite()) {
    ++m.counters.non_finite_states;
    r.observation.setZero();
    r.truncated = true;
    r.truncation_reason = "non-finite-state";
    return r;
  }
  const Eigen::Vector2d p = r.observation.head<2>();
  if (m.layout.sequence && !m.first_reached && m.inside(m.layout.rewarding[0][0], p)) {
    m.first_reached = true;
    r.observation[4] = 1.0;
  }
  r.reward = calcReward(m.task, p, m.first_reached);
  if (m.layout.sequence && m.first_reached && !m.first_paid) {
    r.reward += m.config.sequence_first_reward;
    m.first_paid = true;
  }
  if (m.step_count >= m.config.horizon) {
    r.truncated = true;
    r.truncation_reason = "horizon";
  }
  return r;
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
