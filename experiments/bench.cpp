#include "experiments/bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>

#include "agent/learner_bench.h"
#include "dynamics/bench_dynamics.h"
#include "dynamics/point_mass.h"
#include "experiments/config_io.h"
#include "reports/csv.h"

namespace skillspace::experiments {

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Point mass: control steps per second with random forces, and the reset time.
void benchPointMass(const BenchOptions& o, std::ostream& out) {
  if (o.csv) out << "scene,integrator,control_steps_per_s,reset_us\n";
  else out << "point mass (random forces, 0.1 s control period), median of " << o.repeats << " repeats\n";
  for (const dynamics::Integrator integrator : {dynamics::Integrator::kRkMerson, dynamics::Integrator::kSemiExplicitEuler}) {
    dynamics::PointMassConfig c;
    c.task_set = "four-directions";
    c.integrator = integrator;
    c.physics_step = integrator == dynamics::Integrator::kRkMerson ? 0.1 : 0.01;
    dynamics::PointMass env(c);
    Rng rng(1);
    std::uniform_real_distribution<double> u(-1, 1);
    Eigen::VectorXd a(2);
    std::vector<double> steps_per_s, reset_us;
    for (int rep = 0; rep < o.repeats; ++rep) {
      const int episodes = 200;
      double reset_time = 0;
      long steps = 0;
      const auto t0 = Clock::now();
      for (int e = 0; e < episodes; ++e) {
        const auto r0 = Clock::now();
        env.reset(e % 4, rng);
        reset_time += std::chrono::duration<double>(Clock::now() - r0).count();
        for (int s = 0; s < c.horizon; ++s, ++steps) {
          a << u(rng), u(rng);
          env.step(a);
        }
      }
      const double total = std::chrono::duration<double>(Clock::now() - t0).count();
      steps_per_s.push_back(steps / (total - reset_time));
      reset_us.push_back(1e6 * reset_time / episodes);
    }
    if (o.csv) {
      out << "pointmass," << toString(integrator) << "," << reports::formatNumber(median(steps_per_s)) << ","
          << reports::formatNumber(median(reset_us)) << "\n";
    } else {
      char buf[256];
      std::snprintf(buf, sizeof buf, "  %-20s %10.0f control steps/s   reset %.1f us\n", toString(integrator),
                    median(steps_per_s), median(reset_us));
      out << buf;
    }
  }
}

// Manipulation scenes (dynamics/bench_dynamics.h): control steps per second at 20 Hz with random torques
// and a contact-heavy scripted motion, and the reset time.
void benchDynamics(const BenchOptions& o, std::ostream& out) {
  const auto rows = dynamics::runDynamicsBench();
  if (o.csv) {
    out << dynamics::formatDynamicsBenchCsv(rows);
    return;
  }
  out << "manipulation scenes, 20 Hz control\n";
  char buf[256];
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "  %-16s %-8s %8.0f control steps/s   reset %6.1f us   %5.1f internal steps/step\n",
                  r.scene.c_str(), r.motion.c_str(), r.control_steps_per_s, r.reset_us, r.internal_steps_per_control_step);
    out << buf;
  }
}

const std::map<std::string, std::function<void(const BenchOptions&, std::ostream&)>>& benches() {
  static const std::map<std::string, std::function<void(const BenchOptions&, std::ostream&)>> b = {
      {"pointmass", benchPointMass},
      {"dynamics", benchDynamics},
      {"learner", [](const BenchOptions& o, std::ostream& out) { agent::benchLearner(o.csv, out); }},
  };
  return b;
}

}  // namespace

std::vector<std::string> benchNames() {
  std::vector<std::string> n;
  for (const auto& [k, f] : benches()) n.push_back(k);
  return n;
}

void runBench(const std::string& name, const BenchOptions& options, std::ostream& out) {
  auto it = benches().find(name);
  if (it == benches().end()) {
    std::string known;
    for (const auto& n : benchNames()) known += (known.empty() ? "" : ", ") + n;
    throw ConfigError("unknown benchmark \"" + name + "\"; known: " + known);
  }
  it->second(options, out);
}

}  // namespace skillspace::experiments
