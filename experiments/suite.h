// Study `didactic`: the paper's didactic suite (multigoal, duplicate-tasks, two-goal; all variants) on each
// study's default config, one sub-directory per study under the run directory, each a complete run
// directory of its own (config.toml, manifest.json, CSVs, summary.md, figures).
#pragma once

#include <memory>

#include "experiments/study.h"

namespace skillspace::experiments {

struct SuiteConfig {
  std::string study = "didactic";
  std::vector<int> seeds = {0, 1, 2};
  std::vector<std::string> studies = {"multigoal", "duplicate-tasks", "two-goal"};
  template <class V>
  void visit(V& v) {
    v.field("study", study, {"didactic"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("studies", studies, {"multigoal", "duplicate-tasks", "two-goal"});
  }
  void validate() const {
    if (seeds.empty()) throw std::invalid_argument("seeds must hold at least one seed, got []");
    if (studies.empty()) throw std::invalid_argument("studies must name at least one study, got []");
  }
};

std::unique_ptr<Study> makeSuiteStudy();

}  // namespace skillspace::experiments
