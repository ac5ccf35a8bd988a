#include "experiments/claims.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <system_error>

#include "experiments/didactic.h"
#include "experiments/manipulation_transfer.h"
#include "experiments/versatility.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

double median(std::vector<double> x) {
  if (x.empty()) return NAN;
  std::sort(x.begin(), x.end());
  return x.size() % 2 ? x[x.size() / 2] : 0.5 * (x[x.size() / 2 - 1] + x[x.size() / 2]);
}

double subsetPassFraction(int n, int k, const std::function<bool(const std::vector<int>& seeds)>& passes,
                          long long* count, long long max_subsets) {
  if (count) *count = 0;
  if (k < 1 || k >= n) return NAN;
  long double total = 1;  // C(n, k), stopped once above the cap
  for (int i = 1; i <= k && total <= max_subsets; ++i) total = total * (n - k + i) / i;
  if (total > max_subsets + 0.5L) return NAN;
  std::vector<int> s(k);
  for (int i = 0; i < k; ++i) s[i] = i;
  long long judged = 0, passed = 0;
  while (true) {
    ++judged;
    passed += passes(s);
    int i = k - 1;  // the next subset in lexicographic order
    while (i >= 0 && s[i] == n - k + i) --i;
    if (i < 0) break;
    ++s[i];
    for (int j = i + 1; j < k; ++j) s[j] = s[j - 1] + 1;
  }
  if (count) *count = judged;
  return static_cast<double>(passed) / static_cast<double>(judged);
}

std::string fmtCi(const analysis::Aggregate& a, int precision) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.*f [%.*f, %.*f]", precision, a.mean, precision, a.ci95_low, precision, a.ci95_high);
  return buf;
}

std::string fmtMeanCi(const std::vector<double>& values, int precision) {
  std::vector<double> f;
  for (double v : values)
    if (std::isfinite(v)) f.push_back(v);
  if (f.empty()) return "–";
  const auto a = analysis::aggregate(f);
  if (a.n >= 2) return fmtCi(a, precision);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, a.mean);
  return buf;
}

