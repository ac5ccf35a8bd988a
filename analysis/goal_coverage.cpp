#include "analysis/goal_coverage.h"

#include <cmath>

namespace skillspace::analysis {

int goalReached(const Eigen::Vector2d& p, const std::vector<GoalRegion>& goals) {
  for (std::size_t g = 0; g < goals.size(); ++g)
    if (std::hypot(p.x() - goals[g].x, p.y() - goals[g].y) <= goals[g].radius) return static_cast<int>(g);
  return -1;
}

Coverage calcCoverage(const std::vector<Eigen::Vector2d>& ends, const std::vector<GoalRegion>& goals,
                      double min_fraction) {
  Coverage c;
  c.fraction.assign(goals.size(), 0.0);
  if (ends.empty()) return c;
  for (const auto& p : ends) {
    const int g = goalReached(p, goals);
    if (g < 0) c.none_fraction += 1;
    else c.fraction[g] += 1;
  }
  const double n = static_cast<double>(ends.size());
  c.none_fraction /= n;
  for (double& f : c.fraction) {
    f /= n;
    if (f >= min_fraction) ++c.distinct_goals;
  }
  return c;
}

}  // namespace skillspace::analysis
