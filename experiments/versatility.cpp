#include "experiments/versatility.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <random>
#include <set>
#include <sstream>

#include "agent/transfer.h"
#include "analysis/aggregate.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/figures.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

void VersatilityConfig::validate() const {
  if (seeds.empty()) throw std::invalid_argument("seeds must hold at least one seed, got []");
  if (variants.empty()) throw std::invalid_argument("variants must name at least one of \"embedding\", \"no-kl\", got []");
  for (const auto v : variants)
    if (v != agent::Variant::kEmbedding && v != agent::Variant::kNoKl)
      throw std::invalid_argument(std::string("variants: \"") + toString(v) +
                                  "\" has no z to draw from p(z|t); use \"embedding\" and \"no-kl\"");
  if (block_start.size() != 2)
    throw std::invalid_argument("block_start must be [x, y] in m, got " + std::to_string(block_start.size()) + " numbers");
  checkTaskSetUnset(env);
  if (pretrain_dir.empty()) pretrain.check(env, {ManipulationPair::kLWall}, variants, "pretrain.");
}

std::vector<PretrainJob> VersatilityConfig::pretrainJobs(const std::vector<int>& run_seeds) const {
  std::vector<PretrainJob> jobs;
  for (int seed : run_seeds)
    for (const auto v : variants) jobs.push_back({ManipulationPair::kLWall, v, seed});
  return jobs;
}

std::uint64_t versatilityEpisodeSeed(int seed, int rollout) { return finalEpisodeSeed(seed, 1000, rollout); }

double meanPairwiseDistance(const std::vector<Eigen::Vector2d>& p) {
  double sum = 0;
  long long n = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j, ++n) sum += (p[i] - p[j]).norm();
  return n ? sum / n : 0.0;
}

double convexHullArea(std::vector<Eigen::Vector2d> p) {
  // Andrew's monotone chain, then the shoelace formula.
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return 0.0;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  double area = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    const auto& a = h[i];
    const auto& b = h[(i + 1) % h.size()];
    area += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::fabs(area);
}

const CsvSchema& versatilitySchema() {
  static const CsvSchema schema = {
      {"versatility_rollouts.csv", {"study", "variant", "seed", "rollout", "dx", "dy", "lifted", "moved", "failed"}},
      {"versatility_trajectories.csv", {"study", "variant", "seed", "rollout", "step", "x", "y", "height", "lifted"}}};
  return schema;
}

namespace {

double num(const std::string& s) { return std::stod(s); }

// The height of the block's lowest corner above the floor plane z = 0, from the observation (centre and
// quaternion w, x, y, z): c_z − h (|R_20| + |R_21| + |R_22|).
double blockBottom(const Eigen::VectorXd& obs, double half) {
  const int q = dynamics::kObsBlockQuaternion;
  const double w = obs[q], x = obs[q + 1], y = obs[q + 2], z = obs[q + 3];
  const double r20 = 2 * (x * z - w * y), r21 = 2 * (y * z + w * x), r22 = 1 - 2 * (x * x + y * y);
  return obs[dynamics::kObsBlockPosition + 2] - half * (std::fabs(r20) + std::fabs(r21) + std::fabs(r22));
}

struct SeedNumbers {
  double pairwise = 0, hull = 0, lift = 0, moved = 0, failed = 0;
};
// variant -> seed -> the four numbers, from versatility_rollouts.csv
std::map<std::string, std::map<int, SeedNumbers>> readNumbers(const fs::path& dir) {
  const auto t = reports::readCsvChecked(dir / "versatility_rollouts.csv", versatilitySchema()[0].second, {"study", "variant"});
  const auto cv = t.column("variant"), cs = t.column("seed"), cx = t.column("dx"), cy = t.column("dy"),
             cl = t.column("lifted"), cm = t.column("moved"), cf = t.column("failed");
  std::map<std::string, std::map<int, std::vector<const std::vector<std::string>*>>> rows;
  for (const auto& r : t.rows) rows[r[cv]][int(num(r[cs]))].push_back(&r);
  std::map<std::string, std::map<int, SeedNumbers>> out;
  for (const auto& [variant, seeds] : rows)
    for (const auto& [seed, rs] : seeds) {
      std::vector<Eigen::Vector2d> d;
      SeedNumbers n;
      for (const auto* r : rs) {
        d.emplace_back(num((*r)[cx]), num((*r)[cy]));
        n.lift += num((*r)[cl]) / rs.size();
        n.moved += num((*r)[cm]) / rs.size();
        n.failed += num((*r)[cf]) / rs.size();
      }
      n.pairwise = meanPairwiseDistance(d);
      n.hull = convexHullArea(d);
      out[variant][seed] = n;
    }
  return out;
}

std::string join(const std::vector<double>& x, int precision) {
  std::ostringstream s;
  char buf[64];
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.*f", precision, x[i]);
    s << (i ? ", " : "") << buf;
  }
  return s.str();
}

