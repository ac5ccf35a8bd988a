// Study `pointmass-transfer` (new: the paper's section 5 on the point mass). Pre-train on
// `four-directions` (T = 4, one goal per direction) with the variants embedding, no-kl and task-id, then
// transfer to
//   diagonal   a goal between two learned directions (interpolation), and
//   sequence   reach one goal, then another, sparse reward (sequencing; the transfer policy sees the
//              "first goal reached" flag, the frozen skill policy does not),
// with the methods embedding, no-kl, task-id (agent/transfer.h), flat (from scratch) and nlopt-search
// (derivative-free embedding search). Output: learning curves against low-level environment steps.
#pragma once

#include <memory>

#include "agent/learner_config.h"
#include "agent/transfer.h"
#include "dynamics/point_mass.h"
#include "experiments/study.h"

namespace skillspace::experiments {

struct PointMassTransferConfig {
  std::string study = "pointmass-transfer";
  std::vector<int> seeds = {0, 1, 2};
  int pretrain_steps = 20000;  // environment steps of each pre-training run (four-directions)
  int checkpoint_period = 5000;  // environment steps between unit checkpoints (--resume): of pre-training, and
                                 // low-level steps of a transfer (not nlopt-search)
  std::vector<std::string> tasks = {"diagonal", "sequence"};
  std::vector<agent::TransferMethod> methods = {agent::TransferMethod::kEmbedding, agent::TransferMethod::kNoKl,
                                                agent::TransferMethod::kTaskId, agent::TransferMethod::kFlat,
                                                agent::TransferMethod::kNloptSearch};
  double target_return = 10.0;  // "environment steps to reach a fixed return": the first evaluation ≥ this
  dynamics::PointMassConfig env;   // task_set is replaced: four-directions, then each task
  agent::LearnerConfig pretrain;   // variant replaced per method (embedding, no-kl, task-id)
  agent::TransferConfig transfer;  // method and checkpoint replaced per run

  template <class V>
  void visit(V& v) {
    v.field("study", study, {"pointmass-transfer"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("pretrain_steps", pretrain_steps, 1, 100000000);
    v.field("checkpoint_period", checkpoint_period, 1, 100000000);
    v.field("tasks", tasks, {"diagonal", "sequence"});
    v.field("methods", methods);
    v.field("target_return", target_return, -1e9, 1e9);
    v.section("env", env);
    v.section("pretrain", pretrain);
    v.section("transfer", transfer);
  }
  void validate() const;
  // The bytes the run's learners hold at once with up to `jobs` units running (an estimate, Study).
  std::int64_t estimateMemoryBytes(int jobs) const;
};

std::unique_ptr<Study> makePointMassTransferStudy();

}  // namespace skillspace::experiments
