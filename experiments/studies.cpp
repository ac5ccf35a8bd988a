// The registry of studies shown by `skillspace list`.
#include <map>

#include "experiments/didactic.h"
#include "experiments/manipulation.h"
#include "experiments/manipulation_transfer.h"
#include "experiments/versatility.h"
#include "experiments/pointmass_random.h"
#include "experiments/pointmass_transfer.h"
#include "experiments/suite.h"
#include "experiments/study.h"

namespace skillspace::experiments {

const std::map<std::string, std::string>& embeddedConfigs();  // generated from experiments/configs/

const std::vector<StudyInfo>& studyRegistry() {
  static const std::vector<StudyInfo> registry = [] {
    std::vector<StudyInfo> r;
    auto add = [&](std::function<std::unique_ptr<Study>()> make) {
      auto s = make();
      r.push_back({s->name(), s->description(), make});
    };
    add(makeSuiteStudy);
    add(makePointMassRandomStudy);
    for (const char* name : {"multigoal", "duplicate-tasks", "two-goal"})
      add([name] { return makeDidacticStudy(name); });
    add(makePointMassTransferStudy);
    add(makeManipulationPretrainStudy);
    add(makeManipulationTransferStudy);
    add(makeVersatilityStudy);
    return r;
  }();
  return registry;
}

std::unique_ptr<Study> makeStudy(const std::string& name) {
  std::string known;
  for (const auto& s : studyRegistry()) {
    if (s.name == name) return s.make();
    known += (known.empty() ? "" : ", ") + s.name;
  }
  throw ConfigError("unknown study \"" + name + "\"; known studies: " + known + " (see `skillspace list`)");
}

std::string defaultConfigText(const std::string& name) {
  const auto& configs = embeddedConfigs();
  auto it = configs.find(name);
  if (it == configs.end()) throw ConfigError("no default config for study \"" + name + "\" in experiments/configs/");
  return it->second;
}

}  // namespace skillspace::experiments
