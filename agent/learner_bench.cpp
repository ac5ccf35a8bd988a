// Learner update benchmark (see learner_bench.h). Speed is measured here, never asserted in tests.
#include "agent/learner_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>
#include <stdexcept>
#include <string>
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

struct Shape {
  int tasks, sequences, length, samples;
};

// The default set, or SKILLSPACE_LEARNER_BENCH="T:BxN:M T:BxN:M ..." (e.g. "4:32x8:1 16:32x16:1").
std::vector<Shape> shapes() {
  std::vector<Shape> s;
  const char* env = std::getenv("SKILLSPACE_LEARNER_BENCH");
  if (env == nullptr || *env == '\0') {
    for (int T : {2, 4})
      for (int N : {8, 1})
        for (int M : {1, 4}) s.push_back({T, 32, N, M});
    return s;
  }
  std::istringstream in(env);
  std::string item;
  while (in >> item) {
    Shape x{};
    char c1 = 0, c2 = 0, c3 = 0;
    std::istringstream one(item);
    if (!(one >> x.tasks >> c1 >> x.sequences >> c2 >> x.length >> c3 >> x.samples) || c1 != ':' || c2 != 'x' ||
        c3 != ':' || x.tasks < 1 || x.sequences < 1 || x.length < 1 || x.samples < 1)
      throw std::invalid_argument("SKILLSPACE_LEARNER_BENCH: expected items T:BxN:M (e.g. 4:32x8:1), got \"" + item +
                                  "\"");
    s.push_back(x);
  }
  return s;
}
}  // namespace

void benchLearner(bool csv, std::ostream& out, int updates) {
  updates = std::max(updates, 200);
  if (csv) out << "benchmark,tasks,sequences,sequence_length,action_samples,median_us,gflops\n";
  else out << "learner update, paper sizes (obs 34, action 9, z 3, H 3), median of " << updates << " updates\n";
  for (const Shape& shape : shapes()) {
    const int T = shape.tasks, B = shape.sequences, N = shape.length, M = shape.samples;
    dynamics::EnvSpec spec;
    spec.observation_size = 34;
    spec.action_size = 9;
    spec.action_low = Eigen::VectorXd::Constant(9, -1);
    spec.action_high = Eigen::VectorXd::Constant(9, 1);
    spec.task_count = T;
    spec.horizon = 100;
    LearnerConfig c;
    c.batch_size = B;
    c.retrace.sequence_length = N;
    c.retrace.action_samples = M;
    SkillLearner learner(spec, c, 1);
    ReplayBuffer replay(34, 9, 3);
    Rng rng(2);
    std::normal_distribution<float> n(0, 1);
    for (int e = 0; e < std::max(20, 2 * T); ++e) {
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
    std::vector<double> full, full_cpu, noise_t, critic, actor, inference, apply;
    for (int i = 0; i < updates + 20; ++i) {
      replay.sample(B, N, 3, rng, batch);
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
      noise_t.push_back(us(t0, t1));
      critic.push_back(us(t1, t2));
      actor.push_back(us(t2, t3));
      inference.push_back(us(t3, t4));
      apply.push_back(us(t4, t5));
    }
    // matmul FLOPs per part (SkillLearner::updateFlops, agent/README.md "Performance"); parts without
    // products (noise, Adam) get no GFLOP/s (an empty cell)
    const UpdateFlops flops = learner.updateFlops(B * N);
    auto row = [&](const char* name, double t, double part_flops) {
      const bool counted = part_flops > 0;
      const double gf = part_flops / (t * 1e3);
      if (csv) {
        out << name << "," << T << "," << B << "," << N << "," << M << "," << t << ",";
        if (counted) out << gf;
        out << "\n";
      } else {
        char buf[200];
        char rate[40] = "";
        if (counted) std::snprintf(rate, sizeof rate, "%6.1f GFLOP/s", gf);
        std::snprintf(buf, sizeof buf, "  T=%d %dx%d M=%d %-12s %9.1f us %s\n", T, B, N, M, name, t, rate);
        out << buf;
      }
    };
    row("full_update", median(full), flops.total());
    if (!csv) row("full_cpu", median(full_cpu), flops.total());
    row("noise", median(noise_t), 0);
    row("critic", median(critic), flops.critic);
    row("actor", median(actor), flops.actor);
    row("inference", median(inference), flops.inference);
    row("apply", median(apply), 0);
  }
}

}  // namespace skillspace::agent
