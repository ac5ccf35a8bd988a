// Contact alternatives for the manipulation scenes (dynamics/README.md, "Contact:
// alternatives measured"): a 5 cm, 0.1 kg block on a floor and a 1.2 cm fingertip-like sphere, with
//   penalty      the project's ManipulationContact (sample points vs the floor, sphere vs oriented box)
//   mesh-rN      Simbody's ElasticFoundationForce, the block a ContactGeometry::TriangleMesh from
//                PolygonalMesh::createBrickMesh(half, N) against a HalfSpace floor and a Sphere pusher
//   hc-corners   Simbody's HuntCrossleyForce, 8 corner spheres (r = 5 mm) against a HalfSpace (no pushing:
//                a pusher at the block's mid-height passes between the corner spheres)
// and the integrators semi-explicit Euler (1 ms), RK-Merson and CPodes (accuracy 1e-3, steps ≤ 20 ms).
// Per combination: CPU control steps/s (20 Hz) of the resting block and of a push (the sphere on a slider
// prescribed at 5 cm/s for 2 s), the resting penetration after 1 s, the creep in 2 s on a floor tilted 10°
// (μ_s = 1, after 0.5 s of settling), and the energy drift max|E − E0| / E_ref of a lossless 5 mm drop over
// 1 s (E_ref = m g · 2h + the largest kinetic energy). Prints a table; label slow (not in CI).
#include <gtest/gtest.h>

#include <time.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "Simbody.h"
#include "dynamics/manipulation_contact.h"

namespace skillspace::dynamics {
namespace {

using SimTK::Vec3;

constexpr double kHalf = 0.025, kMass = 0.1, kSphereRadius = 0.012, kG = 9.81;

double getThreadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

enum class Scenario { Rest, Incline, Drop, Push };

struct Model {
  std::string name;
  int mesh_resolution = -1;  // ≥ 0: elastic foundation on a brick mesh of this resolution
  bool hunt_crossley = false;
};

// One block (and, for Push, a slider-mounted sphere) with one contact model.
struct Rig {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::GeneralContactSubsystem contacts{system};
  SimTK::MobilizedBody::Free block;
  SimTK::MobilizedBody::Slider pusher;
  SimTK::State state;