using Pick = double (*)(const SeedNumbers&);
const std::vector<std::pair<std::string, Pick>>& quantities() {
  static const std::vector<std::pair<std::string, Pick>> q = {
      {"mean pairwise distance (m)", [](const SeedNumbers& n) { return n.pairwise; }},
      {"convex-hull area (m²)", [](const SeedNumbers& n) { return n.hull; }},
      {"lift fraction", [](const SeedNumbers& n) { return n.lift; }},
      {"moved fraction", [](const SeedNumbers& n) { return n.moved; }},
      {"failed fraction (a simulation error ended the rollout, at its last state)",
       [](const SeedNumbers& n) { return n.failed; }}};
  return q;
}

// embedding − no-kl per seed both ran.
std::vector<double> pairedDifference(const std::map<std::string, std::map<int, SeedNumbers>>& n, Pick pick) {
  std::vector<double> d;
  if (!n.count("embedding") || !n.count("no-kl")) return d;
  for (const auto& [seed, e] : n.at("embedding"))
    if (n.at("no-kl").count(seed)) d.push_back(pick(e) - pick(n.at("no-kl").at(seed)));
  return d;
}

}  // namespace

Evidence judgeVersatility(const fs::path& dir, const Claim&) {
  Evidence e;
  const auto n = readNumbers(dir);
  const auto dp = pairedDifference(n, quantities()[0].second), dh = pairedDifference(n, quantities()[1].second);
  if (dp.empty()) return e;
  e.available = true;
  e.per_seed = dp;
  int above = 0;
  for (std::size_t i = 0; i < dp.size(); ++i) above += dp[i] > 0 && dh[i] > 0;
  const auto ap = analysis::aggregate(dp), ah = analysis::aggregate(dh);
  const bool ci_ok = dp.size() < 2 || (ap.ci95_low > 0 && ah.ci95_low > 0);
  e.reproduced = above == int(dp.size()) && ci_ok;
  std::ostringstream s;
  s << "embedding − no-kl: pairwise distance " << fmtMeanCi(dp, 4) << " m, hull area " << fmtMeanCi(dh, 5)
    << " m²; both above 0 in " << above << " of " << dp.size() << " seeds";
  e.text = s.str();
  return e;
}

namespace {

class Versatility final : public PretrainedStudy<VersatilityConfig> {
 public:
  std::string name() const override { return "versatility"; }
  std::string description() const override {
    return "section 6.2, Fig. 3 right: block trajectories in push-to-goal with z from the marginal, embedding vs no-kl";
  }

  std::int64_t estimateMemoryBytes(int jobs) const override {
    const auto& c = config_;
    const dynamics::SceneConfig e = sceneFor(c.env, pretrainTaskSet(ManipulationPair::kLWall));
    const std::int64_t units = std::int64_t(c.seeds.size() * c.variants.size());
    const std::int64_t at_once = std::max<std::int64_t>(1, std::min<std::int64_t>(jobs, units));
    const double total = (c.pretrain_dir.empty() ? double(c.pretrain.unitBytes(e)) * double(at_once) : 0.0) +
                         double(c.pretrain.keptBytes(e)) * double(units);
    return total > 9e18 ? INT64_MAX : static_cast<std::int64_t>(total);
  }

