#include "experiments/config_io.h"

#include <cmath>
#include <map>
#include <sstream>

#include "reports/csv.h"

namespace skillspace::experiments {

namespace {

std::string fmt(double x) {
  std::ostringstream s;
  s.precision(15);
  s << x;
  return s.str();
}

std::string choiceList(std::initializer_list<const char*> choices) {
  std::string s;
  for (const char* c : choices) s += (s.empty() ? "" : ", ") + std::string("\"") + c + "\"";
  return s;
}

bool inChoices(const std::string& v, std::initializer_list<const char*> choices) {
  for (const char* c : choices)
    if (v == c) return true;
  return false;
}

}  // namespace

TomlReader::TomlReader(const toml::table& table, std::string prefix) : table_(table), prefix_(std::move(prefix)) {}

std::string TomlReader::describe(const toml::node& node) {
  if (node.is_string()) return "\"" + node.as_string()->get() + "\"";
  std::ostringstream s;
  node.visit([&](auto&& n) { s << n; });
  return s.str();
}

const toml::node* TomlReader::claim(const char* key) {
  seen_.insert(key);
  if (const toml::node* n = table_.get(key)) return n;
  const std::string k(key);
  const auto dot = k.find('.');
  if (dot == std::string::npos) return nullptr;
  dotted_[k.substr(0, dot)].insert(k.substr(dot + 1));
  const toml::node* parent = table_.get(k.substr(0, dot));
  return parent && parent->is_table() ? parent->as_table()->get(k.substr(dot + 1)) : nullptr;
}

void TomlReader::field(const char* key, int& value, int lo, int hi) {
  const toml::node* n = claim(key);
  if (!n) return;
  const std::string what = join(key) + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!n->is_integer()) throw ConfigError(what + ", got " + describe(*n));
  const long long v = n->as_integer()->get();
  if (v < lo || v > hi) throw ConfigError(what + ", got " + std::to_string(v));
  value = static_cast<int>(v);
}

void TomlReader::field(const char* key, double& value, double lo, double hi) {
  const toml::node* n = claim(key);
  if (!n) return;
  const std::string what = join(key) + " must be a number in [" + fmt(lo) + ", " + fmt(hi) + "]";
  double v;
  if (n->is_floating_point()) v = n->as_floating_point()->get();
  else if (n->is_integer()) v = static_cast<double>(n->as_integer()->get());
  else throw ConfigError(what + ", got " + describe(*n));
  if (!(v >= lo && v <= hi)) throw ConfigError(what + ", got " + fmt(v));
  value = v;
}

void TomlReader::field(const char* key, bool& value) {
  const toml::node* n = claim(key);
  if (!n) return;
  if (!n->is_boolean()) throw ConfigError(join(key) + " must be true or false, got " + describe(*n));
  value = n->as_boolean()->get();
}

void TomlReader::field(const char* key, std::string& value, std::initializer_list<const char*> choices) {
  const toml::node* n = claim(key);
  if (!n) return;
  const std::string what = join(key) + " must be one of " + choiceList(choices);
  if (!n->is_string()) throw ConfigError(what + ", got " + describe(*n));
  const std::string v = n->as_string()->get();
  if (!inChoices(v, choices)) throw ConfigError(what + ", got \"" + v + "\"");
  value = v;
}

bool TomlReader::choiceField(const char* key, std::string& value, const std::string& choices,
                             bool (*valid)(const std::string&)) {
  const toml::node* n = claim(key);
  if (!n) return false;
  const std::string what = join(key) + " must be one of " + choices;
  if (!n->is_string()) throw ConfigError(what + ", got " + describe(*n));
  const std::string v = n->as_string()->get();
  if (!valid(v)) throw ConfigError(what + ", got \"" + v + "\"");
  value = v;
  return true;
}

bool TomlReader::choiceArrayField(const char* key, std::vector<std::string>& value, const std::string& choices,
                                  bool (*valid)(const std::string&)) {
  const toml::node* n = claim(key);
  if (!n) return false;
  const std::string what = join(key) + " must be an array of strings from " + choices;
  if (!n->is_array()) throw ConfigError(what + ", got " + describe(*n));
  std::vector<std::string> out;
  for (const toml::node& e : *n->as_array()) {
    if (!e.is_string()) throw ConfigError(what + ", got an element " + describe(e));
    const std::string v = e.as_string()->get();
    if (!valid(v)) throw ConfigError(what + ", got an element \"" + v + "\"");
    out.push_back(v);
  }
  value = std::move(out);
  return true;
}

