// Goal coverage (section 6.1, Fig. 2 left/middle): for K sampled z per task, which goal region each
// rollout ends in, and how many distinct goals are reached (Bernoulli: 4 of 4 in the paper, Gaussian: 2).
//
// Definition: a rollout *reaches* goal g when its final position lies inside goal g's region (distance to
// the centre ≤ radius); a rollout whose end lies in no region reaches none (-1). The fraction of goal g is
// (rollouts reaching g) / (all rollouts); a goal is *covered* when its fraction is at least
// `min_fraction` (default 0.05, so one stray rollout out of 20+ does not count as a discovered skill).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace skillspace::analysis {

struct GoalRegion {
  double x, y, radius;
};

int goalReached(const Eigen::Vector2d& final_position, const std::vector<GoalRegion>& goals);

struct Coverage {
  std::vector<double> fraction;  // per goal
  double none_fraction = 0;      // rollouts that end in no goal
  int distinct_goals = 0;        // goals with fraction ≥ min_fraction
};

Coverage calcCoverage(const std::vector<Eigen::Vector2d>& final_positions, const std::vector<GoalRegion>& goals,
                      double min_fraction = 0.05);

}  // namespace skillspace::analysis