namespace {

double num(const std::string& s) { return std::stod(s); }

std::string join(const std::vector<double>& x) {
  std::ostringstream s;
  for (std::size_t i = 0; i < x.size(); ++i) s << (i ? ", " : "") << x[i];
  return s.str();
}

std::vector<double> values(const PerSeed<double>& per_seed) {
  std::vector<double> x;
  for (const auto& [seed, v] : per_seed) x.push_back(v);
  return x;
}

// "; 5-seed subsets passing: 56 % of 15504" for a run of more than 5 seeds, "" otherwise.
std::string subsetText(int n, const std::function<bool(const std::vector<int>&)>& passes) {
  long long count = 0;
  const double f = subsetPassFraction(n, 5, passes, &count);
  if (!std::isfinite(f)) return "";
  char buf[96];
  std::snprintf(buf, sizeof buf, "; 5-seed subsets passing: %.0f %% of %lld", 100 * f, count);
  return buf;
}

template <class T>
std::vector<T> pick(const std::vector<T>& x, const std::vector<int>& seeds) {
  std::vector<T> r;
  for (int i : seeds) r.push_back(x[i]);
  return r;
}

DidacticConfig readDidacticConfig(const fs::path& dir, const std::string& study) {
  DidacticConfig c;
  c.study = study;
  try {
    readConfig(parseToml(reports::readFile(dir / "config.toml"), (dir / "config.toml").string()), c);
  } catch (const ConfigError& e) {
    throw std::runtime_error(e.what());
  }
  return c;
}

// multigoal: the median over seeds of the goals covered reaches the target.
Evidence judgeGoalsCovered(const fs::path& dir, const Claim& claim) {
  const DidacticConfig c = readDidacticConfig(dir, claim.study);
  Evidence e;
  e.per_seed = values(goalsCoveredPerSeed(dir, claim.variant, c.coverage_min_fraction));
  e.available = !e.per_seed.empty();
  const auto rule = [&](const std::vector<double>& goals) { return median(goals) >= claim.target; };
  const double med = median(e.per_seed);
  e.reproduced = e.available && rule(e.per_seed);
  std::ostringstream text;
  text << "median " << med << (med == 1 ? " goal" : " goals") << "; per seed " << join(e.per_seed)
       << subsetText(static_cast<int>(e.per_seed.size()),
                     [&](const std::vector<int>& s) { return rule(pick(e.per_seed, s)); });
  e.text = text.str();
  return e;
}

// duplicate-tasks: KL(t1‖t3) is the smallest of the three in every seed, and its median is at most
// target × the median of min(KL(t1‖t2), KL(t1‖t4)).
Evidence judgeDuplicateKl(const fs::path& dir, const Claim& claim) {
  const DuplicateKl kl = duplicateKl(dir);
  Evidence e;
  for (std::size_t i = 0; i < kl.k13.size(); ++i) e.per_seed.push_back(kl.others[i] > 0 ? kl.k13[i] / kl.others[i] : NAN);
  const int seeds = static_cast<int>(kl.k13.size());
  e.available = seeds > 0;
  const double ratio = median(kl.k13) / median(kl.others);
  const auto rule = [&](const std::vector<int>& s) { return duplicateKlHolds(kl, s, claim.target); };
  std::vector<int> all(seeds);
  for (int i = 0; i < seeds; ++i) all[i] = i;
  e.reproduced = e.available && rule(all);
  std::ostringstream text;
  text << "smallest in " << kl.smallest << " of " << seeds << " seeds; median ratio " << ratio
       << subsetText(seeds, rule);
  e.text = text.str();
  return e;
}

// two-goal: regularized − unregularized inference error, paired by seed, is negative in at least a target
// fraction of the seeds, with the paired 95 % CI below 0.
Evidence judgeInferenceError(const fs::path& dir, const std::string& column) {
  Evidence e;
  e.per_seed = pairedInferenceErrorDifference(dir, column);
  const auto lowerIn = [](const std::vector<double>& d) {  // seeds where the regularized error is the lower
    return static_cast<int>(std::count_if(d.begin(), d.end(), [](double v) { return v < 0; }));
  };
  const int lower = lowerIn(e.per_seed);
  e.available = !e.per_seed.empty();
  const auto a = analysis::aggregate(e.per_seed);
  std::ostringstream text;
  const auto rule = [&](const std::vector<double>& d) {
    const auto agg = analysis::aggregate(d);
    return !d.empty() && agg.n >= 2 && agg.ci95_high < 0 && 5 * lowerIn(d) >= 4 * int(d.size());
  };
  text << "lower in " << lower << " of " << e.per_seed.size() << " seeds; paired difference " << fmtCi(a)
       << subsetText(static_cast<int>(e.per_seed.size()),
                     [&](const std::vector<int>& s) { return rule(pick(e.per_seed, s)); });
  e.text = text.str();
  e.reproduced = e.available && rule(e.per_seed);
  return e;
}
Evidence judgeInferenceErrorScaled(const fs::path& dir, const Claim&) { return judgeInferenceError(dir, "abs_error_scaled"); }
Evidence judgeInferenceErrorRaw(const fs::path& dir, const Claim&) { return judgeInferenceError(dir, "abs_error"); }

}  // namespace