  Rig(const Model& m, Scenario sc) {
    const bool lossless = sc == Scenario::Drop;
    const double tilt = sc == Scenario::Incline ? 10.0 * M_PI / 180.0 : 0.0;
    SimTK::Force::Gravity(forces, matter, SimTK::UnitVec3(0, std::sin(tilt), -std::cos(tilt)), kG);
    const SimTK::Body::Rigid body(SimTK::MassProperties(kMass, Vec3(0), SimTK::UnitInertia::brick(kHalf, kHalf, kHalf)));
    block = SimTK::MobilizedBody::Free(matter.Ground(), SimTK::Transform(), body, SimTK::Transform());
    // The pusher: a sphere on an x slider at the block's centre height, 1 cm behind the block.
    const SimTK::Body::Rigid ball(SimTK::MassProperties(0.05, Vec3(0), SimTK::UnitInertia::sphere(kSphereRadius)));
    const double x0 = sc == Scenario::Push ? -(kHalf + kSphereRadius + 0.01) : -0.3;
    pusher = SimTK::MobilizedBody::Slider(matter.Ground(), SimTK::Transform(Vec3(x0, 0, kHalf)), ball,
                                          SimTK::Transform());
    SimTK::Motion::Steady(pusher, sc == Scenario::Push ? 0.05 : 0.0);

    // Matched to the penalty defaults: k = 5000 N/m per point (9 points on the bottom face: 45 kN/m, i.e.
    // 1.8e7 N/m³ over the 25 cm² face), μ_s = 1, μ_d = 0.8, v_tr = 5 mm/s.
    const double mu_s = lossless ? 0.0 : 1.0, mu_d = lossless ? 0.0 : 0.8, v_tr = 0.005;
    const SimTK::Transform floor_frame(SimTK::Rotation(M_PI / 2, SimTK::YAxis), Vec3(0));  // solid z < 0
    if (m.mesh_resolution >= 0) {
      const SimTK::ContactSetIndex set = contacts.createContactSet();
      contacts.addBody(set, block,
                       SimTK::ContactGeometry::TriangleMesh(
                           SimTK::PolygonalMesh::createBrickMesh(Vec3(kHalf), m.mesh_resolution)),
                       SimTK::Transform());
      contacts.addBody(set, matter.updGround(), SimTK::ContactGeometry::HalfSpace(), floor_frame);
      contacts.addBody(set, pusher, SimTK::ContactGeometry::Sphere(kSphereRadius), SimTK::Transform());
      SimTK::ElasticFoundationForce ef(forces, contacts, set);
      ef.setBodyParameters(SimTK::ContactSurfaceIndex(0), 45e3 / (4 * kHalf * kHalf), lossless ? 0.0 : 1.0, mu_s,
                           mu_d, 0.0);
      ef.setTransitionVelocity(v_tr);
    } else if (m.hunt_crossley) {
      const SimTK::ContactSetIndex set = contacts.createContactSet();
      const double r = 0.005, c = kHalf - r;
      for (int sx = -1; sx <= 1; sx += 2)
        for (int sy = -1; sy <= 1; sy += 2)
          for (int sz = -1; sz <= 1; sz += 2)
            contacts.addBody(set, block, SimTK::ContactGeometry::Sphere(r), SimTK::Transform(Vec3(sx * c, sy * c, sz * c)));
      contacts.addBody(set, matter.updGround(), SimTK::ContactGeometry::HalfSpace(), floor_frame);
      SimTK::HuntCrossleyForce hc(forces, contacts, set);
      for (int i = 0; i < 9; ++i)
        hc.setBodyParameters(SimTK::ContactSurfaceIndex(i), 1e7, lossless ? 0.0 : 1.0, mu_s, mu_d, 0.0);
      hc.setTransitionVelocity(v_tr);
    } else {
      ContactConfig cc;
      cc.transition_velocity = v_tr;
      auto* penalty = new ManipulationContact(matter, cc, {{pusher.getMobilizedBodyIndex(), Vec3(0), kSphereRadius}},
                                              block.getMobilizedBodyIndex(), Vec3(kHalf), {});
      penalty->setLossless(lossless);
      SimTK::Force::Custom(forces, penalty);
    }
    system.realizeTopology();
    state = system.getDefaultState();
    // At rest on the floor (Drop: 5 mm above it).
    block.setQToFitTranslation(state, Vec3(0, 0, kHalf + (sc == Scenario::Drop ? 0.005 : 0.0)));
  }
};

std::unique_ptr<SimTK::Integrator> makeIntegrator(const std::string& name, const SimTK::System& sys) {
  std::unique_ptr<SimTK::Integrator> in;
  if (name == "semi-explicit-euler") return std::make_unique<SimTK::SemiExplicitEulerIntegrator>(sys, 1e-3);
  if (name == "rk-merson") in = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(sys);
  else in = std::make_unique<SimTK::CPodesIntegrator>(sys, SimTK::CPodes::BDF, SimTK::CPodes::Newton);
  in->setAccuracy(1e-3);
  in->setMaximumStepSize(0.02);
  return in;
}

struct Result {
  double value = NAN;          // the scenario's measure
  double steps_per_s = NAN;    // CPU control steps/s (20 Hz)
  double internal_steps = NAN; // integrator steps per control step
  std::string error;
};

// Runs a scenario for `duration` s of simulated time in 20 Hz control steps.
Result run(const Model& m, const std::string& integrator, Scenario sc) {
  Rig rig(m, sc);
  auto integ = makeIntegrator(integrator, rig.system);
  Result r;
  try {
    SimTK::TimeStepper ts(rig.system, *integ);
    ts.initialize(rig.state);
    const double settle = sc == Scenario::Incline ? 0.5 : 0.0;
    const double duration = sc == Scenario::Incline ? 2.5 : sc == Scenario::Push ? 2.0 : 1.0;
    const auto energy = [&] {
      const SimTK::State& s = integ->getState();
      rig.system.realize(s, SimTK::Stage::Dynamics);
      return rig.system.calcEnergy(s);
    };
    const double e0 = energy();
    double max_de = 0, max_ke = 0;
    Vec3 p_settled = rig.block.getBodyOriginLocation(integ->getState());
    const int steps = static_cast<int>(std::lround(duration / 0.05));
    const double t0 = getThreadCpuSeconds();
    double cpu = 0;
    for (int k = 1; k <= steps; ++k) {
      ts.stepTo(0.05 * k);
      if (sc == Scenario::Drop) {
        const SimTK::State& s = integ->getState();
        rig.system.realize(s, SimTK::Stage::Velocity);
        max_ke = std::max(max_ke, rig.system.calcKineticEnergy(s));
        max_de = std::max(max_de, std::abs(energy() - e0));
      }
      if (std::abs(0.05 * k - settle) < 1e-9) p_settled = rig.block.getBodyOriginLocation(integ->getState());
    }
    cpu = getThreadCpuSeconds() - t0;
    const Vec3 p = rig.block.getBodyOriginLocation(integ->getState());
    if (!p.isFinite()) throw std::runtime_error("non-finite state");
    r.steps_per_s = steps / cpu;
    r.internal_steps = static_cast<double>(integ->getNumStepsTaken()) / steps;
    switch (sc) {
      case Scenario::Rest: r.value = kHalf - p[2]; break;  // penetration (the block stays level)
      case Scenario::Incline: r.value = (p - p_settled).norm(); break;
      case Scenario::Drop: r.value = max_de / (kMass * kG * 2 * kHalf + max_ke); break;
      case Scenario::Push: r.value = p[0]; break;  // how far the block was pushed
    }
  } catch (const std::exception& e) {
    r.error = e.what();
    r.error = r.error.substr(0, r.error.find('\n'));
  }
  return r;
}

std::string format(double value, const char* fmt) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, value);
  return buf;
}
std::string format(const Result& r, double scale, const char* fmt) {
  if (!r.error.empty() || !std::isfinite(r.value)) return "failed";
  return format(scale * r.value, fmt);
}

