// A study's shipped config, read the way `skillspace run` reads it: experiments/configs/<name>.toml in the source
// tree, presets resolved (experiments/config_io.h). For tests that check what the shipped settings do.
#pragma once

#include <string>

#include "experiments/config_io.h"
#include "reports/atomic_file.h"

namespace skillspace::test {

template <class Config>
Config shippedConfig(const std::string& name) {
  const std::string path = std::string(SKILLSPACE_SOURCE_DIR) + "/experiments/configs/" + name + ".toml";
  Config c;
  experiments::readConfig(experiments::parseToml(reports::readFile(path), path), c);
  return c;
}

}  // namespace skillspace::test
