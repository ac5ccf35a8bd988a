// Range and choice checks of a config struct driven by its `visit` (the convention of
// experiments/config_io.h), for validate() in agent/ without toml++: every key's value is checked
// against the bounds its visit declares; messages name the key, e.g.
//   "config: retrace.sequence_length must be in [1, 1000], got 0".
#pragma once

#include <initializer_list>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "dynamics/choice.h"

namespace skillspace::agent {

struct ConfigRangeCheck {
  std::string prefix;  // the key prefix in messages ("retrace", "replay", "nlopt_search"; "" at the top)

  template <class T>
  void field(const char* key, T& value, T lo, T hi) const {
    if (!(value >= lo && value <= hi)) {  // also rejects NaN
      std::ostringstream msg;
      msg << "config: " << path(key) << " must be in [" << lo << ", " << hi << "], got " << value;
      throw std::invalid_argument(msg.str());
    }
  }
  void field(const char*, bool&) const {}
  template <class T>
  void field(const char* key, std::vector<T>& values, T lo, T hi) const {
    for (T& v : values) field(key, v, lo, hi);
  }
  void field(const char*, std::string&) const {}
  template <class S>
  void section(const char* key, S& sub) const {
    ConfigRangeCheck check{path(key)};
    sub.visit(check);
  }
  std::string path(const char* key) const { return prefix.empty() ? key : prefix + "." + key; }
  // an enum (dynamics/choice.h) holds a named value by construction
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char*, E&) const {}
  void field(const char* key, std::string& value, std::initializer_list<const char*> choices) const {
    std::string list;
    for (const char* c : choices) {
      if (value == c) return;
      list += (list.empty() ? "" : ", ") + std::string(c);
    }
    throw std::invalid_argument("config: " + path(key) + " must be one of " + list +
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
