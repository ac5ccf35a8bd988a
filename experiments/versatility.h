// Study `versatility` (section 6.2, Fig. 3 right): are the skills learned with the inference network more
// versatile? The pretrain-l-wall learners (experiments/manipulation.h) of the variants embedding and no-kl act in
// the push-to-goal scene with the block at one fixed start (block_start, at rest; the arm in its home pose), the
// same for every rollout. Every resample_period steps a task t is drawn uniformly from the pair's two tasks and
// z ~ p(z|t) (a draw from the marginal p(z) = ½ Σ_t p(z|t)); the frozen policy follows it. Rollout r uses the
// episode seed versatilityEpisodeSeed(seed, r) for both variants. Per variant and pre-training seed, from the
// final block displacements d_r = (x, y)_final − block_start:
//   mean pairwise distance   mean over r < r' of |d_r − d_r'|
//   hull area                the area of the convex hull of the d_r (m²)
//   lift fraction            rollouts in which the block's lowest point rose above lift_height over its rest height
//   moved fraction           rollouts with |d_r| > move_threshold
// with the paired difference embedding − no-kl and its 95 % CI over pre-training seeds; claim C8 in summary.md.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "experiments/claims.h"
#include "experiments/manipulation.h"

namespace skillspace::experiments {

struct VersatilityConfig {
  std::string study = "versatility";
  std::vector<int> seeds = {0};
  std::string pretrain_dir;  // a manipulation-pretrain run with pair l-wall; "" pre-trains here with [pretrain]
  std::vector<agent::Variant> variants = {agent::Variant::kEmbedding, agent::Variant::kNoKl};  // embedding, no-kl
  int rollouts = 20;           // per variant and seed
  int resample_period = 50;    // steps between draws of z
  std::vector<double> block_start = {0.5, -0.18};  // m: the block's fixed start (x, y), resting on the floor
  double lift_height = 0.02;   // m: lifted when the block's lowest point is this far above its rest height
  double move_threshold = 0.05;  // m
  bool mean_action = false;    // act with the policy mean (default: sampled actions)
  PretrainSettings pretrain;
  dynamics::SceneConfig env;

  template <class V>
  void visit(V& v) {
    v.field("study", study, {"versatility"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("pretrain_dir", pretrain_dir);
    v.field("variants", variants);
    v.field("rollouts", rollouts, 2, 100000);
    v.field("resample_period", resample_period, 1, 100000);
    v.field("block_start", block_start, -2.0, 2.0);
    v.field("lift_height", lift_height, 0.0, 1.0);
    v.field("move_threshold", move_threshold, 0.0, 10.0);
    v.field("mean_action", mean_action);
    v.section("pretrain", pretrain);
    v.section("env", env);
  }
  void validate() const;
  std::vector<PretrainJob> pretrainJobs(const std::vector<int>& seeds) const;
};

// The seed of rollout r of a pre-training seed (the same for both variants).
std::uint64_t versatilityEpisodeSeed(int seed, int rollout);

// Two of the numbers, of a set of final displacements.
double meanPairwiseDistance(const std::vector<Eigen::Vector2d>& points);
double convexHullArea(std::vector<Eigen::Vector2d> points);  // 0 for fewer than 3 points or collinear ones

const CsvSchema& versatilitySchema();

// Claim C8 (experiments/claims.cpp): reads versatility_rollouts.csv of `dir`.
Evidence judgeVersatility(const std::filesystem::path& dir, const Claim& claim);

std::unique_ptr<Study> makeVersatilityStudy();

}  // namespace skillspace::experiments
