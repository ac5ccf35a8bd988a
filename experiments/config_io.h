// TOML configs mapped onto plain structs (docs/DESIGN.md, "Conventions"). A config struct declares its
// defaults at the members and lists every key once, in a template `visit`:
//
//   template <class V> void visit(V& v) {
//     v.field("batch_size", batch_size, 1, 4096);          // int or double, inclusive range
//     v.field("use_target", use_target);                    // bool
//     v.field("family", family);                            // an enum with a name table (dynamics/choice.h)
//     v.field("mode", mode, {"a", "b"});                    // string with allowed choices
//     v.field("goals", goals, -10.0, 10.0);                 // std::vector<double|int>, element range
//     v.section("retrace", retrace);                        // a nested struct with its own visit
//     v.overlay("learner_gaussian", learner, gaussian);     // std::optional<S>: [key] holds only the keys
//   }                                                       //   that differ from the (earlier) base section
//   void validate() const;  // cross-field checks: throws std::invalid_argument naming the key
//
// The same `visit` drives reading (TomlReader: type and range checks, unknown keys rejected) and
// writing (TomlWriter: the fully resolved config written into every run directory).
#pragma once

#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "dynamics/choice.h"

namespace skillspace::experiments {

// Bad user input in a config or on the command line: exit code 2 at the CLI.
struct ConfigError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// `prefix` + "." + `msg` for a message of a section's validate(), without repeating the components the
// message already names: ("learner.embedding", "embedding.log_std_min ...") gives
// "learner.embedding.log_std_min ...", ("learner", "learner.x ...") "learner.x ...".
inline std::string joinKeyPath(const std::string& prefix, const std::string& msg) {
  if (prefix.empty() || msg.rfind(prefix + ".", 0) == 0 || msg.rfind(prefix + " ", 0) == 0) return msg;
  // the longest tail of prefix's components that the message starts with
  for (std::size_t start = 0; start < prefix.size();) {
    const std::string tail = prefix.substr(start);
    if (msg.rfind(tail + ".", 0) == 0 || msg.rfind(tail + " ", 0) == 0) return prefix.substr(0, start) + msg;
    const auto dot = prefix.find('.', start);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return prefix + "." + msg;
}

// Calls validate() when the struct has one, prefixing its message with the section path.
template <class S>
auto callValidate(const S& s, const std::string& prefix, int) -> decltype(s.validate(), void()) {
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    std::string msg = e.what();
    if (msg.rfind("config: ", 0) == 0) msg = msg.substr(8);  // agent/ messages carry this prefix
    throw ConfigError(joinKeyPath(prefix, msg));
  }
}
template <class S>
void callValidate(const S&, const std::string&, long) {}

class TomlReader {
 public:
  TomlReader(const toml::table& table, std::string prefix);

