// TOML configs: type, range and unknown-key errors name the key and the value; the resolved config
// written by TomlWriter reads back to the same struct; --set overrides.
#include <gtest/gtest.h>

#include "dynamics/point_mass.h"
#include "experiments/config_io.h"
#include "experiments/didactic.h"
#include "experiments/pointmass_random.h"

using namespace skillspace::experiments;

namespace {

std::string errorOf(const std::string& text) {
  PointMassRandomConfig c;
  try {
    readConfig(parseToml(text, "test.toml"), c);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ConfigIo, UnknownKeyIsNamed) {
  const std::string e = errorOf("[env]\nmas = 2.0\n");
  EXPECT_NE(e.find("unknown key env.mas"), std::string::npos) << e;
}

TEST(ConfigIo, UnknownTopLevelKeyIsNamed) {
  EXPECT_NE(errorOf("episods = 3\n").find("unknown key episods"), std::string::npos);
}

TEST(ConfigIo, WrongTypeNamesKeyAllowedRangeAndValue) {
  const std::string e = errorOf("episodes = \"abc\"\n");
  EXPECT_EQ(e, "episodes must be an integer in [1, 10000000], got \"abc\"");
}

TEST(ConfigIo, OutOfRangeNamesKeyAndValue) {
  const std::string e = errorOf("[env]\nmass = -1.0\n");
  EXPECT_NE(e.find("env.mass must be a number in [0.001, 1000], got -1"), std::string::npos) << e;
}

TEST(ConfigIo, BadChoiceListsTheChoices) {
  const std::string e = errorOf("[env]\nintegrator = \"euler\"\n");
  EXPECT_NE(e.find("env.integrator must be one of semi-explicit-euler, rk-merson, rk3, cpodes, got \"euler\""),
            std::string::npos)
      << e;
}

TEST(ConfigIo, ArrayElementOfWrongTypeIsNamed) {
  const std::string e = errorOf("seeds = [0, \"x\"]\n");
  EXPECT_NE(e.find("seeds must be an array of integers"), std::string::npos) << e;
}

TEST(ConfigIo, SectionGivenAsValueIsAnError) {
  EXPECT_NE(errorOf("env = 3\n").find("env must be a table"), std::string::npos);
}

TEST(ConfigIo, ValidateErrorsCarryTheSectionPath) {
  const std::string e = errorOf("task_sets = [\"sequence\"]\n[env]\nsequence_first = 1\nsequence_second = 1\n");
  EXPECT_NE(e.find("env.sequence_first"), std::string::npos) << e;
}

TEST(ConfigIo, SyntaxErrorNamesFileAndLine) {
  try {
    parseToml("a = 1\nb = = 2\n", "bad.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("bad.toml:2:", 0), 0u) << e.what();
  }
}

TEST(ConfigIo, IntegersAreAcceptedForNumbers) {
  PointMassRandomConfig c;
  readConfig(parseToml("[env]\nmass = 2\n", "t"), c);
  EXPECT_EQ(c.env.mass, 2.0);
}

TEST(ConfigIo, ResolvedConfigReadsBackIdentically) {
  PointMassRandomConfig a;
  a.episodes = 17;
  a.seeds = {3, 5};
  a.env.mass = 0.1;  // not exactly representable: must survive the round trip
  a.env.accuracy = 1e-7;
  a.env.directions_deg = {10.5, 99.25, 181.0, 275.0};
  const std::string text = writeConfig(a);
  PointMassRandomConfig b;
  readConfig(parseToml(text, "resolved"), b);
  EXPECT_EQ(writeConfig(b), text);
  EXPECT_EQ(b.env.mass, 0.1);
  EXPECT_EQ(b.env.accuracy, 1e-7);
  EXPECT_EQ(b.seeds, (std::vector<int>{3, 5}));
  EXPECT_EQ(b.env.directions_deg, a.env.directions_deg);
}

TEST(ConfigIo, OverrideSetsDottedKeysWithTomlValues) {
  toml::table t = parseToml("[env]\nmass = 1.0\n", "t");
  applyOverride(t, "env.mass=2.5");
  applyOverride(t, "episodes=9");
  applyOverride(t, "env.integrator=semi-explicit-euler");  // a bare string
  applyOverride(t, "seeds=[1, 2]");
  PointMassRandomConfig c;
  readConfig(t, c);
  EXPECT_EQ(c.env.mass, 2.5);
  EXPECT_EQ(c.episodes, 9);
  EXPECT_EQ(c.env.integrator, skillspace::dynamics::Integrator::kSemiExplicitEuler);
  EXPECT_EQ(c.seeds, (std::vector<int>{1, 2}));
}

TEST(ConfigIo, OverrideWithoutEqualsIsAnError) {
  toml::table t;
  EXPECT_THROW(applyOverride(t, "env.mass"), ConfigError);
  EXPECT_THROW(applyOverride(t, "env..mass=1"), ConfigError);
}

// experiments/configs/presets/point-mass.toml fills in what a section lacks; the section's own keys win.
TEST(ConfigIo, APresetFillsInMissingKeysAndTheSectionsOwnKeysWin) {
  const toml::table t = parseToml("[learner]\npreset = \"point-mass\"\nalpha1 = 0.5\n[learner.policy]\nhidden = [8]\n", "test");
  const toml::table& l = *t["learner"].as_table();
  EXPECT_FALSE(l.contains("preset"));
  EXPECT_EQ(l["alpha1"].value<double>(), 0.5);                      // own key
  EXPECT_EQ(l["alpha3"].value<double>(), 0.01);                     // from the preset
  EXPECT_EQ(l["policy"]["learning_rate"].value<double>(), 0.001);   // from the preset, into a sub-table it has
  EXPECT_EQ(l["policy"]["hidden"].as_array()->size(), 1u);          // own sub-table key kept
  EXPECT_EQ(l["critic"]["learning_rate"].value<double>(), 0.001);   // a sub-table only the preset has
}

TEST(ConfigIo, AnUnknownPresetIsAnErrorListingThePresets) {
  try {
    parseToml("[learner]\npreset = \"no-such\"\n", "cfg.toml");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cfg.toml: learner.preset = \"no-such\": no such preset"), std::string::npos) << m;
    EXPECT_NE(m.find("point-mass"), std::string::npos) << m;
  }
  EXPECT_THROW(parseToml("preset = 3\n", "cfg.toml"), ConfigError);
}

namespace {
// A config with an overlay: `[env_b]` starts from `[env]` and lists only what differs.
struct OverlayConfig {
  skillspace::dynamics::PointMassConfig env;
  std::optional<skillspace::dynamics::PointMassConfig> env_b;
  template <class V>
  void visit(V& v) {
    v.section("env", env);
    v.overlay("env_b", env, env_b);
  }
};
}  // namespace

TEST(ConfigIo, AnOverlayStartsFromItsBaseAndReadsBackFromTheResolvedText) {
  OverlayConfig absent;
  readConfig(parseToml("[env]\nmass = 0.3\n", "test.toml"), absent);
  EXPECT_FALSE(absent.env_b.has_value());
  EXPECT_EQ(writeConfig(absent).find("env_b"), std::string::npos);

  OverlayConfig c;
  readConfig(parseToml("[env]\nmass = 0.3\nhorizon = 50\n[env_b]\nhorizon = 70\n", "test.toml"), c);
  ASSERT_TRUE(c.env_b.has_value());
  EXPECT_EQ(c.env_b->mass, 0.3);  // from [env]
  EXPECT_EQ(c.env_b->horizon, 70);
  EXPECT_EQ(c.env.horizon, 50);
  const std::string text = writeConfig(c);
  OverlayConfig back;
  readConfig(parseToml(text, "resolved"), back);
  EXPECT_EQ(writeConfig(back), text);
  ASSERT_TRUE(back.env_b.has_value());
  EXPECT_EQ(back.env_b->horizon, 70);

  OverlayConfig bad;
  try {
    readConfig(parseToml("[env_b]\nhorizon = 0\n", "test.toml"), bad);
    ADD_FAILURE() << "an out-of-range overlay key was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("env_b.horizon"), std::string::npos) << e.what();
  }
  try {
    readConfig(parseToml("[env_c]\nhorizon = 10\n", "test.toml"), bad);
    ADD_FAILURE() << "an unknown section was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("env_b"), std::string::npos) << "the known keys list the overlay: " << e.what();
  }
}

TEST(ConfigIo, ADidacticVariantsLearnerOverridesReachThatVariantOnly) {
  DidacticConfig c;
  readConfig(parseToml("[learner]\nalpha2 = 0.3\nprior_kl = 5.0\n[learner_gaussian]\nalpha2 = 0.1\n", "test.toml"), c);
  const auto g = c.learnerFor(DidacticVariant::kGaussian), b = c.learnerFor(DidacticVariant::kBernoulli);
  EXPECT_EQ(g.alpha2, 0.1);
  EXPECT_EQ(g.prior_kl, 5.0);  // the rest of [learner]
  EXPECT_EQ(g.embedding.family, skillspace::agent::Family::kGaussian);
  EXPECT_EQ(b.alpha2, 0.3);
  EXPECT_EQ(b.embedding.family, skillspace::agent::Family::kBernoulli);
  EXPECT_STREQ(DidacticConfig::variantLearnerKey(DidacticVariant::kUnregularized), "learner_unregularized");
}
