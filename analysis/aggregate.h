// Aggregation over seeds: mean, sample standard deviation and the 95 % confidence interval of the
// mean (Student's t with n − 1 degrees of freedom), per metric and step.
#pragma once

#include <vector>

namespace skillspace::analysis {

struct Aggregate {
  int n = 0;
  double mean = 0;
  double std = 0;        // sample standard deviation (n − 1); 0 when n < 2
  double ci95_low = 0;   // mean ∓ t_{0.975, n−1} std / √n; equal to the mean when n < 2
  double ci95_high = 0;
};

Aggregate aggregate(const std::vector<double>& values);
// The two-sided 97.5 % quantile of Student's t with `dof` degrees of freedom.
double studentT975(int dof);

}  // namespace skillspace::analysis