  void field(const char* key, int& value, int lo, int hi);
  void field(const char* key, double& value, double lo, double hi);
  void field(const char* key, bool& value);
  void field(const char* key, std::string& value, std::initializer_list<const char*> choices);
  void field(const char* key, std::string& value);  // any string
  void field(const char* key, std::vector<double>& value, double lo, double hi);
  void field(const char* key, std::vector<int>& value, int lo, int hi);
  void field(const char* key, std::vector<std::string>& value, std::initializer_list<const char*> choices);
  // An enum with a name table (dynamics/choice.h), and an array of them.
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char* key, E& value) {
    std::string name;
    if (!choiceField(key, name, choiceList<E>(), [](const std::string& n) { E e; return fromString(n, e); })) return;
    fromString(name, value);
  }
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char* key, std::vector<E>& value) {
    std::vector<std::string> names;
    if (!choiceArrayField(key, names, choiceList<E>(), [](const std::string& n) { E e; return fromString(n, e); }))
      return;
    value.clear();
    for (const auto& n : names) value.push_back(parseChoice<E>(n, key));
  }

  template <class S>
  void section(const char* key, S& sub) {
    seen_.insert(key);
    const std::string path = join(key);
    const toml::node* node = table_.get(key);
    if (node && !node->is_table())
      throw ConfigError(path + " must be a table ([" + path + "]), got " + describe(*node));
    static const toml::table empty;
    TomlReader reader(node ? *node->as_table() : empty, path);
    sub.visit(reader);
    reader.finish();
    callValidate(sub, path, 0);
  }

  // An optional section that starts from `base` (read earlier in the same visit): absent → sub is empty;
  // present → sub = base with the table's keys applied, then validated. Written back in full, so the
  // resolved config reads back to the same value.
  template <class S>
  void overlay(const char* key, const S& base, std::optional<S>& sub) {
    if (!table_.get(key)) {
      seen_.insert(key);  // listed among the known keys of a message
      sub.reset();
      return;
    }
    sub = base;
    section(key, *sub);
  }

  // Rejects keys that no field or section claimed.
  void finish() const;

  // "key = value" rendering of a node for messages: strings quoted, arrays inline.
  static std::string describe(const toml::node& node);

 private:
  std::string join(const char* key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  const toml::node* claim(const char* key);
  // A string (or array of strings) that `valid` accepts; false when the key is absent.
  bool choiceField(const char* key, std::string& value, const std::string& choices, bool (*valid)(const std::string&));
  bool choiceArrayField(const char* key, std::vector<std::string>& value, const std::string& choices,
                        bool (*valid)(const std::string&));
  const toml::table& table_;
  std::string prefix_;
  std::set<std::string> seen_;
  // The dotted keys claimed ("arm.damping" of dynamics::SceneConfig): TOML reads `arm.damping = x` (as
  // TomlWriter writes it, and as `--set env.arm.damping=x` gives it) into the sub-table `arm`; per first
  // component, the rest of each key, so that finish() refuses an unknown key inside that sub-table.
  std::map<std::string, std::set<std::string>> dotted_;
};

// Writes a config as TOML text in declaration order (scalars first, then [sections]), with numbers
// in their shortest round-trip form.
class TomlWriter {
 public:
  void field(const char* key, int value, int, int) { put(key, std::to_string(value)); }
  void field(const char* key, double value, double, double) { put(key, number(value)); }
  void field(const char* key, bool value) { put(key, value ? "true" : "false"); }
  void field(const char* key, const std::string& value, std::initializer_list<const char*>) { put(key, quote(value)); }
  void field(const char* key, const std::string& value) { put(key, quote(value)); }
  void field(const char* key, const std::vector<double>& value, double, double);
  void field(const char* key, const std::vector<int>& value, int, int);
  void field(const char* key, const std::vector<std::string>& value, std::initializer_list<const char*>);
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char* key, E value) {
    put(key, quote(toString(value)));
  }
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char* key, const std::vector<E>& value) {
    std::vector<std::string> names;
    for (E e : value) names.push_back(toString(e));
    field(key, names, {});
  }
  template <class S>
  void section(const char* key, S& sub) {
    TomlWriter writer;
    sub.visit(writer);
    sections_.emplace_back(key, std::move(writer));
  }
  template <class S>
  void overlay(const char* key, const S&, std::optional<S>& sub) {
    if (sub) section(key, *sub);
  }
  std::string text(const std::string& prefix = "") const;
  static std::string number(double x);
  static std::string quote(const std::string& s);

 private:
  void put(const char* key, std::string value) { values_.emplace_back(key, std::move(value)); }
  std::vector<std::pair<std::string, std::string>> values_;
  std::vector<std::pair<std::string, TomlWriter>> sections_;
};

// Reads `config` from `table` (all keys optional; defaults stay), checks it and validates it.
template <class Config>
void readConfig(const toml::table& table, Config& config) {
  TomlReader reader(table, "");
  config.visit(reader);
  reader.finish();
  callValidate(config, "", 0);
}

template <class Config>
std::string writeConfig(Config& config) {
  TomlWriter writer;
  config.visit(writer);
  return writer.text();
}

// Parses TOML text; a syntax error becomes a ConfigError naming the source, line and column. A table
// holding `preset = "<name>"` gets the keys of experiments/configs/presets/<name>.toml that it lacks (its
// own keys win; an unknown name is a ConfigError listing the presets).
toml::table parseToml(const std::string& text, const std::string& source);
// Applies one `--set key=value` override (dotted key; the value is TOML, or else a bare string).
void applyOverride(toml::table& table, const std::string& assignment);

}  // namespace skillspace::experiments
