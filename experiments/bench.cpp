#include "experiments/bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <thread>

#include "agent/actor.h"
#include "agent/learner_bench.h"
#include "agent/trainer.h"
#include "dynamics/bench_dynamics.h"
#include "dynamics/point_mass.h"
#include "experiments/config_io.h"
#include "experiments/didactic.h"
#include "experiments/study.h"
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

// Acting against learning on the main job's heaviest study (multigoal, its shipped config, Bernoulli
// variant, seed 0): environment steps per second of the environment alone (random actions) and of 1 and 2
// actor threads acting alone with the trained policy (each its own Actor snapshot, environment clone and
// RNG, as the threaded Trainer's), and the deterministic Trainer's time per environment step for the
// first `steps` steps (acting and the updates the replay ratio allows).
// The actors' share of a run = (1 / one thread's steps per second) / the Trainer's time per step.
void benchActors(const BenchOptions& o, std::ostream& out) {
  DidacticConfig c;
  readConfig(parseToml(defaultConfigText("multigoal"), "experiments/configs/multigoal.toml"), c);
  agent::LearnerConfig lc = c.learnerFor(DidacticVariant::kBernoulli);
  dynamics::PointMass env(c.env);
  const std::int64_t steps = 8000;  // past the warm-up (1,000): 3,500 updates at replay ratio 0.5
  std::vector<double> train_us, act_rate[2];
  for (int rep = 0; rep < o.repeats; ++rep) {
    agent::Trainer trainer(env.spec(), lc, 0);
    const auto t0 = Clock::now();
    trainer.train(env, steps);
    train_us.push_back(1e6 * std::chrono::duration<double>(Clock::now() - t0).count() / double(steps));
    for (int threads = 1; threads <= 2; ++threads) {
      const int per_thread = 10000;
      std::vector<std::thread> pool;
      const auto a0 = Clock::now();
      for (int k = 0; k < threads; ++k)
        pool.emplace_back([&, k] {
          agent::Actor actor(trainer.learner());
          auto clone = env.clone();
          Rng rng(100 + k);
          for (int done = 0; done < per_thread;) done += actor.runEpisode(*clone, 0, rng).steps;
        });
      for (auto& t : pool) t.join();
      act_rate[threads - 1].push_back(threads * per_thread / std::chrono::duration<double>(Clock::now() - a0).count());
    }
  }
  std::vector<double> env_rate;  // the environment alone, uniform random actions in [-1, 1]
  for (int rep = 0; rep < o.repeats; ++rep) {
    Rng rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    Eigen::VectorXd a(env.spec().action_size);
    const int per_rep = 10000;
    const auto e0 = Clock::now();
    for (int done = 0; done < per_rep;) {
      env.reset(0, rng);
      for (int s = 0; s < c.env.horizon && done < per_rep; ++s, ++done) {
        for (Eigen::Index i = 0; i < a.size(); ++i) a[i] = u(rng);
        const dynamics::StepResult r = env.step(a);
        if (r.terminal || r.truncated) break;
      }
    }
    env_rate.push_back(per_rep / std::chrono::duration<double>(Clock::now() - e0).count());
  }
  const double one = median(act_rate[0]), two = median(act_rate[1]), per_step = median(train_us);
  const double env_alone = median(env_rate);
  const double share = 1e6 / one / per_step;
  if (o.csv) {
    out << "env_steps_per_s_random_actions,actor_steps_per_s_1_thread,actor_steps_per_s_2_threads,trainer_us_per_env_step,"
           "actor_share\n"
        << reports::formatNumber(env_alone) << "," << reports::formatNumber(one) << "," << reports::formatNumber(two) << ","
        << reports::formatNumber(per_step) << "," << reports::formatNumber(share) << "\n";
    return;
  }
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "multigoal (shipped config, bernoulli, seed 0), median of %d repeats\n"
                "  environment alone        %10.0f env steps/s (random actions)\n"
                "  actors alone, 1 thread   %10.0f env steps/s (%.1f us per step, policy and physics)\n"
                "  actors alone, 2 threads  %10.0f env steps/s (%.2fx one thread)\n"
                "  deterministic Trainer    %10.1f us per env step (first %lld steps: acting + %.1f updates per step)\n"
                "  acting's share of a run  %10.1f %%\n",
                o.repeats, env_alone, one, 1e6 / one, two, two / one, per_step, (long long)steps, lc.trainer.replay_ratio,
                100.0 * share);
  out << buf;
}

const std::map<std::string, std::function<void(const BenchOptions&, std::ostream&)>>& benches() {
  static const std::map<std::string, std::function<void(const BenchOptions&, std::ostream&)>> b = {
      {"actors", benchActors},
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