void TomlReader::field(const char* key, std::string& value) {
  const toml::node* n = claim(key);
  if (!n) return;
  if (!n->is_string()) throw ConfigError(join(key) + " must be a string, got " + describe(*n));
  value = n->as_string()->get();
}

void TomlReader::field(const char* key, std::vector<double>& value, double lo, double hi) {
  const toml::node* n = claim(key);
  if (!n) return;
  const std::string what = join(key) + " must be an array of numbers in [" + fmt(lo) + ", " + fmt(hi) + "]";
  if (!n->is_array()) throw ConfigError(what + ", got " + describe(*n));
  std::vector<double> out;
  for (const toml::node& e : *n->as_array()) {
    double v;
    if (e.is_floating_point()) v = e.as_floating_point()->get();
    else if (e.is_integer()) v = static_cast<double>(e.as_integer()->get());
    else throw ConfigError(what + ", got an element " + describe(e));
    if (!(v >= lo && v <= hi)) throw ConfigError(what + ", got an element " + fmt(v));
    out.push_back(v);
  }
  value = std::move(out);
}

void TomlReader::field(const char* key, std::vector<int>& value, int lo, int hi) {
  const toml::node* n = claim(key);
  if (!n) return;
  const std::string what = join(key) + " must be an array of integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!n->is_array()) throw ConfigError(what + ", got " + describe(*n));
  std::vector<int> out;
  for (const toml::node& e : *n->as_array()) {
    if (!e.is_integer()) throw ConfigError(what + ", got an element " + describe(e));
    const long long v = e.as_integer()->get();
    if (v < lo || v > hi) throw ConfigError(what + ", got an element " + std::to_string(v));
    out.push_back(static_cast<int>(v));
  }
  value = std::move(out);
}

void TomlReader::field(const char* key, std::vector<std::string>& value, std::initializer_list<const char*> choices) {
  const toml::node* n = claim(key);
  if (!n) return;
  const std::string what = join(key) + " must be an array of strings from " + choiceList(choices);
  if (!n->is_array()) throw ConfigError(what + ", got " + describe(*n));
  std::vector<std::string> out;
  for (const toml::node& e : *n->as_array()) {
    if (!e.is_string()) throw ConfigError(what + ", got an element " + describe(e));
    const std::string v = e.as_string()->get();
    if (!inChoices(v, choices)) throw ConfigError(what + ", got an element \"" + v + "\"");
    out.push_back(v);
  }
  value = std::move(out);
}

void TomlReader::finish() const {
  for (const auto& [k, node] : table_) {
    const std::string key(k.str());
    const auto group = dotted_.find(key);
    if (!seen_.count(key) && group != dotted_.end() && node.is_table()) {
      for (const auto& [sub, n] : *node.as_table())
        if (!group->second.count(std::string(sub.str())))
          throw ConfigError("unknown key " + join((key + "." + std::string(sub.str())).c_str()) +
                            (prefix_.empty() ? "" : " in [" + prefix_ + "]") + "; known keys " + key + ".*: " + [&] {
                              std::string known;
                              for (const auto& s : group->second) known += (known.empty() ? "" : ", ") + s;
                              return known;
                            }());
      continue;
    }
    if (!seen_.count(key)) {
      std::string known;
      for (const auto& s : seen_) known += (known.empty() ? "" : ", ") + s;
      throw ConfigError("unknown key " + join(key.c_str()) + (prefix_.empty() ? "" : " in [" + prefix_ + "]") +
                        "; known keys here: " + known);
    }
  }
}