const std::vector<Claim>& paperClaims() {
  static const std::vector<Claim> claims = {
      {"multigoal", "bernoulli", "Bernoulli z covers 4 of 4 goals (Fig. 2 left)", "4 of 4",
       "the median over seeds of the goals covered is ≥ 4", 4, judgeGoalsCovered},
      {"multigoal", "gaussian", "Gaussian z covers 2 of 4 goals (Fig. 2 middle)", "2 of 4",
       "the median over seeds of the goals covered is ≥ 2", 2, judgeGoalsCovered},
      {"duplicate-tasks", "embedding", "KL(t1‖t3) ≈ 0 for the identical tasks 1 and 3 (Fig. 2 right)", "≈ 0 (identical tasks)",
       "KL(t1‖t3) is the smallest of the three in every seed, and its median ≤ 0.1 × the median of min(KL(t1‖t2), KL(t1‖t4))",
       0.1, judgeDuplicateKl},
      {"two-goal", "regularized", "lower inference error with the regularizer, in units of σ_t (Fig. 5)", "lower",
       "lower than unregularized in ≥ 80 % of seeds, paired 95 % CI of the difference below 0", 0.8,
       judgeInferenceErrorScaled},
      {"two-goal", "regularized", "lower inference error with the regularizer, raw units (Fig. 5)", "lower",
       "lower than unregularized in ≥ 80 % of seeds, paired 95 % CI of the difference below 0", 0.8,
       judgeInferenceErrorRaw},
      // section 6.2 (experiments/manipulation_transfer.cpp, experiments/versatility.cpp)
      {"manipulation-transfer", "embedding",
       "C5 spring-wall: the embedding learns faster early, no-kl reaches a similar asymptote (Fig. 4 left)",
       "embedding faster early; no-kl similar final",
       "mean return over the first half of the budget above no-kl's in every seed (paired); mean final success rates "
       "within 0.2",
       0.2, judgeSpringWallEarly},
      {"manipulation-transfer", "embedding", "C6 l-wall: only the embedding solves it reliably (Fig. 4 middle)",
       "only the embedding solves it",
       "embedding's final success rate ≥ 0.5 in every seed; no-kl's, task-id's and flat's below 0.5 in the mean", 0.5,
       judgeOnlyEmbeddingSolves},
      {"manipulation-transfer", "embedding", "C7 rail-push: only the embedding finds a working embedding (Fig. 4 right)",
       "only the embedding solves it",
       "embedding's final success rate ≥ 0.5 in every seed; no-kl's, task-id's and flat's below 0.5 in the mean", 0.5,
       judgeOnlyEmbeddingSolves},
      {"manipulation-transfer", "embedding", "C9: the embedding beats learning from scratch in data efficiency (Fig. 4)",
       "embedding above flat", "area under the return curve above flat's on every task, in every seed", 0,
       judgeEmbeddingBeatsFlat},
      {"versatility", "embedding",
       "C8: z with the inference network gives more versatile block trajectories (Fig. 3 right)", "more versatile",
       "mean pairwise distance and convex-hull area of the final block displacements above no-kl's in every seed, "
       "and the paired 95 % CI of both differences above 0 when there are ≥ 2 seeds",
       0, judgeVersatility},
  };
  return claims;
}

std::vector<const Claim*> claimsOf(const std::string& study) {
  std::vector<const Claim*> r;
  for (const auto& c : paperClaims())
    if (c.study == study) r.push_back(&c);
  return r;
}

std::string claimsTable(const fs::path& dir, const std::string& study) {
  std::ostringstream md;
  for (const Claim* claim : claimsOf(study)) {
    const Evidence e = claim->judge(dir, *claim);
    if (!e.available) continue;
    if (md.str().empty())
      md << "## The paper's claims, judged by their pass rules (experiments/claims.cpp)\n\n"
         << "| claim | paper | pass rule | ours | verdict |\n|---|---|---|---|---|\n";
    md << "| " << claim->claim << " | " << claim->paper << " | " << claim->rule << " | " << e.text << " | **"
       << (e.reproduced ? "reproduced" : "not reproduced") << "** |\n";
  }
  return md.str();
}

std::string paperValue(const std::string& study, const std::string& variant, const std::string& fallback) {
  for (const auto& c : paperClaims())
    if (c.study == study && c.variant == variant) return c.paper;
  return fallback;
}

