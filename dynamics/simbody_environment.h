// What the Simbody environments share: the point mass (dynamics/point_mass.h) and the manipulation scenes
// (dynamics/scene.h) are SimbodyEnvironments. This file writes their step() once (action clipping and
// counting, advancing the integrator, truncating on an exception or a non-finite state, the horizon) and
// the integrator factory.
#pragma once

#include <memory>
#include <string>

#include "dynamics/choice.h"
#include "dynamics/environment.h"

namespace SimTK {
class Integrator;
class MultibodySystem;
class State;
}  // namespace SimTK

namespace skillspace::dynamics {

// The integrators of env.integrator: semi-explicit-euler takes fixed steps of `physics_step`; rk-merson,
// rk3 and cpodes (BDF, Newton) are error-controlled at `accuracy` with steps of at most `physics_step`.
enum class Integrator { kSemiExplicitEuler, kRkMerson, kRk3, kCpodes };
SKILLSPACE_CHOICES(Integrator, {Integrator::kSemiExplicitEuler, "semi-explicit-euler"},
                   {Integrator::kRkMerson, "rk-merson"}, {Integrator::kRk3, "rk3"}, {Integrator::kCpodes, "cpodes"})

std::unique_ptr<SimTK::Integrator> makeIntegrator(SimTK::MultibodySystem& system, Integrator integrator,
                                                  double accuracy, double physics_step);

// An Environment whose episode a Simbody integrator advances. It owns the spec, the counters and the
// episode's bookkeeping; a subclass supplies its model as a Simulation. step(action):
//   1. an action of the wrong size throws std::invalid_argument;
//   2. a failed episode stays truncated ("simulation-error", zero observation, nothing counted);
//   3. the action is clipped to [spec.action_low, spec.action_high], NaN to 0; a step with a clipped
//      component counts once in clipped_steps, every step in steps;
//   4. Simulation::applyAction writes it into the integrator's advanced state; the integrator is
//      reinitialized at Stage::Dynamics (docs/DESIGN.md: CPodes fails without it) and
//      Simulation::advanceTo integrates one control period;
//   5. Simulation::observe; a NaN or Inf in the observation truncates ("non-finite-state"), and so does an entry
//      beyond ±kMaxAbsObservation ("state-out-of-bounds": a diverging integration, whose states reach 1e26
//      before Simbody throws, would otherwise reach the learner as finite data and overflow its float networks);
//   6. Simulation::finishStep computes the reward;
//   7. the horizon truncates ("horizon").
// A std::exception from the reinitialization, advanceTo or finishStep truncates ("simulation-error", its
// message in getLastError()). The failures are counted (simulation_errors; non_finite_states, out of bounds too), return a
// zero observation and set isFailed() until the next episode begins.
// No physical quantity of the scenes comes near it: positions are metres, rates at most a few hundred rad/s.
constexpr double kMaxAbsObservation = 1e4;

class SimbodyEnvironment : public Environment {
 public:
  SimbodyEnvironment(const SimbodyEnvironment&) = delete;
  SimbodyEnvironment& operator=(const SimbodyEnvironment&) = delete;

  const EnvSpec& spec() const final;
  StepResult step(const Eigen::VectorXd& action) final;
  const EnvCounters& counters() const final;
  int task() const final;

  // True after a step truncated by a Simbody exception or a non-finite state, until the next reset: the
  // state may hold NaN or a half-taken step.
  bool isFailed() const;
  const std::string& getLastError() const;  // the last Simbody exception's message ("" if none)

 protected:
  // The model a subclass steps (its Impl derives from this). `task` is the episode's task id.
  class Simulation {
   public:
    virtual ~Simulation() = default;
    virtual SimTK::Integrator& updIntegrator() = 0;
    // Writes the clipped action (forces, torques) into s, the integrator's advanced state.
    virtual void applyAction(SimTK::State& s, const Eigen::VectorXd& action) = 0;
    // Integrates to t_end.
    virtual void advanceTo(double t_end) = 0;
    virtual Eigen::VectorXd observe(int task) const = 0;
    // After a finite observation r.observation: sets r.reward (and may change the observation or the model).
    virtual void finishStep(int task, StepResult& r) = 0;
  };

  // `class_name` begins the messages of the exceptions step() and checkTask() throw.
  explicit SimbodyEnvironment(std::string class_name);
  ~SimbodyEnvironment() override;
  // Once, in the subclass's constructor; `simulation` must outlive every step().
  void setSimulation(Simulation& simulation, EnvSpec spec);
  // Throws std::invalid_argument for a task outside [0, spec().task_count).
  void checkTask(int task) const;
  // Once the episode's first state is set: its task, step count 0, not failed; counted in episodes.
  void beginEpisode(int task);

 private:
  StepResult failEpisode(std::int64_t& counter, const char* reason);

  std::string class_name_;
  Simulation* simulation_ = nullptr;
  EnvSpec spec_;
  EnvCounters counters_;
  Eigen::VectorXd action_;  // the clipped action (sized once: step allocates nothing for it)
  int task_ = 0;
  int step_count_ = 0;
  bool failed_ = false;
  std::string last_error_;
};

}  // namespace skillspace::dynamics
