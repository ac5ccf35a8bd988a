// Learner update benchmark (see learner_bench.h). Speed is measured here, never asserted in tests.
#include "agent/learner_bench.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <vector>

#include "agent/skill_learner.h"

namespace skillspace::agent {

namespace {
using Clock = std::chrono::steady_clock;
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double us(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::micro>(b - a).count(); }
// CPU time of the calling thread (µs): on a shared, loaded machine the wall time of a multi-ms update includes
// preemptions; the thread's CPU time does not.
double threadCpuUs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e6 * static_cast<double>(t.tv_sec) + 1e-3 * static_cast<double>(t.tv_nsec);
}
}  // namespace

void benchLearner(bool csv, std::ostream& out, int updates) {
  updates = std::max(updates, 200);
  if (csv) out << "benchmark,tasks,sequences,sequence_length,action_samples,median_us,gflops\n";
  else out << "learner update, paper sizes (obs 34, action 9, z 3, H 3), median of " << updates << " updates\n";
  for (int T : {2, 4})
    for (int N : {8, 1})
      for (int M : {1, 4}) {
        dynamics::EnvSpec spec;
        spec.observation_size = 34;
        spec.action_size = 9;
        spec.action_low = Eigen::VectorXd::Constant(9, -1);
        spec.action_high = Eigen::VectorXd::Constant(9, 1);
        spec.task_count = T;
        spec.horizon = 100;
        LearnerConfig c;
        c.retrace.sequence_length = N;
        c.retrace.action_samples = M;
        SkillLearner learner(spec, c, 1);
        ReplayBuffer replay(34, 9, 3);
        Rng rng(2);
        std::normal_distribution<float> n(0, 1);
        for (int e = 0; e < 20; ++e) {
          Episode ep;
          ep.task = e % T;
          ep.observations = Eigen::MatrixXf::NullaryExpr(34, 100, [&] { return n(rng); });
          ep.actions = Eigen::MatrixXf::NullaryExpr(9, 100, [&] { return n(rng); });
          ep.rewards = Eigen::VectorXf::NullaryExpr(100, [&] { return n(rng); });
          ep.log_b_u = Eigen::VectorXf::Constant(100, -5.0f);
          ep.z = Eigen::MatrixXf::NullaryExpr(3, 1, [&] { return n(rng); });
          ep.log_b_z = Eigen::VectorXf::Constant(1, -3.0f);
          ep.final_observation = Eigen::VectorXf::NullaryExpr(34, [&] { return n(rng); });
          replay.add(std::move(ep));
        }
        ReplayBatch batch;
        UpdateNoise<float> noise;
        std::vector<double> full, full_cpu, critic, actor, inference;
        for (int i = 0; i < updates + 20; ++i) {
          replay.sample(32, N, 3, rng, batch);
          const double c0 = threadCpuUs();
          const auto t0 = Clock::now();
          learner.drawNoise(batch, noise);
          UpdateStats s;
          const auto t1 = Clock::now();
          learner.computeTargetsAndCriticGradient(batch, noise, s);
          const auto t2 = Clock::now();
          learner.computeActorGradient(batch, noise, s);
          const auto t3 = Clock::now();
          learner.computeInferenceGradient(batch, s);
          const auto t4 = Clock::now();
          learner.applyGradients();
          const auto t5 = Clock::now();
          const double c5 = threadCpuUs();
          if (i < 20) continue;  // warm-up
          full.push_back(us(t0, t5));
          full_cpu.push_back(c5 - c0);
          critic.push_back(us(t1, t2));
          actor.push_back(us(t2, t3));
          inference.push_back(us(t3, t4));
        }
        const double flops = learner.updateFlops(32 * N);
        const double f = median(full);
        auto row = [&](const char* name, double t, double gf) {
          if (csv) {
            out << name << "," << T << ",32," << N << "," << M << "," << t << "," << gf << "\n";
          } else {
            char buf[200];
            std::snprintf(buf, sizeof buf, "  T=%d 32x%d M=%d %-12s %9.1f us %s\n", T, N, M, name, t,
                          gf > 0 ? (std::to_string(gf).substr(0, 5) + " GFLOP/s").c_str() : "");
            out << buf;
          }
        };
        row("full_update", f, flops / (f * 1e3));
        if (!csv) row("full_cpu", median(full_cpu), flops / (median(full_cpu) * 1e3));
        row("critic", median(critic), 0);
        row("actor", median(actor), 0);
        row("inference", median(inference), 0);
      }
}

}  // namespace skillspace::agent
