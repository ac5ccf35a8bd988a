// The paper's claims as data (experiments/claims.h): each claim's metric read from hand-written CSVs and
// its pass rule judged at both sides of its threshold.
#include "experiments/claims.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include "reports/atomic_file.h"

namespace fs = std::filesystem;
using namespace skillspace::experiments;

namespace {

fs::path freshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("skillspace_claims_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

const Claim& claim(const std::string& study, const std::string& variant, const std::string& words) {
  for (const Claim* c : claimsOf(study))
    if (c->variant == variant && c->claim.find(words) != std::string::npos) return *c;
  throw std::runtime_error("no claim " + study + "/" + variant + "/" + words);
}

// coverage.csv where seed s covers goals[s] of the four goals (fraction 0.5 each) and the rest 0.
void writeCoverage(const fs::path& d, const std::vector<int>& goals) {
  std::string csv = "study,variant,seed,goal,fraction\n";
  for (std::size_t s = 0; s < goals.size(); ++s) {
    for (int g = 0; g < 4; ++g)
      csv += "multigoal,bernoulli," + std::to_string(s) + "," + std::to_string(g) + "," + (g < goals[s] ? "0.5" : "0") + "\n";
    csv += "multigoal,bernoulli," + std::to_string(s) + ",-1,0\n";
  }
  skillspace::reports::writeFileAtomic(d / "coverage.csv", csv);
  skillspace::reports::writeFileAtomic(d / "config.toml", "study = \"multigoal\"\ncoverage_min_fraction = 0.1\n");
}

}  // namespace

TEST(Claims, EveryClaimHasItsWordsPaperValueRuleAndMetric) {
  std::set<std::string> studies;
  for (const auto& c : paperClaims()) {
    EXPECT_FALSE(c.claim.empty() || c.paper.empty() || c.rule.empty()) << c.claim;
    EXPECT_NE(c.judge, nullptr) << c.claim;
    studies.insert(c.study);
  }
  EXPECT_EQ(studies, (std::set<std::string>{"multigoal", "duplicate-tasks", "two-goal", "manipulation-transfer",
                                             "versatility"}));
  EXPECT_EQ(paperValue("multigoal", "bernoulli", "-"), "4 of 4");
  EXPECT_EQ(paperValue("multigoal", "no-such-variant", "-"), "-");
}

TEST(Claims, SeedLabelsSortAsNumbersAndOtherLabelsAfterThem) {
  const SeedOrder before;
  EXPECT_TRUE(before("2", "10"));
  EXPECT_FALSE(before("10", "2"));
  EXPECT_FALSE(before("10", "10"));
  EXPECT_TRUE(before("10", "a"));  // a whole number before any other label
  EXPECT_FALSE(before("a", "10"));
  EXPECT_TRUE(before("a", "b"));
  EXPECT_TRUE(before("-1", "0"));
  EXPECT_TRUE(before("7", "07") != before("07", "7"));  // two labels, one order
  const PerSeed<int> m = {{"10", 0}, {"9", 0}, {"1", 0}, {"seed", 0}, {"2", 0}};
  std::vector<std::string> keys;
  for (const auto& [k, v] : m) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"1", "2", "9", "10", "seed"}));
}

TEST(Claims, SubsetPassFractionJudgesEveryKSubsetOnce) {
  auto without0 = [](const std::vector<int>& s) { return std::find(s.begin(), s.end(), 0) == s.end(); };
  long long count = 0;
  EXPECT_DOUBLE_EQ(subsetPassFraction(6, 5, without0, &count), 1.0 / 6);  // only {1, ..., 5}
  EXPECT_EQ(count, 6);
  // C(19, 4) / C(20, 5) = 3876 / 15504 of the subsets hold seed 0, each subset seen once and in order
  std::set<std::vector<int>> seen;
  const double with0 = subsetPassFraction(20, 5, [&](const std::vector<int>& s) {
    EXPECT_TRUE(std::is_sorted(s.begin(), s.end()) && s.front() >= 0 && s.back() < 20);
    seen.insert(s);
    return !std::is_sorted(s.begin(), s.end()) || s.front() == 0;
  }, &count);
  EXPECT_EQ(count, 15504);
  EXPECT_EQ(seen.size(), 15504u);
  EXPECT_DOUBLE_EQ(with0, 3876.0 / 15504);
  EXPECT_TRUE(std::isnan(subsetPassFraction(5, 5, without0, &count)));  // no proper subset
  EXPECT_EQ(count, 0);
  EXPECT_TRUE(std::isnan(subsetPassFraction(60, 5, without0, &count, 1000000)));  // C(60, 5) = 5,461,512
}

