// Choices as enums, named at the boundary. A config key with a fixed set of values (a variant, a family,
// a method, ...) is an `enum class` with one name table, its TOML spelling, declared beside it:
//
//   enum class Family { kGaussian, kBernoulli };
//   SKILLSPACE_CHOICES(Family, {Family::kGaussian, "gaussian"}, {Family::kBernoulli, "bernoulli"})
//
// A config's `visit` lists it as `v.field("family", family)`: the TOML reader parses the name once
// (experiments/config_io.h; an unknown name is refused listing the table), the writer writes it back, and
// the code compares enums. toString gives the name for CSV columns, checkpoints and messages.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace skillspace {

template <class E>
struct Choice {
  E value;
  const char* name;
};

// The name table of enum `Enum` (in the enum's namespace: found by argument-dependent lookup).
#define SKILLSPACE_CHOICES(Enum, ...)                                  \
  inline constexpr ::skillspace::Choice<Enum> Enum##Names[] = {__VA_ARGS__}; \
  constexpr const auto& choiceTable(Enum) { return Enum##Names; }

template <class E, class = void>
struct IsChoice : std::false_type {};
template <class E>
struct IsChoice<E, std::void_t<decltype(choiceTable(std::declval<E>()))>> : std::true_type {};

template <class E>
const char* toString(E value) {
  for (const auto& c : choiceTable(E{}))
    if (c.value == value) return c.name;
  throw std::logic_error("toString: an enum value without a name");
}

// The value named `name`; false when the table has no such name.
template <class E>
bool fromString(const std::string& name, E& value) {
  for (const auto& c : choiceTable(E{}))
    if (name == c.name) {
      value = c.value;
      return true;
    }
  return false;
}

// "a, b, c": the names, for messages.
template <class E>
std::string choiceList() {
  std::string s;
  for (const auto& c : choiceTable(E{})) s += (s.empty() ? "" : ", ") + std::string(c.name);
  return s;
}

// The value named `name`, or std::invalid_argument naming `what` and the choices.
template <class E>
E parseChoice(const std::string& name, const std::string& what) {
  E value{};
  if (!fromString(name, value))
    throw std::invalid_argument(what + " must be one of " + choiceList<E>() + ", got \"" + name + "\"");
  return value;
}

}  // namespace skillspace
