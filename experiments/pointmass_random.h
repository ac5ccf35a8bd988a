// Study `pointmass-random`: uniformly random forces on each point-mass task set — the smoke test of
// the whole pipeline, and the measurement behind the default goal layout (how often random actions
// reach a rewarding goal).
#pragma once

#include <memory>

#include "dynamics/point_mass.h"
#include "experiments/study.h"

namespace skillspace::experiments {

struct PointMassRandomConfig {
  std::string study = "pointmass-random";
  std::vector<int> seeds = {0};
  int episodes = 200;  // per seed and task set; tasks cycle 0..T−1
  // The variants: each replaces env.task_set.
  std::vector<std::string> task_sets = {"multigoal", "duplicate", "two-goal", "four-directions", "diagonal", "sequence"};
  dynamics::PointMassConfig env;

  template <class V>
  void visit(V& v) {
    v.field("study", study, {"pointmass-random"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("episodes", episodes, 1, 10000000);
    v.field("task_sets", task_sets, {"multigoal", "duplicate", "two-goal", "four-directions", "diagonal", "sequence"});
    v.section("env", env);
  }
  void validate() const;
};

std::unique_ptr<Study> makePointMassRandomStudy();

}  // namespace skillspace::experiments
