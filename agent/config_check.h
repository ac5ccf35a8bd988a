// Range and choice checks of a config struct driven by its `visit` (the convention of
// experiments/config_io.h), for validate() in agent/ without toml++: every key's value is checked
// against the bounds its visit declares; messages name the key, e.g.
//   "config: retrace.sequence_length must be in [1, 1000], got 0".
#pragma once

#include <initializer_list>
#include <sstream>
#include <stdexcept>
#include <string>

namespace skillspace::agent {

struct ConfigRangeCheck {
  const char* section;  // the key prefix in messages ("retrace", "replay", "nlopt_search")

  template <class T>
  void field(const char* key, T& value, T lo, T hi) const {
    if (!(value >= lo && value <= hi)) {  // also rejects NaN
      std::ostringstream msg;
      msg << "config: " << section << "." << key << " must be in [" << lo << ", " << hi << "], got " << value;
      throw std::invalid_argument(msg.str());
    }
  }
  void field(const char*, bool&) const {}
  void field(const char* key, std::string& value, std::initializer_list<const char*> choices) const {
    std::string list;
    for (const char* c : choices) {
      if (value == c) return;
      list += (list.empty() ? "" : ", ") + std::string(c);
    }
    throw std::invalid_argument("config: " + std::string(section) + "." + key + " must be one of " + list +
                                ", got \"" + value + "\"");
  }
};

// Checks every field of `config` (a copy is visited, so validate() can stay const).
template <class Config>
void checkConfigRanges(const Config& config, const char* section) {
  Config copy = config;
  ConfigRangeCheck check{section};
  copy.visit(check);
}

}  // namespace skillspace::agent
