// Contact for the manipulation scenes (section 6.2): a penalty force element written for this project,
// because Simbody 3.7's contact tracker ignores sphere–Brick pairs and its mesh route (elastic foundation)
// is slow; dynamics/README.md, "Contact", has the measurements behind the choice.
// Pairs: hand spheres vs the block (an oriented box), the floor (z = 0) and the static boxes (walls,
// L-wall, table); block sample points (corners, edge midpoints, face centres) vs the floor and the static
// boxes; static-box sample points (corners, edge points) vs the block.
// Per contact, δ penetration, n normal, v the relative velocity of the pushed body at the contact point:
//   f_n = max(0, k δ + c δ̇)                            (Kelvin–Voigt, push only)
//   f_t = −μ(|v_t|) f_n v_t/|v_t|,  μ(v) = μ_s (2 − v/v_tr) v/v_tr  for v < v_tr,
//         v_tr = max(transition_velocity, μ_s f_n / max_friction_slope)
//         μ_d + (μ_s − μ_d)/(1 + (v/v_tr − 1)²) beyond  (regularized Coulomb; no true stiction)
//   PE = ½ k δ²,   P_diss = (f_n − k δ) δ̇ + μ f_n |v_t| ≥ 0
#pragma once

#include <string>
#include <vector>

#include "Simbody.h"
#include "dynamics/arm.h"

namespace skillspace::dynamics {

struct ContactConfig {
  double stiffness = 5e3;            // N/m per contact point
  double damping = 10.0;             // N s/m per contact point
  double mu_static = 1.0;
  double mu_dynamic = 0.8;
  double transition_velocity = 0.005; // m/s (README, "Contact": creep vs this)
  double block_stiffness_scale = 1.0; // block-vs-static pairs use stiffness × this
  // Cap on the friction's slope μ_s f_n / v_tr (N s/m): under heavy load the transition velocity grows to
  // μ_s f_n / cap, so the fixed-step integrator stays stable on the light fingers (0 disables the cap).
  double max_friction_slope = 20.0;

  template <class V>
  void visit(V& v) {
    v.field("contact.stiffness", stiffness, 1.0, 1e9);
    v.field("contact.damping", damping, 0.0, 1e6);
    v.field("contact.mu_static", mu_static, 0.0, 10.0);
    v.field("contact.mu_dynamic", mu_dynamic, 0.0, 10.0);
    v.field("contact.transition_velocity", transition_velocity, 1e-6, 10.0);
    v.field("contact.block_stiffness_scale", block_stiffness_scale, 1e-3, 1e3);
    v.field("contact.max_friction_slope", max_friction_slope, 0.0, 1e9);
  }
  void validate() const;
};

// A fixed box in ground: walls, the L-wall's legs, the table.
struct StaticBox {
  std::string name;
  SimTK::Transform X_GC;   // box centre and orientation
  SimTK::Vec3 half;        // half extents
};

// One active contact, for tests and figures.
struct ContactReport {
  SimTK::Vec3 p_GP;        // contact point
  SimTK::Vec3 n_G;         // normal (on the first body)
  double f_normal = 0;
  double f_tangent = 0;
  double slip_speed = 0;
};

class ManipulationContact : public SimTK::Force::Custom::Implementation {
 public:
  ManipulationContact(const SimTK::SimbodyMatterSubsystem& matter, const ContactConfig& config,
                      std::vector<ArmSphere> spheres, SimTK::MobilizedBodyIndex block, const SimTK::Vec3& block_half,
                      std::vector<StaticBox> boxes);
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>& particle_forces, SimTK::Vector& mobility_forces) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State& s) const override;
  double calcDissipatedPower(const SimTK::State& s) const;  // stage Velocity
  std::vector<ContactReport> findContacts(const SimTK::State& s) const;

  // Which static boxes take part (a task's obstacles); changing it changes the dynamics: re-initialize
  // the integrator afterwards (the scene does so in reset).
  void setBoxActive(int i, bool active) { active_.at(i) = active; }
  void setLossless(bool lossless) { lossless_ = lossless; }
  const std::vector<StaticBox>& getBoxes() const { return boxes_; }
  bool isBoxActive(int i) const { return active_.at(i); }

 private:
  struct Accum;
  void visitContacts(const SimTK::State& s, Accum& acc) const;
  const SimTK::SimbodyMatterSubsystem& matter_;
  ContactConfig cfg_;
  std::vector<ArmSphere> spheres_;
  SimTK::MobilizedBodyIndex block_;
  SimTK::Vec3 block_half_;
  std::vector<StaticBox> boxes_;
  std::vector<char> active_;
  std::vector<SimTK::Vec3> block_points_;            // in the block frame
  std::vector<std::vector<SimTK::Vec3>> box_points_;  // in ground, per box
  bool lossless_ = false;
};

}  // namespace skillspace::dynamics