TEST(ContactAlternatives, MeasuresPenaltyMeshAndHuntCrossleyWithThreeIntegrators) {
  const std::vector<Model> models = {{"penalty", -1, false},  {"mesh-r0", 0, false}, {"mesh-r1", 1, false},
                                     {"mesh-r3", 3, false},   {"hc-corners", -1, true}};
  const std::vector<std::string> integrators = {"semi-explicit-euler", "rk-merson", "cpodes"};
  std::printf("%-11s %-20s %10s %10s %12s %12s %11s %12s %10s\n", "model", "integrator", "rest st/s", "push st/s",
              "int.st/ctrl", "penetr. um", "creep mm/2s", "drop dE/Eref", "pushed mm");
  for (const Model& m : models)
    for (const std::string& in : integrators) {
      const Result rest = run(m, in, Scenario::Rest), incline = run(m, in, Scenario::Incline),
                   drop = run(m, in, Scenario::Drop);
      const Result push = m.hunt_crossley ? Result{} : run(m, in, Scenario::Push);
      std::printf("%-11s %-20s %10s %10s %12s %12s %11s %12s %10s\n", m.name.c_str(), in.c_str(),
                  rest.error.empty() ? std::to_string(static_cast<int>(rest.steps_per_s)).c_str() : "failed",
                  m.hunt_crossley ? "-" : push.error.empty() ? std::to_string(static_cast<int>(push.steps_per_s)).c_str() : "failed",
                  format(rest.internal_steps, "%.1f").c_str(), format(rest, 1e6, "%.1f").c_str(),
                  format(incline, 1e3, "%.2f").c_str(), format(drop, 1, "%.1e").c_str(),
                  m.hunt_crossley ? "-" : format(push, 1e3, "%.1f").c_str());
      for (const Result* r : {&rest, &incline, &drop, &push})
        if (!r->error.empty()) std::printf("    %s %s: %s\n", m.name.c_str(), in.c_str(), r->error.c_str());
      if (m.name == "penalty" && in == "semi-explicit-euler") {
        // The production choice meets the criteria here too.
        EXPECT_TRUE(rest.error.empty() && incline.error.empty() && push.error.empty());
        EXPECT_LT(rest.value, 1e-4);
        EXPECT_LT(incline.value, 5e-3);
        EXPECT_GT(push.value, 0.05);  // pushed ≥ 5 cm of the ~9 cm the slider travels after contact
      }
    }
}

}  // namespace
}  // namespace skillspace::dynamics
