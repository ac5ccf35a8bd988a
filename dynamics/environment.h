// The Environment interface every scene implements (docs/DESIGN.md, "Layout"): an episodic MDP with a task id.
// reset(task, rng) starts an episode of task t; step(a) advances one control period and returns
// (observation, reward, terminal, truncated). A scene is built once; an episode's state lives in a
// SimTK::State, so reset never rebuilds the system.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

#include "dynamics/core.h"  // Rng

namespace skillspace {
namespace dynamics {

struct EnvSpec {
  std::string name;          // e.g. "pointmass/multigoal"
  int observation_size = 0;
  int action_size = 0;
  Eigen::VectorXd action_low;   // the environment clips actions to [action_low, action_high]
  Eigen::VectorXd action_high;
  int task_count = 1;        // T: task ids are 0..T-1
  int horizon = 0;           // control steps per episode; reaching it truncates the episode
  double control_period = 0; // seconds per step
};

struct StepResult {
  Eigen::VectorXd observation;
  double reward = 0.0;
  bool terminal = false;   // a true terminal: the value after it is zero
  bool truncated = false;  // time limit or numerical failure: the learner bootstraps
  std::string truncation_reason;  // "" | "horizon" | "simulation-error" | "non-finite-state" | "state-out-of-bounds"
};

// Counters a run reports: numerical trouble is counted, not fatal (docs/DESIGN.md, "Conventions").
struct EnvCounters {
  std::int64_t steps = 0;
  std::int64_t episodes = 0;
  std::int64_t clipped_steps = 0;       // steps where at least one action component was clipped
  std::int64_t simulation_errors = 0;   // episodes truncated by a Simbody exception
  std::int64_t non_finite_states = 0;   // episodes truncated by a NaN/Inf state or one beyond kMaxAbsObservation
};

class Environment {
 public:
  virtual ~Environment() = default;
  virtual const EnvSpec& spec() const = 0;
  // Starts an episode of task `task` in [0, spec().task_count); returns the first observation.
  virtual Eigen::VectorXd reset(int task, Rng& rng) = 0;
  // Applies `action` (clipped to the bounds and counted) for one control period.
  virtual StepResult step(const Eigen::VectorXd& action) = 0;
  // An independent copy with the same model, for another actor thread.
  virtual std::unique_ptr<Environment> clone() const = 0;
  virtual const EnvCounters& counters() const = 0;
  // The current task id (as given to reset).
  virtual int task() const = 0;
  // The reward step() would have paid task `task` on a step that ended in `next_observation`, for scenes whose
  // every task's reward is a function of the next observation alone: the replay's relabelling to another task
  // (replay.relabel_fraction, agent/skill_learner.h). Returns false, leaving `reward` alone, where it is not
  // (the default). Reads no episode state, so it may be called while another thread steps this environment.
  virtual bool taskReward(int task, const Eigen::Ref<const Eigen::VectorXd>& next_observation, double& reward) const {
    (void)task;
    (void)next_observation;
    (void)reward;
    return false;
  }
};

}  // namespace dynamics
}  // namespace skillspace