void TomlWriter::field(const char* key, const std::vector<double>& value, double, double) {
  std::string s = "[";
  for (std::size_t i = 0; i < value.size(); ++i) s += (i ? ", " : "") + number(value[i]);
  put(key, s + "]");
}
void TomlWriter::field(const char* key, const std::vector<int>& value, int, int) {
  std::string s = "[";
  for (std::size_t i = 0; i < value.size(); ++i) s += (i ? ", " : "") + std::to_string(value[i]);
  put(key, s + "]");
}
void TomlWriter::field(const char* key, const std::vector<std::string>& value, std::initializer_list<const char*>) {
  std::string s = "[";
  for (std::size_t i = 0; i < value.size(); ++i) s += (i ? ", " : "") + quote(value[i]);
  put(key, s + "]");
}

std::string TomlWriter::number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  std::string s = reports::formatNumber(x);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string TomlWriter::quote(const std::string& v) {
  std::string s = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') s += '\\', s += c;
    else if (c == '\n') s += "\\n";
    else s += c;
  }
  return s + "\"";
}

std::string TomlWriter::text(const std::string& prefix) const {
  std::string s;
  for (const auto& [k, v] : values_) s += k + " = " + v + "\n";
  for (const auto& [k, w] : sections_) {
    const std::string path = prefix.empty() ? k : prefix + "." + k;
    s += "\n[" + path + "]\n" + w.text(path);
  }
  return s;
}

const std::map<std::string, std::string>& embeddedConfigs();  // generated from experiments/configs/

namespace {

// Inserts every key of `from` that `into` lacks, into sub-tables too.
void fillMissing(toml::table& into, const toml::table& from) {
  for (const auto& [key, node] : from) {
    toml::node* have = into.get(key);
    if (!have) {
      into.insert(key, node);
    } else if (have->is_table() && node.is_table()) {
      fillMissing(*have->as_table(), *node.as_table());
    }
  }
}

// Replaces `preset = "<name>"` in any table by the preset's keys (the table's own keys win).
void expandPresets(toml::table& table, const std::string& source, const std::string& where) {
  if (toml::node* p = table.get("preset")) {
    const std::string key = where.empty() ? "preset" : where + ".preset";
    if (!p->is_string()) throw ConfigError(source + ": " + key + " must be a string naming a preset of experiments/configs/presets/");
    const std::string name = p->as_string()->get();
    const auto& configs = embeddedConfigs();
    const auto it = configs.find("presets/" + name);
    if (it == configs.end()) {
      std::string known;
      for (const auto& [k, v] : configs)
        if (k.rfind("presets/", 0) == 0) known += (known.empty() ? "" : ", ") + k.substr(8);
      throw ConfigError(source + ": " + key + " = \"" + name + "\": no such preset; known presets: " + known);
    }
    table.erase("preset");
    fillMissing(table, toml::parse(it->second, "experiments/configs/presets/" + name + ".toml"));
  }
  for (auto& [key, node] : table)
    if (node.is_table()) expandPresets(*node.as_table(), source, where.empty() ? std::string(key.str()) : where + "." + std::string(key.str()));
}

}  // namespace

toml::table parseToml(const std::string& text, const std::string& source) {
  try {
    toml::table t = toml::parse(text, source);
    expandPresets(t, source, "");
    return t;
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ":" << e.source().begin.line << ":" << e.source().begin.column << ": invalid TOML: " << e.description();
    throw ConfigError(s.str());
  }
}

void applyOverride(toml::table& table, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set " + assignment + ": expected key=value with a dotted key, e.g. --set learner.batch_size=64");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  // The value is TOML (3, 1e-4, true, [0, 1], "x"); anything else is taken as a bare string.
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + text);
  } catch (const toml::parse_error&) {
    parsed = toml::table{};
    parsed.insert("v", text);
  }
  toml::table* t = &table;
  std::size_t start = 0;
  while (true) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) throw ConfigError("--set " + assignment + ": empty component in key \"" + key + "\"");
    if (dot == std::string::npos) {
      parsed.get("v")->visit([&](auto&& n) { t->insert_or_assign(part, n); });
      return;
    }
    toml::node* sub = t->get(part);
    if (!sub) {
      t->insert(part, toml::table{});
      sub = t->get(part);
    }
    if (!sub->is_table())
      throw ConfigError("--set " + assignment + ": " + key.substr(0, dot) + " is a value, not a table");
    t = sub->as_table();
    start = dot + 1;
  }
}

}  // namespace skillspace::experiments
