#include "analysis/aggregate.h"

#include <cmath>

namespace skillspace::analysis {

double studentT975(int dof) {
  static const double table[] = {0,      12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060,
                                 2.2622, 2.2281,  2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098,
                                 2.1009, 2.0930,  2.0860, 2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555,
                                 2.0518, 2.0484,  2.0452, 2.0423};
  if (dof <= 0) return NAN;
  if (dof <= 30) return table[dof];
  // Cornish–Fisher expansion around the normal quantile for larger dof.
  const double z = 1.959963984540054, g1 = (z * z * z + z) / 4, g2 = (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / 96;
  return z + g1 / dof + g2 / (double(dof) * dof);
}

Aggregate aggregate(const std::vector<double>& v) {
  Aggregate a;
  a.n = static_cast<int>(v.size());
  if (a.n == 0) return a;
  double s = 0;
  for (double x : v) s += x;
  a.mean = s / a.n;
  a.ci95_low = a.ci95_high = a.mean;
  if (a.n < 2) return a;
  double ss = 0;
  for (double x : v) ss += (x - a.mean) * (x - a.mean);
  a.std = std::sqrt(ss / (a.n - 1));
  const double h = studentT975(a.n - 1) * a.std / std::sqrt(double(a.n));
  a.ci95_low = a.mean - h;
  a.ci95_high = a.mean + h;
  return a;
}

}  // namespace skillspace::analysis
