// The step loop and integrator factory of the Simbody environments. See simbody_environment.h.
#include "dynamics/simbody_environment.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "Simbody.h"

namespace skillspace::dynamics {
namespace {

// A zero observation, truncated for `reason` (the state is unusable).
StepResult truncatedByFailure(int observation_size, const char* reason) {
  StepResult r;
  r.observation = Eigen::VectorXd::Zero(observation_size);
  r.truncated = true;
  r.truncation_reason = reason;
  return r;
}

}  // namespace

std::unique_ptr<SimTK::Integrator> makeIntegrator(SimTK::MultibodySystem& system, Integrator integrator,
                                                  double accuracy, double physics_step) {
  std::unique_ptr<SimTK::Integrator> integ;
  switch (integrator) {
    case Integrator::kSemiExplicitEuler: return std::make_unique<SimTK::SemiExplicitEulerIntegrator>(system, physics_step);
    case Integrator::kRkMerson: integ = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system); break;
    case Integrator::kRk3: integ = std::make_unique<SimTK::RungeKutta3Integrator>(system); break;
    case Integrator::kCpodes:
      integ = std::make_unique<SimTK::CPodesIntegrator>(system, SimTK::CPodes::BDF, SimTK::CPodes::Newton);
      break;
  }
  integ->setAccuracy(accuracy);
  integ->setMaximumStepSize(physics_step);
  return integ;
}

SimbodyEnvironment::SimbodyEnvironment(std::string class_name) : class_name_(std::move(class_name)) {}
SimbodyEnvironment::~SimbodyEnvironment() = default;

const EnvSpec& SimbodyEnvironment::spec() const { return spec_; }
const EnvCounters& SimbodyEnvironment::counters() const { return counters_; }
int SimbodyEnvironment::task() const { return task_; }
bool SimbodyEnvironment::isFailed() const { return failed_; }
const std::string& SimbodyEnvironment::getLastError() const { return last_error_; }

void SimbodyEnvironment::setSimulation(Simulation& simulation, EnvSpec spec) {
  simulation_ = &simulation;
  spec_ = std::move(spec);
  action_.resize(spec_.action_size);
}

void SimbodyEnvironment::checkTask(int task) const {
  if (task < 0 || task >= spec_.task_count)
    throw std::invalid_argument(class_name_ + "::reset: task " + std::to_string(task) + " is outside [0, " +
                                std::to_string(spec_.task_count) + ")");
}

void SimbodyEnvironment::beginEpisode(int task) {
  task_ = task;
  step_count_ = 0;
  failed_ = false;
  ++counters_.episodes;
}

StepResult SimbodyEnvironment::failEpisode(std::int64_t& counter, const char* reason) {
  ++counter;
  failed_ = true;
  return truncatedByFailure(spec_.observation_size, reason);
}

StepResult SimbodyEnvironment::step(const Eigen::VectorXd& action) {
  if (action.size() != spec_.action_size)
    throw std::invalid_argument(class_name_ + "::step: action must have " + std::to_string(spec_.action_size) +
                                " components, got " + std::to_string(action.size()));
  if (failed_) return truncatedByFailure(spec_.observation_size, "simulation-error");  // until the next reset
  bool clipped = false;
  for (int i = 0; i < spec_.action_size; ++i) {
    const double lo = spec_.action_low[i], hi = spec_.action_high[i];
    double a = action[i];
    if (!(a >= lo && a <= hi)) {  // also catches NaN, which is clipped to 0
      clipped = true;
      a = std::isnan(a) ? 0.0 : std::clamp(a, lo, hi);
    }
    action_[i] = a;
  }
  if (clipped) ++counters_.clipped_steps;
  ++counters_.steps;

  SimTK::Integrator& integ = simulation_->updIntegrator();
  SimTK::State& s = integ.updAdvancedState();
  simulation_->applyAction(s, action_);
  try {
    integ.reinitialize(SimTK::Stage::Dynamics, false);
    simulation_->advanceTo(s.getTime() + spec_.control_period);
  } catch (const std::exception& e) {
    last_error_ = e.what();
    return failEpisode(counters_.simulation_errors, "simulation-error");
  }
  ++step_count_;
  StepResult r;
  r.observation = simulation_->observe(task_);
  if (!r.observation.allFinite()) return failEpisode(counters_.non_finite_states, "non-finite-state");
  if (r.observation.cwiseAbs().maxCoeff() > kMaxAbsObservation)
    return failEpisode(counters_.non_finite_states, "state-out-of-bounds");
  try {
    simulation_->finishStep(task_, r);
  } catch (const std::exception& e) {
    last_error_ = e.what();
    return failEpisode(counters_.simulation_errors, "simulation-error");
  }
  if (step_count_ >= spec_.horizon) {
    r.truncated = true;
    r.truncation_reason = "horizon";
  }
  return r;
}

}  // namespace skillspace::dynamics