TEST(Claims, MultigoalJudgesTheMedianOfTheGoalsCovered) {
  const fs::path d = freshDir("multigoal");
  const Claim& bernoulli = claim("multigoal", "bernoulli", "4 of 4");
  writeCoverage(d, {4, 4, 3});
  Evidence e = bernoulli.judge(d, bernoulli);
  EXPECT_TRUE(e.available && e.reproduced) << e.text;
  EXPECT_EQ(e.per_seed, (std::vector<double>{4, 4, 3}));
  writeCoverage(d, {4, 3, 3});
  e = bernoulli.judge(d, bernoulli);
  EXPECT_FALSE(e.reproduced) << e.text;
  EXPECT_EQ(e.text, "median 3 goals; per seed 4, 3, 3");
  // an even count: the mean of the middle two (3.5 < 4)
  writeCoverage(d, {4, 4, 3, 3});
  EXPECT_FALSE(bernoulli.judge(d, bernoulli).reproduced);
  // seeds listed in seed order, 10 and 11 after 9 (not after 1, as text would sort them)
  writeCoverage(d, {4, 3, 2, 1, 0, 1, 2, 3, 4, 3, 0, 2});
  EXPECT_EQ(bernoulli.judge(d, bernoulli).per_seed, (std::vector<double>{4, 3, 2, 1, 0, 1, 2, 3, 4, 3, 0, 2}));
  // one goal is singular
  writeCoverage(d, {2, 1, 1});
  EXPECT_EQ(bernoulli.judge(d, bernoulli).text, "median 1 goal; per seed 2, 1, 1");
  // more than 5 seeds: the 5-seed subsets judged by the same rule. Dropping a seed at 4 leaves median 0, dropping
  // one at 0 leaves median 4: 3 of the 6 pass, while the whole run (median 2) does not
  writeCoverage(d, {4, 4, 4, 0, 0, 0});
  e = bernoulli.judge(d, bernoulli);
  EXPECT_FALSE(e.reproduced);
  EXPECT_EQ(e.text, "median 2 goals; per seed 4, 4, 4, 0, 0, 0; 5-seed subsets passing: 50 % of 6");
  fs::remove_all(d);
}

TEST(Claims, DuplicateTasksNeedsTheSmallestInEverySeedAndTheRatioBound) {
  const fs::path d = freshDir("duplicate");
  const Claim& dup = claim("duplicate-tasks", "embedding", "KL");
  // seed -> (KL(t1‖t2), KL(t1‖t3), KL(t1‖t4)); an earlier update that must be ignored
  auto write = [&](const std::vector<std::array<double, 3>>& kl) {
    std::string csv = "study,variant,seed,update,task_i,task_j,kl\n";
    for (std::size_t s = 0; s < kl.size(); ++s) {
      for (int j = 1; j < 4; ++j) csv += "duplicate-tasks,embedding," + std::to_string(s) + ",100,0," + std::to_string(j) + ",0\n";
      for (int j = 1; j < 4; ++j)
        csv += "duplicate-tasks,embedding," + std::to_string(s) + ",200,0," + std::to_string(j) + "," + std::to_string(kl[s][j - 1]) + "\n";
    }
    skillspace::reports::writeFileAtomic(d / "kl.csv", csv);
  };
  write({{10, 0.5, 20}, {8, 0.2, 9}});
  EXPECT_TRUE(dup.judge(d, dup).reproduced) << dup.judge(d, dup).text;  // medians 0.35 vs 9: 0.039
  write({{10, 0.5, 20}, {8, 2.0, 9}});
  EXPECT_FALSE(dup.judge(d, dup).reproduced);  // smallest in both, but median 1.25 > 0.1 × 9
  write({{10, 0.5, 20}, {0.1, 0.2, 9}});
  EXPECT_FALSE(dup.judge(d, dup).reproduced);  // seed 1: KL(t1‖t3) is not the smallest
  // six seeds, seed 5 not the smallest: only the subset without it passes (ratios 0.05 against 10)
  write({{10, 0.5, 20}, {10, 0.5, 20}, {10, 0.5, 20}, {10, 0.5, 20}, {10, 0.5, 20}, {0.1, 0.5, 20}});
  const Evidence e = dup.judge(d, dup);
  EXPECT_FALSE(e.reproduced);
  EXPECT_NE(e.text.find("; 5-seed subsets passing: 17 % of 6"), std::string::npos) << e.text;
  fs::remove_all(d);
}

