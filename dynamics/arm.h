// A Kinova-Jaco-like arm for the manipulation tasks of section 6.2 (appendix A.7.1): 6 revolute arm joints
// (base yaw, shoulder pitch, elbow pitch, forearm roll, wrist pitch, hand roll) and a 3-finger hand with one
// actuated hinge per finger. Link lengths and masses follow the Kinova Jaco2 6-DoF spherical-wrist arm
// (j2s6s300); dynamics/README.md lists the sources and the simplifications.
// Joint model:  τ_j = a_j − c_j u_j + τ_stop(q_j, u_j),  a_j ∈ [−τmax_j, τmax_j] (the action),
//   τ_stop = −max(0, k δ (1 + d δ̇)) sign, δ = penetration past the joint limit (Hunt–Crossley stop).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "Simbody.h"

namespace skillspace::dynamics {

constexpr int kArmJoints = 6;
constexpr int kFingerJoints = 3;
constexpr int kArmDofs = kArmJoints + kFingerJoints;

struct ArmConfig {
  // Link lengths, m (Jaco2 D1..D6): base→shoulder, shoulder→elbow, elbow→forearm-roll,
  // forearm-roll→wrist, wrist→hand-roll, hand-roll→palm.
  std::vector<double> link_lengths = {0.2755, 0.41, 0.2073, 0.1038, 0.06, 0.10};
  // Masses, kg: shoulder link, upper arm, forearm, wrist 1, wrist 2, hand (Jaco2 URDF).
  std::vector<double> link_masses = {0.7477, 0.99, 0.6763, 0.4264, 0.4264, 0.99};
  double link_radius = 0.04;      // m, the uniform-cylinder inertia of each link
  double finger_length = 0.08;    // m, proximal + distal phalanx as one rigid link
  double finger_mass = 0.1;       // kg, includes the reflected finger-actuator inertia (see README)
  double finger_open_deg = 30.0;  // outward tilt of an open finger (q = 0)
  double palm_radius = 0.035;     // m, finger hinges on a circle around the hand axis
  double tip_radius = 0.012;      // m, contact spheres on each finger (middle and tip)
  double palm_sphere_radius = 0.035;  // m, the palm's contact sphere
  // Torque bounds, N m: K-75+ actuators (joints 1–3), K-58 (4–6), finger actuators.
  std::vector<double> torque_limits = {30.0, 30.0, 30.0, 6.8, 6.8, 6.8, 1.0, 1.0, 1.0};
  // Joint limits, degrees (lower, upper per joint). Jaco2 joints 2 and 3 stop at ±133° and ±161° about
  // straight; the others are continuous on the robot and bounded here at ±170° (documented).
  std::vector<double> limits_lower_deg = {-170, -133, -161, -170, -170, -170, 0, 0, 0};
  std::vector<double> limits_upper_deg = {170, 133, 161, 170, 170, 170, 75, 75, 75};
  std::vector<double> damping = {0.5, 0.5, 0.5, 0.1, 0.1, 0.1, 0.01, 0.01, 0.01};  // N m s/rad
  double stop_stiffness = 100.0;  // N m/rad
  // s/rad (Hunt–Crossley d). The stop's damping k δ d grows with the penetration δ, and k δ d dt / I must stay
  // below 2 for the fixed step: with d = 0.05 torques at their limits (bang-bang) failed every episode of every
  // scene at 1 ms, with 0.02 about 1 in 10, with 0.01 none (dynamics/README.md, "Joint stops").
  double stop_dissipation = 0.01;

  template <class V>
  void visit(V& v) {
    v.field("arm.link_lengths", link_lengths, 1e-3, 2.0);
    v.field("arm.link_masses", link_masses, 1e-3, 100.0);
    v.field("arm.link_radius", link_radius, 1e-3, 0.5);
    v.field("arm.finger_length", finger_length, 1e-3, 0.5);
    v.field("arm.finger_mass", finger_mass, 1e-4, 10.0);
    v.field("arm.finger_open_deg", finger_open_deg, 0.0, 80.0);
    v.field("arm.palm_radius", palm_radius, 1e-3, 0.2);
    v.field("arm.tip_radius", tip_radius, 1e-3, 0.1);
    v.field("arm.palm_sphere_radius", palm_sphere_radius, 1e-3, 0.2);
    v.field("arm.torque_limits", torque_limits, 0.0, 1e3);
    v.field("arm.limits_lower_deg", limits_lower_deg, -360.0, 360.0);
    v.field("arm.limits_upper_deg", limits_upper_deg, -360.0, 360.0);
    v.field("arm.damping", damping, 0.0, 1e3);
    v.field("arm.stop_stiffness", stop_stiffness, 0.0, 1e7);
    v.field("arm.stop_dissipation", stop_dissipation, 0.0, 1e3);
  }
  void validate() const;  // throws std::invalid_argument naming the key
};

// A contact sphere fixed on an arm body (finger spheres and the palm).
struct ArmSphere {
  SimTK::MobilizedBodyIndex body;
  SimTK::Vec3 p_BS;  // centre in the body frame
  double radius = 0;
};

// The arm's handles inside one MultibodySystem. Joints 0..5 are the arm, 6..8 the fingers.
struct ArmModel {
  std::array<SimTK::MobilizedBody::Pin, kArmDofs> joints;
  SimTK::MobilizedBody hand;
  SimTK::Vec3 p_HE;                // end-effector point (between the fingers) in the hand frame
  std::vector<ArmSphere> spheres;  // palm first, then two per finger
  std::array<double, kArmDofs> q_low{}, q_high{};  // rad
  double total_mass = 0;
  double reach = 0;                // m, the sum of link lengths + finger
};

// Adds the arm to `matter`, the base fixed at the ground origin, z up.
ArmModel addArm(SimTK::SimbodyMatterSubsystem& matter, const ArmConfig& config);

// Joint damping and joint-limit stops as one force element; also reports its potential energy (stops)
// and dissipated power, so the energy balance can be checked.
class ArmJointForces : public SimTK::Force::Custom::Implementation {
 public:
  ArmJointForces(const ArmModel& arm, const ArmConfig& config, bool lossless);
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>& particle_forces, SimTK::Vector& mobility_forces) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State& s) const override;
  // P_diss = c u² + (τ_elastic − τ_stop) u ≥ 0   (stage Velocity)
  double calcDissipatedPower(const SimTK::State& s) const;

 private:
  double calcStop(int j, double q, double u, double* elastic) const;
  const ArmModel& arm_;
  std::array<double, kArmDofs> c_{}, lo_{}, hi_{};
  double k_, d_;
};

// Sets the joint angles (rad) of all nine joints; u = 0.
void setArmPose(const ArmModel& arm, SimTK::State& s, const std::array<double, kArmDofs>& q);
// A comfortable pose: hand pointing down above the table, fingers open.
std::array<double, kArmDofs> getHomePose();

}  // namespace skillspace::dynamics