bool SeedOrder::operator()(const std::string& a, const std::string& b) const {
  const auto whole = [](const std::string& s, long long& v) {
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    return !s.empty() && ec == std::errc() && end == s.data() + s.size();
  };
  long long x = 0, y = 0;
  const bool wa = whole(a, x), wb = whole(b, y);
  if (wa && wb) return x != y ? x < y : a < b;  // "7" and "07" stay two keys
  if (wa != wb) return wa;
  return a < b;
}

PerSeed<double> goalsCoveredPerSeed(const fs::path& dir, const std::string& variant, double min_fraction) {
  const auto cov = reports::readCsv(dir / "coverage.csv");
  const auto cv = cov.column("variant"), cs = cov.column("seed"), cg = cov.column("goal"), cf = cov.column("fraction");
  PerSeed<double> n;
  for (const auto& r : cov.rows) {
    if (r[cv] != variant) continue;
    double& k = n[r[cs]];  // a seed with no covered goal still gets its 0
    if (num(r[cg]) >= 0 && num(r[cf]) >= min_fraction) k += 1;
  }
  return n;
}

PerSeed<std::map<std::string, std::map<int, int>>> codeEndGoals(
    const fs::path& dir, const std::string& variant, const std::vector<analysis::GoalRegion>& goals) {
  const auto tr = reports::readCsv(dir / "trajectories.csv");
  const auto cv = tr.column("variant"), cs = tr.column("seed"), cr = tr.column("rollout"), ct = tr.column("t"),
             cx = tr.column("x"), cy = tr.column("y");
  std::vector<std::size_t> cz;
  for (std::size_t i = 0; i < tr.header.size(); ++i)
    if (tr.header[i].size() > 1 && tr.header[i][0] == 'z' && std::isdigit(static_cast<unsigned char>(tr.header[i][1])))
      cz.push_back(i);
  // (seed, rollout) -> the row of its last step
  std::map<std::pair<std::string, long long>, std::pair<double, std::size_t>> last;
  for (std::size_t k = 0; k < tr.rows.size(); ++k) {
    const auto& r = tr.rows[k];
    if (r[cv] != variant) continue;
    auto key = std::make_pair(r[cs], static_cast<long long>(num(r[cr])));
    const double t = num(r[ct]);
    auto it = last.find(key);
    if (it == last.end() || t > it->second.first) last[key] = {t, k};
  }
  PerSeed<std::map<std::string, std::map<int, int>>> out;
  for (const auto& [key, tk] : last) {
    const auto& r = tr.rows[tk.second];
    std::string code;
    for (std::size_t i = 0; i < cz.size(); ++i)
      code += (i ? "," : "") + std::to_string(static_cast<long long>(std::lround(num(r[cz[i]]))));
    ++out[key.first][code][analysis::goalReached(Eigen::Vector2d(num(r[cx]), num(r[cy])), goals)];
  }
  return out;
}

PerSeed<std::map<int, double>> finalKlFromFirstTask(const fs::path& dir) {
  const auto kl = reports::readCsv(dir / "kl.csv");
  const auto cs = kl.column("seed"), cu = kl.column("update"), ci = kl.column("task_i"), cj = kl.column("task_j"),
             ck = kl.column("kl");
  std::map<std::string, std::pair<double, std::map<int, double>>> last;  // seed -> (update, j -> KL(t1‖tj))
  for (const auto& r : kl.rows) {
    if (num(r[ci]) != 0) continue;
    auto& l = last[r[cs]];
    if (num(r[cu]) > l.first) l = {num(r[cu]), {}};
    if (num(r[cu]) == l.first) l.second[int(num(r[cj]))] = num(r[ck]);
  }
  PerSeed<std::map<int, double>> out;
  for (const auto& [seed, l] : last) out[seed] = l.second;
  return out;
}

