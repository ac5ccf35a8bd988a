// SimbodyEnvironment's step loop (dynamics/simbody_environment.h) on a one-body slider whose Simulation
// throws on request: a Simbody-style exception while integrating or in finishStep (the scene's rail
// release) truncates the episode, is counted once, keeps its message and fails the episode until the next
// reset. (The non-finite path is checked on the point mass, tests/point_mass_test.cpp.)
#include <gtest/gtest.h>

#include <stdexcept>

#include "Simbody.h"
#include "dynamics/simbody_environment.h"

namespace {

using skillspace::Rng;
using skillspace::dynamics::EnvSpec;
using skillspace::dynamics::Environment;
using skillspace::dynamics::makeIntegrator;
using skillspace::dynamics::SimbodyEnvironment;
using skillspace::dynamics::StepResult;

class Slider final : public SimbodyEnvironment {
 public:
  bool throw_in_advance = false, throw_in_finish = false;

  Slider() : SimbodyEnvironment("Slider") {
    EnvSpec spec;
    spec.name = "test/slider";
    spec.observation_size = 2, spec.action_size = 1;  // observation (q, u), action a force
    spec.action_low = Eigen::VectorXd::Constant(1, -1.0), spec.action_high = Eigen::VectorXd::Constant(1, 1.0);
    spec.horizon = 10, spec.control_period = 0.1;
    setSimulation(sim_, spec);
  }
  Eigen::VectorXd reset(int task, Rng&) override {
    checkTask(task);
    sim_.stepper->initialize(sim_.system.getDefaultState());
    beginEpisode(task);
    return sim_.observe(task);
  }
  std::unique_ptr<Environment> clone() const override { return std::make_unique<Slider>(); }

 private:
  struct Sim : Simulation {
    Slider& owner;
    SimTK::MultibodySystem system;
    SimTK::SimbodyMatterSubsystem matter{system};
    SimTK::GeneralForceSubsystem forces{system};
    SimTK::MobilizedBody::Slider mob{matter.Ground(), SimTK::Body::Rigid(SimTK::MassProperties(1, SimTK::Vec3(0),
                                                                                              SimTK::UnitInertia(1)))};
    SimTK::Force::DiscreteForces applied{forces, matter};
    std::unique_ptr<SimTK::Integrator> integ;
    std::unique_ptr<SimTK::TimeStepper> stepper;

    explicit Sim(Slider& o) : owner(o) {
      system.realizeTopology();
      integ = makeIntegrator(system, skillspace::dynamics::Integrator::kSemiExplicitEuler, 0, 0.01);
      stepper = std::make_unique<SimTK::TimeStepper>(system, *integ);
    }
    SimTK::Integrator& updIntegrator() override { return *integ; }
    void applyAction(SimTK::State& s, const Eigen::VectorXd& f) override {
      applied.setOneMobilityForce(s, mob, SimTK::MobilizerUIndex(0), f[0]);
    }
    void advanceTo(double t_end) override {
      if (owner.throw_in_advance) throw std::runtime_error("integrator failed");
      stepper->stepTo(t_end);
    }
    Eigen::VectorXd observe(int) const override {
      const SimTK::State& s = integ->getState();
      return Eigen::Vector2d(mob.getOneQ(s, SimTK::MobilizerQIndex(0)), mob.getOneU(s, SimTK::MobilizerUIndex(0)));
    }
    void finishStep(int, StepResult& r) override {
      if (owner.throw_in_finish) throw std::runtime_error("release failed");
      r.reward = 1.0;
    }
  };
  Sim sim_{*this};
};

// Steps once with `flag` raised and checks the failure, the failed episode and the reset that clears it.
void expectAnExceptionFailsTheEpisode(bool Slider::*flag, const std::string& message) {
  Slider env;
  Rng rng(1);
  env.reset(0, rng);
  ASSERT_FALSE(env.step(Eigen::VectorXd::Constant(1, 0.5)).truncated);
  env.*flag = true;
  const StepResult r = env.step(Eigen::VectorXd::Constant(1, 0.5));
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(r.truncation_reason, "simulation-error");
  EXPECT_TRUE(r.observation.isZero());
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_TRUE(env.isFailed());
  EXPECT_EQ(env.getLastError(), message);
  EXPECT_EQ(env.counters().simulation_errors, 1);
  EXPECT_EQ(env.counters().steps, 2);

  env.*flag = false;  // a failed episode stays truncated: nothing is integrated or counted
  const StepResult again = env.step(Eigen::VectorXd::Constant(1, 0.5));
  EXPECT_TRUE(again.truncated);
  EXPECT_EQ(again.truncation_reason, "simulation-error");
  EXPECT_EQ(env.counters().steps, 2);
  EXPECT_EQ(env.counters().simulation_errors, 1);

  env.reset(0, rng);
  EXPECT_FALSE(env.isFailed());
  const StepResult next = env.step(Eigen::VectorXd::Constant(1, 0.5));
  EXPECT_FALSE(next.truncated);
  EXPECT_EQ(next.reward, 1.0);
  EXPECT_EQ(env.counters().episodes, 2);
}

}  // namespace

TEST(SimbodyEnvironment, AnExceptionWhileIntegratingFailsTheEpisodeUntilTheNextReset) {
  expectAnExceptionFailsTheEpisode(&Slider::throw_in_advance, "integrator failed");
}

TEST(SimbodyEnvironment, AnExceptionInFinishStepFailsTheEpisodeUntilTheNextReset) {
  expectAnExceptionFailsTheEpisode(&Slider::throw_in_finish, "release failed");
}

TEST(SimbodyEnvironment, ClipsAndCountsActionsAndTruncatesAtTheHorizon) {
  Slider env;
  Rng rng(1);
  env.reset(0, rng);
  StepResult r = env.step(Eigen::VectorXd::Constant(1, std::nan("")));  // clipped to 0: stays at rest
  EXPECT_EQ(env.counters().clipped_steps, 1);
  EXPECT_EQ(r.observation[1], 0.0);
  r = env.step(Eigen::VectorXd::Constant(1, 5.0));  // clipped to 1 N on 1 kg for 0.1 s
  EXPECT_EQ(env.counters().clipped_steps, 2);
  EXPECT_NEAR(r.observation[1], 0.1, 1e-12);
  for (int k = 3; k <= 10; ++k) r = env.step(Eigen::VectorXd::Constant(1, 0.0));
  EXPECT_EQ(env.counters().clipped_steps, 2);
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(r.truncation_reason, "horizon");
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(2)), std::invalid_argument);
  EXPECT_THROW(env.reset(1, rng), std::invalid_argument);
}

TEST(SimbodyEnvironment, MakeIntegratorBuildsTheIntegratorOfEachName) {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter(system);
  system.realizeTopology();
  using skillspace::dynamics::Integrator;
  const std::pair<Integrator, const char*> expected[] = {{Integrator::kSemiExplicitEuler, "SemiExplicitEuler"},
                                                         {Integrator::kRkMerson, "RungeKuttaMerson"},
                                                         {Integrator::kRk3, "RungeKutta3"},
                                                         {Integrator::kCpodes, "CPodesBDF"}};
  for (const auto& [integrator, method] : expected) {
    EXPECT_EQ(makeIntegrator(system, integrator, 1e-3, 0.01)->getMethodName(), std::string(method))
        << skillspace::toString(integrator);
    Integrator parsed{};
    EXPECT_TRUE(skillspace::fromString(skillspace::toString(integrator), parsed));
    EXPECT_EQ(parsed, integrator);
  }
  Integrator unknown{};
  EXPECT_FALSE(skillspace::fromString("euler", unknown));
}