// returns.csv for duplicate-tasks: an earlier evaluation (every task at 0) and the final one, per seed the four
// tasks' returns; and a row of another variant that must be ignored.
void writeDuplicateReturns(const fs::path& d, const std::vector<std::array<double, 4>>& ret) {
  std::string csv = "study,variant,seed,env_steps,task,return_mean,return_std\n";
  for (std::size_t s = 0; s < ret.size(); ++s)
    for (int t = 0; t < 4; ++t) {
      csv += "duplicate-tasks,embedding," + std::to_string(s) + ",1000," + std::to_string(t) + ",0,0\n";
      csv += "duplicate-tasks,embedding," + std::to_string(s) + ",2000," + std::to_string(t) + "," + std::to_string(ret[s][t]) + ",1\n";
      csv += "duplicate-tasks,task-id," + std::to_string(s) + ",3000," + std::to_string(t) + ",99,1\n";
    }
  skillspace::reports::writeFileAtomic(d / "returns.csv", csv);
}

TEST(Claims, FinalReturnsPerTaskReadTheVariantsLastEvaluation) {
  const fs::path d = freshDir("final_returns");
  writeDuplicateReturns(d, {{{30, 20, 31, 25}}, {{1, 2, 3, 4}}});
  const auto all = finalReturnsPerTask(d);
  const auto& r = all.at("embedding");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r.at("0"), (std::map<int, double>{{0, 30}, {1, 20}, {2, 31}, {3, 25}}));
  EXPECT_EQ(r.at("1"), (std::map<int, double>{{0, 1}, {1, 2}, {2, 3}, {3, 4}}));
  EXPECT_EQ(all.at("task-id").at("1"), (std::map<int, double>{{0, 99}, {1, 99}, {2, 99}, {3, 99}}));
  fs::remove_all(d);
}

// Issue 10's three duplicate-tasks lines: the KL rule and every task's mean final return ≥ 15 over the seeds.
TEST(Claims, DuplicateLinesNeedTheKlRuleAndEveryTasksMeanReturn) {
  DuplicateKl kl;
  for (int s = 0; s < 6; ++s) {
    kl.seeds.push_back(std::to_string(s));
    kl.k13.push_back(0.5);
    kl.others.push_back(20);
  }
  std::vector<std::vector<double>> ret(6, std::vector<double>{30, 16, 30, 30});
  const std::vector<int> first5 = {0, 1, 2, 3, 4};
  EXPECT_TRUE(duplicateLinesHold(kl, ret, first5, 0.1, kDuplicateTaskReturnLine));
  EXPECT_FALSE(duplicateLinesHold(kl, ret, first5, 0.01, kDuplicateTaskReturnLine));  // ratio 0.025 > 0.01
  // seed 5's task 2 unlearned: its mean over any 5 seeds with it is (4 × 16 + 0) / 5 = 12.8 < 15, so only the
  // subset without seed 5 meets the lines; the KL rule alone holds on all 6
  ret[5][1] = 0;
  EXPECT_FALSE(duplicateLinesHold(kl, ret, {1, 2, 3, 4, 5}, 0.1, kDuplicateTaskReturnLine));
  EXPECT_TRUE(duplicateKlHolds(kl, {1, 2, 3, 4, 5}, 0.1));
  long long count = 0;
  EXPECT_DOUBLE_EQ(subsetPassFraction(6, 5, [&](const std::vector<int>& s) {
                     return duplicateLinesHold(kl, ret, s, 0.1, kDuplicateTaskReturnLine);
                   }, &count), 1.0 / 6);
  EXPECT_EQ(count, 6);
  // a mean of exactly 15 meets the line; a seed with its tasks missing fails it
  ret[5][1] = 11;  // (4 × 16 + 11) / 5 = 15
  EXPECT_TRUE(duplicateLinesHold(kl, ret, {1, 2, 3, 4, 5}, 0.1, kDuplicateTaskReturnLine));
  ret[5].clear();
  EXPECT_FALSE(duplicateLinesHold(kl, ret, {1, 2, 3, 4, 5}, 0.1, kDuplicateTaskReturnLine));
  EXPECT_FALSE(duplicateLinesHold(kl, ret, {5, 1, 2, 3, 4}, 0.1, kDuplicateTaskReturnLine));
}