  // Units: the pre-trainings (when pretrain_dir is ""), then "rollouts-<variant>-seed<s>" (not checkpointed:
  // seconds).
  void run(RunContext& ctx) override {
    const auto& c = config_;
    std::vector<agent::Variant> variant_of;
    std::vector<UnitSpec> own;
    for (int seed : ctx.seeds)
      for (const auto v : c.variants) {
        variant_of.push_back(v);
        own.push_back({std::string("rollouts-") + toString(v) + "-seed" + std::to_string(seed), seed,
                       std::int64_t(c.rollouts) * c.env.horizon});
      }
    runAfterPretraining(ctx, versatilitySchema(), own, [&](Unit& unit, std::size_t k, const Pretraining& pre) {
      rolloutUnit(variant_of.at(k), pre.learner({ManipulationPair::kLWall, variant_of.at(k), unit.seed()}), unit);
    });
  }

  std::vector<std::string> report(const fs::path& dir, std::ostream&) override;

 private:
  void rolloutUnit(agent::Variant v, const agent::SkillLearner& learner, Unit& unit) const {
    const auto& c = config_;
    dynamics::ManipulationScene env(sceneFor(c.env, pretrainTaskSet(ManipulationPair::kLWall)));
    const int task = 0;  // push-to-goal, the pair's first task
    if (env.getTask(task).scene != "push-to-goal")
      throw std::logic_error("versatility: task 0 of pretrain-l-wall is " + env.getTask(task).scene);
    const double half = c.env.block_half, rest_bottom = env.getTask(task).start[2] - half;
    const SimTK::Vec3 start(c.block_start[0], c.block_start[1], env.getTask(task).start[2]);
    agent::FrozenSkill skill(learner);
    const std::string variant = toString(v);
    const long long seed = unit.seed();
    UnitRows& out = unit.rows();
    const int T = learner.taskCount();
    for (int r = 0; r < c.rollouts; ++r) {
      Rng rng(versatilityEpisodeSeed(unit.seed(), r));
      Eigen::VectorXd obs = env.resetTo(task, dynamics::getHomePose(), SimTK::Transform(start));
      Eigen::VectorXf z;
      bool lifted_ever = false, failed = false;
      auto record = [&](int step) {
        const double height = blockBottom(obs, half) - rest_bottom;
        const bool lifted = height > c.lift_height;
        lifted_ever = lifted_ever || lifted;
        out.row("versatility_trajectories.csv",
                {name(), variant, seed, (long long)r, (long long)step, obs[dynamics::kObsBlockPosition],
                 obs[dynamics::kObsBlockPosition + 1], height, (long long)lifted});
      };
      record(0);
      for (int step = 0; step < env.spec().horizon; ++step) {
        if (step % c.resample_period == 0) {  // z from the marginal: t uniform, then z ~ p(z|t)
          const int t = std::uniform_int_distribution<int>(0, T - 1)(rng);
          z = learner.sampleLatent(t, rng);
        }
        const dynamics::StepResult res = env.step(skill.act(obs, z, rng, c.mean_action));
        if (isFailureObservation(res.observation)) {  // a simulation error: the rollout ends where it was
          failed = true;
          break;
        }
        obs = res.observation;
        record(step + 1);
        if (res.truncated || res.terminal) break;
      }
      const double dx = obs[dynamics::kObsBlockPosition] - start[0], dy = obs[dynamics::kObsBlockPosition + 1] - start[1];
      out.row("versatility_rollouts.csv", {name(), variant, seed, (long long)r, dx, dy, (long long)lifted_ever,
                                           (long long)(std::hypot(dx, dy) > c.move_threshold), (long long)failed});
      unit.progress(std::int64_t(r + 1) * c.env.horizon);
    }
  }
};

std::vector<std::string> Versatility::report(const fs::path& dir, std::ostream&) {
  const auto c = readRunConfig<VersatilityConfig>(dir);
  reports::readCsvChecked(dir / "versatility_trajectories.csv", versatilitySchema()[1].second, {"study", "variant"});
  const auto n = readNumbers(dir);
  std::ostringstream md, csv;
  md << "# " << name() << "\n\n" << description() << ".\n\n"
     << "Generated by `skillspace report` from versatility_rollouts.csv (columns: reports/README.md). " << c.rollouts
     << " rollouts per variant and\npre-training seed, the block starting at (" << c.block_start[0] << ", " << c.block_start[1]
     << ") m, z redrawn from the marginal every " << c.resample_period << " steps, the same episode seeds\nfor both "
     << "variants. Displacements from the start; lifted = the block's lowest point more than " << c.lift_height
     << " m above its rest\nheight; moved = displaced more than " << c.move_threshold << " m. Means over seeds with the "
     << "95 % CI (Student's t; none with one seed).\n\n"
     << "| quantity | embedding | no-kl | paired difference embedding − no-kl | per seed | n |\n|---|---|---|---|---|---|\n";
  csv << "variant,seed,mean_pairwise_distance,hull_area,lift_fraction,moved_fraction,failed_fraction\n";
  for (const auto& [variant, seeds] : n)
    for (const auto& [seed, s] : seeds)
      csv << reports::csvLine({variant, (long long)seed, s.pairwise, s.hull, s.lift, s.moved, s.failed});
  for (const auto& [label, pick] : quantities()) {
    std::map<std::string, std::vector<double>> per;
    for (const auto& [variant, seeds] : n)
      for (const auto& [seed, s] : seeds) per[variant].push_back(pick(s));
    const auto d = pairedDifference(n, pick);
    md << "| " << label << " | " << (per.count("embedding") ? fmtMeanCi(per["embedding"], 4) : "–") << " | "
       << (per.count("no-kl") ? fmtMeanCi(per["no-kl"], 4) : "–") << " | " << (d.empty() ? "–" : fmtMeanCi(d, 4)) << " | "
       << join(d, 4) << " | " << d.size() << " |\n";
  }
  md << "\n" << claimsTable(dir, name());
  reports::writeFileAtomic(dir / "summary.md", md.str());
  reports::writeFileAtomic(dir / "versatility.csv", csv.str());
  std::vector<std::string> written = {"summary.md", "versatility.csv"};
  // Fig. 3 right: the block's xy path per rollout (first seed), dots where it is lifted.
  const CsvSchema& schema = versatilitySchema();
  const std::string F = "versatility_trajectories.csv";
  auto col = [&](const char* column) { return std::to_string(csvColumn(schema, F, column)); };
  for (const auto v : c.variants) {
    const std::string variant = toString(v);
    const std::string sel = "strcol(" + col("variant") + ") eq '" + variant + "' && $" + col("seed") +
                            " == " + std::to_string(c.seeds.front());
    std::ostringstream g;
    g << "set size ratio -1\nset key off\nset termoption noenhanced\nset title 'versatility, " << variant << ": block xy, "
      << c.rollouts << " rollouts from one start, z from the marginal; dots: lifted; seed " << c.seeds.front() << "'\n"
      << "set xlabel 'x (m)'\nset ylabel 'y (m)'\n"
      << "set object 1 circle at " << c.block_start[0] << "," << c.block_start[1]
      << " size 0.01 fc rgb 'black' fs solid front\n"
      << "plot for [r=0:" << c.rollouts - 1 << "] '" << F << "' skip 1 using (" << sel << " && $" << col("rollout")
      << " == r ? $" << col("x") << " : 1/0):" << col("y") << " with lines lc r+1 lw 1, '" << F << "' skip 1 using (" << sel
      << " && $" << col("lifted") << " == 1 ? $" << col("x") << " : 1/0):" << col("y") << " with points pt 7 ps 0.5 lc rgb 'red'\n";
    for (const auto& f : reports::renderFigure(dir, "versatility_" + variant, g.str(), 700, 700)) written.push_back(f);
  }
  return written;
}

}  // namespace

std::unique_ptr<Study> makeVersatilityStudy() { return std::make_unique<Versatility>(); }

}  // namespace skillspace::experiments