DuplicateKl duplicateKl(const fs::path& dir) {
  DuplicateKl out;
  for (const auto& [seed, kl] : finalKlFromFirstTask(dir)) {
    if (!kl.count(1) || !kl.count(2) || !kl.count(3)) continue;
    out.seeds.push_back(seed);
    out.k13.push_back(kl.at(2));
    out.others.push_back(std::min(kl.at(1), kl.at(3)));
    out.smallest += out.k13.back() < out.others.back();
  }
  return out;
}

bool duplicateKlHolds(const DuplicateKl& kl, const std::vector<int>& s, double ratio_bound) {
  if (s.empty()) return false;
  for (int i : s)
    if (!(kl.k13[i] < kl.others[i])) return false;
  return median(pick(kl.k13, s)) <= ratio_bound * median(pick(kl.others, s));
}

std::map<std::string, PerSeed<std::map<int, double>>> finalReturnsPerTask(const fs::path& dir) {
  const auto ret = reports::readCsv(dir / "returns.csv");
  const auto cv = ret.column("variant"), cs = ret.column("seed"), ce = ret.column("env_steps"), ct = ret.column("task"),
             cr = ret.column("return_mean");
  // variant -> seed -> (env_steps, task -> return); a seed's first row starts it
  std::map<std::string, PerSeed<std::pair<double, std::map<int, double>>>> last;
  for (const auto& r : ret.rows) {
    auto& seeds = last[r[cv]];
    const double steps = num(r[ce]);
    auto it = seeds.find(r[cs]);
    if (it == seeds.end() || steps > it->second.first) it = seeds.insert_or_assign(r[cs], std::make_pair(steps, std::map<int, double>{})).first;
    if (steps == it->second.first) it->second.second[int(num(r[ct]))] = num(r[cr]);
  }
  std::map<std::string, PerSeed<std::map<int, double>>> out;
  for (const auto& [variant, seeds] : last)
    for (const auto& [seed, l] : seeds) out[variant][seed] = l.second;
  return out;
}

bool duplicateLinesHold(const DuplicateKl& kl, const std::vector<std::vector<double>>& returns,
                        const std::vector<int>& s, double ratio_bound, double return_line) {
  if (!duplicateKlHolds(kl, s, ratio_bound)) return false;
  const std::size_t tasks = returns[s.front()].size();
  for (std::size_t t = 0; t < tasks; ++t) {
    double sum = 0;
    for (int i : s) {
      if (returns[i].size() != tasks) return false;
      sum += returns[i][t];
    }
    if (!(sum / s.size() >= return_line)) return false;
  }
  return tasks > 0;
}

std::vector<double> pairedInferenceErrorDifference(const fs::path& dir, const std::string& column, const std::string& q) {
  const auto reg = meanInferenceErrorPerSeed(dir, "regularized", column, q);
  const auto unreg = meanInferenceErrorPerSeed(dir, "unregularized", column, q);
  std::vector<double> d;
  for (const auto& [seed, v] : reg)
    if (unreg.count(seed)) d.push_back(v - unreg.at(seed));
  return d;
}

PerSeed<double> meanInferenceErrorPerSeed(const fs::path& dir, const std::string& variant,
                                          const std::string& column, const std::string& q) {
  const auto ie = reports::readCsv(dir / (q.empty() ? "inference_error.csv" : "inference_probe.csv"));
  const auto cv = ie.column("variant"), cs = ie.column("seed"), ce = ie.column(column);
  const auto cq = q.empty() ? cv : ie.column("q");
  std::map<std::string, std::pair<double, int>> acc;
  for (const auto& r : ie.rows) {
    if (r[cv] != variant || (!q.empty() && r[cq] != q)) continue;
    auto& a = acc[r[cs]];
    a.first += num(r[ce]);
    a.second += 1;
  }
  PerSeed<double> out;
  for (const auto& [seed, a] : acc) out[seed] = a.first / a.second;
  return out;
}

}  // namespace skillspace::experiments
