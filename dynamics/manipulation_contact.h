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
// Except the block's own sample points on the floor and on the static boxes (the block resting or sliding
// on the floor, a table, against a wall), which get stiction: a tangential spring to an anchor a (a discrete
// state, updateAnchors() after every accepted integrator step), d = (p − a) projected on the tangent plane:
//   F_s = −k_t d − c_t v_t;  f_t = F_s if |F_s| ≤ μ f_n (stick), else μ f_n F_s/|F_s| (slide; the update
//   then drags a behind p so that k_t |d| = μ f_n), μ = μ_s sticking, μ_d sliding (until |v_t| < v_tr);
//   PE += ½ k_t min(|d|, μ f_n/k_t)²,  P_diss += c_t |v_t|² (stick) or −f_t·v_t (slide).
// Why (the resting block's creep): the regularized law's slope at rest, ∂f_t/∂v = 2 μ_s f_n / v_tr
// (= 2 × max_friction_slope = 40 N s/m when capped), on the 9 bottom points of the 0.1 kg cube acts on its
// sliding coupled with its rocking (a floor point moves at v − ω × h): λ = Σ slope (1/m + h²/I) =
// 360 × 25 = 9000 s⁻¹ with I = (2/3) m h², so the explicit 1 ms velocity update (h λ = 9 > 2) is unstable
// at rest. Round-off (the corners at y ± h round unequally at y = 0.0743) grows into a rocking limit cycle
// that walks ~8 mm/s. A slope small enough to be stable (h λ < 2, cap ≤ 4.4) makes the regularized creep on
// a 10° floor ~6 mm in 2 s; stiction holds a block still under any load below μ_s f_n.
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
  // Stiction of the block's points on the floor and static boxes (the tangential spring above; 0 = the
  // regularized law there too). Explicit-step stability at 1 ms, per point and 9 bottom points, 1/m_eff =
  // 1/m + h²/I = 25 /kg: ω² = 9 k_t · 25 = 2.25e5 s⁻² (h ω = 0.47), 9 c_t · 25 · h = 0.45 < 2, ζ ≈ 0.47;
  // the static deflection under μ_s f_n = 0.11 N is 0.11 mm.
  double stiction_stiffness = 1000.0;  // N/m per point
  double stiction_damping = 2.0;       // N s/m per point

  template <class V>
  void visit(V& v) {
    v.field("contact.stiffness", stiffness, 1.0, 1e9);
    v.field("contact.damping", damping, 0.0, 1e6);
    v.field("contact.mu_static", mu_static, 0.0, 10.0);
    v.field("contact.mu_dynamic", mu_dynamic, 0.0, 10.0);
    v.field("contact.transition_velocity", transition_velocity, 1e-6, 10.0);
    v.field("contact.block_stiffness_scale", block_stiffness_scale, 1e-3, 1e3);
    v.field("contact.max_friction_slope", max_friction_slope, 0.0, 1e9);
    v.field("contact.stiction_stiffness", stiction_stiffness, 0.0, 1e9);
    v.field("contact.stiction_damping", stiction_damping, 0.0, 1e6);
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
  // The stiction anchors' discrete update from an accepted step's state (stage Velocity): a new contact
  // anchors where it touches, a slipping one drags its anchor, a lost one forgets it. calcForce uses the
  // anchors as they are, so call this after every integrator step; clearAnchors() at a reset.
  void updateAnchors(const SimTK::State& s);
  void clearAnchors();
  // Stiction needs an owner that calls updateAnchors after every step (the scene does); off by default,
  // so an element stepped by a plain TimeStepper keeps the regularized law everywhere.
  void enableStiction(bool on) { stiction_enabled_ = on; }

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
  // Stiction anchors of the block's points, index point × (1 + boxes) + surface (0 floor, 1 + b box b).
  struct Anchor {
    bool active = false, sliding = false;
    SimTK::Vec3 a_G{0};
  };
  std::vector<Anchor> anchors_;
  bool stiction_enabled_ = false;
};

}  // namespace skillspace::dynamics
