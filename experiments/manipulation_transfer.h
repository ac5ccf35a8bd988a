// Study `manipulation-transfer` (section 6.2, Fig. 4): the transfer tasks spring-wall, l-wall (sparse) and
// rail-push (lightly shaped), each from the pre-trained learners of its pair (experiments/manipulation.h), with
// Fig. 4's methods (agent/transfer.h):
//   embedding     a high-level policy over z, the skills frozen
//   no-kl         the same over the no-kl embedding
//   task-id       a high-level policy over a continuous task vector, the task-id policy frozen
//   flat          from scratch, a flat policy on the torques
//   nlopt-search  beyond the paper: a derivative-free search for a constant z (or a z sequence)
// The learners come from a manipulation-pretrain run directory (pretrain_dir) or are pre-trained first, in
// this run, with [pretrain]. Output: transfer.csv, return and success rate against low-level environment steps,
// the curves with 95 % CI bands over seeds, and claims C5, C6, C7 and C9 in summary.md (experiments/claims.cpp).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "agent/transfer.h"
#include "experiments/claims.h"
#include "experiments/manipulation.h"

namespace skillspace::experiments {

struct ManipulationTransferConfig {
  std::string study = "manipulation-transfer";
  std::vector<int> seeds = {0};
  // A manipulation-pretrain run directory holding the learners of every seed, pair and variant needed; "" pre-
  // trains them first in this run with [pretrain] (units pretrain-<pair>-<variant>-seed<s>).
  std::string pretrain_dir;
  std::vector<ManipulationPair> tasks = {ManipulationPair::kSpringWall, ManipulationPair::kLWall,
                                         ManipulationPair::kRailPush};
  std::vector<agent::TransferMethod> methods = {agent::TransferMethod::kEmbedding, agent::TransferMethod::kNoKl,
                                                agent::TransferMethod::kTaskId, agent::TransferMethod::kFlat,
                                                agent::TransferMethod::kNloptSearch};
  int checkpoint_period = 5000;  // low-level steps between a transfer unit's checkpoints (not nlopt-search)
  int success_episodes = 5;      // per evaluation: episodes of the same policy whose last observation is judged
  double target_success = 0.5;   // "steps to reach": the first evaluation with a mean success rate ≥ this
  PretrainSettings pretrain;       // used when pretrain_dir is ""
  dynamics::SceneConfig env;       // every scene (task_set: each unit's own)
  agent::TransferConfig transfer;  // method replaced per unit

  template <class V>
  void visit(V& v) {
    v.field("study", study, {"manipulation-transfer"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("pretrain_dir", pretrain_dir);
    v.field("tasks", tasks);
    v.field("methods", methods);
    v.field("checkpoint_period", checkpoint_period, 1, 1000000000);
    v.field("success_episodes", success_episodes, 1, 100000);
    v.field("target_success", target_success, 0.0, 1.0);
    v.section("pretrain", pretrain);
    v.section("env", env);
    v.section("transfer", transfer);
  }
  void validate() const;
  // The pre-trainings the methods need: (task's pair, method's variant, seed), no duplicates.
  std::vector<PretrainJob> pretrainJobs(const std::vector<int>& seeds) const;
};

// The CSV files (reports/README.md).
const CsvSchema& transferSchema();

// The claims' metrics (experiments/claims.cpp rows C5, C6, C7, C9): read transfer.csv of `dir`.
Evidence judgeSpringWallEarly(const std::filesystem::path& dir, const Claim& claim);     // C5
Evidence judgeOnlyEmbeddingSolves(const std::filesystem::path& dir, const Claim& claim); // C6, C7
Evidence judgeEmbeddingBeatsFlat(const std::filesystem::path& dir, const Claim& claim);  // C9

std::unique_ptr<Study> makeManipulationTransferStudy();

}  // namespace skillspace::experiments