TEST(Claims, TwoGoalNeedsLowerInFourOfFiveSeedsAndAPairedCiBelowZero) {
  const fs::path d = freshDir("two_goal");
  const Claim& scaled = claim("two-goal", "regularized", "σ_t");
  auto write = [&](const std::vector<double>& reg, const std::vector<double>& unreg) {
    std::string csv = "study,variant,seed,task,rollout,step,abs_error,abs_error_scaled\n";
    for (std::size_t s = 0; s < reg.size(); ++s) {
      csv += "two-goal,regularized," + std::to_string(s) + ",0,0,0,9," + std::to_string(reg[s]) + "\n";
      csv += "two-goal,unregularized," + std::to_string(s) + ",0,0,0,9," + std::to_string(unreg[s]) + "\n";
    }
    skillspace::reports::writeFileAtomic(d / "inference_error.csv", csv);
  };
  write({0.5, 0.4, 0.6, 0.5, 0.45}, {1.0, 1.1, 0.9, 1.0, 1.2});
  EXPECT_TRUE(scaled.judge(d, scaled).reproduced) << scaled.judge(d, scaled).text;
  write({0.5, 0.4, 0.6, 1.5, 1.45}, {1.0, 1.1, 0.9, 1.0, 1.2});
  EXPECT_FALSE(scaled.judge(d, scaled).reproduced);  // lower in 3 of 5
  // seven seeds, lower in 6 of 7 (the whole run passes: −0.386 [−0.666, −0.106]). The 6 subsets of 5 without
  // seed 3 are lower in 5 of 5 and pass; the 15 with it (differences −0.5 four times and +0.3) have a CI up to
  // +0.104 and fail
  write({0.5, 0.5, 0.5, 1.3, 0.5, 0.5, 0.5}, {1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0});
  const Evidence e = scaled.judge(d, scaled);
  EXPECT_TRUE(e.reproduced) << e.text;
  EXPECT_NE(e.text.find("; 5-seed subsets passing: 29 % of 21"), std::string::npos) << e.text;
  // the raw-units claim reads the other column (equal there: never lower)
  const Claim& raw = claim("two-goal", "regularized", "raw");
  EXPECT_FALSE(raw.judge(d, raw).reproduced);
  fs::remove_all(d);
}

// codeEndGoals: each rollout's last position (its largest t, whatever the row order) assigned to the goal whose
// region holds it, counted per seed and code; other variants' rows are ignored.
TEST(Claims, CodeEndGoalsCountsWhereEachCodesRolloutsEnd) {
  const fs::path d = freshDir("codes");
  std::string csv = "study,variant,seed,task,rollout,z0,z1,t,x,y\n";
  auto rollout = [&](const std::string& variant, int seed, int r, const std::string& z, double x, double y) {
    csv += "multigoal," + variant + "," + std::to_string(seed) + ",0," + std::to_string(r) + "," + z + ",1,0.5,0.5\n";
    csv += "multigoal," + variant + "," + std::to_string(seed) + ",0," + std::to_string(r) + "," + z + ",0,0,0\n";
    csv += "multigoal," + variant + "," + std::to_string(seed) + ",0," + std::to_string(r) + "," + z + ",2," +
           std::to_string(x) + "," + std::to_string(y) + "\n";
  };
  rollout("bernoulli", 0, 0, "0,0", 0.8, 0.1);    // goal 0
  rollout("bernoulli", 0, 1, "0,1", 0.75, -0.1);  // goal 0 too: (0,0) and (0,1) share it
  rollout("bernoulli", 0, 2, "1,1", 0.0, 0.8);    // goal 1
  rollout("bernoulli", 0, 3, "1,1", 1.5, 1.5);    // none
  rollout("bernoulli", 1, 0, "1,0", -0.8, 0.0);   // goal 2
  rollout("gaussian", 0, 4, "0.3,-1.2", 0.8, 0.0);
  skillspace::reports::writeFileAtomic(d / "trajectories.csv", csv);
  std::vector<skillspace::analysis::GoalRegion> goals = {{0.8, 0.0, 0.3}, {0.0, 0.8, 0.3}, {-0.8, 0.0, 0.3}, {0.0, -0.8, 0.3}};
  const auto ends = codeEndGoals(d, "bernoulli", goals);
  ASSERT_EQ(ends.size(), 2u);
  EXPECT_EQ(ends.at("0").at("0,0"), (std::map<int, int>{{0, 1}}));
  EXPECT_EQ(ends.at("0").at("0,1"), (std::map<int, int>{{0, 1}}));
  EXPECT_EQ(ends.at("0").at("1,1"), (std::map<int, int>{{1, 1}, {-1, 1}}));
  EXPECT_EQ(ends.at("1").at("1,0"), (std::map<int, int>{{2, 1}}));
  EXPECT_EQ(ends.at("0").size(), 3u);
  // With a smaller radius the first rollout's end (0.1 m from goal 0) is in none.
  for (auto& g : goals) g.radius = 0.05;
  EXPECT_EQ(codeEndGoals(d, "bernoulli", goals).at("0").at("0,0"), (std::map<int, int>{{-1, 1}}));
  fs::remove_all(d);
}
