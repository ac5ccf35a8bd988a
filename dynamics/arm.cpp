// The Jaco-like arm (section 6.2, A.7.1). See arm.h.
#include "dynamics/arm.h"

#include <cmath>
#include <stdexcept>

namespace skillspace::dynamics {

using SimTK::MobilizedBody;
using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

namespace {
constexpr double kDeg = M_PI / 180.0;

void requireSize(const std::vector<double>& v, std::size_t n, const char* key) {
  if (v.size() != n)
    throw std::invalid_argument(std::string("env.arm.") + key + " must hold " + std::to_string(n) +
                                " values, got " + std::to_string(v.size()));
}
}  // namespace

void ArmConfig::validate() const {
  requireSize(link_lengths, 6, "link_lengths");
  requireSize(link_masses, 6, "link_masses");
  requireSize(torque_limits, kArmDofs, "torque_limits");
  requireSize(limits_lower_deg, kArmDofs, "limits_lower_deg");
  requireSize(limits_upper_deg, kArmDofs, "limits_upper_deg");
  requireSize(damping, kArmDofs, "damping");
  for (int j = 0; j < kArmDofs; ++j)
    if (!(limits_lower_deg[j] < limits_upper_deg[j]))
      throw std::invalid_argument("env.arm.limits_lower_deg[" + std::to_string(j) +
                                  "] must be below env.arm.limits_upper_deg, got " +
                                  std::to_string(limits_lower_deg[j]) + " >= " + std::to_string(limits_upper_deg[j]));
}

namespace {
// A link of mass m extending length L along its +z from the body origin: a uniform cylinder.
SimTK::Body::Rigid makeLink(double m, double L, double r) {
  const Vec3 com(0, 0, L / 2);
  return SimTK::Body::Rigid(
      SimTK::MassProperties(m, com, SimTK::UnitInertia::cylinderAlongZ(r, std::max(L / 2, r)).shiftFromCentroid(com)));
}
// Joint frame whose z (the Pin axis) is the parent's y: a pitch joint.
const Rotation& pitchFrame() {
  static const Rotation R(-M_PI / 2, SimTK::XAxis);
  return R;
}
}  // namespace

ArmModel addArm(SimTK::SimbodyMatterSubsystem& matter, const ArmConfig& c) {
  c.validate();
  ArmModel arm;
  const auto& L = c.link_lengths;
  const auto& m = c.link_masses;
  const double r = c.link_radius;
  MobilizedBody& ground = matter.updGround();

  // Joint 1: base yaw about ground z; the shoulder link rises to the shoulder at height L[0].
  arm.joints[0] = MobilizedBody::Pin(ground, Transform(), makeLink(m[0], L[0], r), Transform());
  // Joint 2: shoulder pitch; the upper arm extends L[1]. q > 0 leans forward (+x at yaw 0).
  arm.joints[1] = MobilizedBody::Pin(arm.joints[0], Transform(pitchFrame(), Vec3(0, 0, L[0])),
                                     makeLink(m[1], L[1], r), Transform(pitchFrame()));
  // Joint 3: elbow pitch; the forearm (to the roll joint) extends L[2].
  arm.joints[2] = MobilizedBody::Pin(arm.joints[1], Transform(pitchFrame(), Vec3(0, 0, L[1])),
                                     makeLink(m[2], L[2], r), Transform(pitchFrame()));
  // Joint 4: forearm roll; the wrist link extends L[3] to the wrist pitch.
  arm.joints[3] = MobilizedBody::Pin(arm.joints[2], Transform(Vec3(0, 0, L[2])), makeLink(m[3], L[3], r * 0.8),
                                     Transform());
  // Joint 5: wrist pitch; L[4] to the hand roll.
  arm.joints[4] = MobilizedBody::Pin(arm.joints[3], Transform(pitchFrame(), Vec3(0, 0, L[3])),
                                     makeLink(m[4], L[4], r * 0.8), Transform(pitchFrame()));
  // Joint 6: hand roll; the hand's palm is L[5] along its z.
  arm.joints[5] = MobilizedBody::Pin(arm.joints[4], Transform(Vec3(0, 0, L[4])), makeLink(m[5], L[5], r),
                                     Transform());
  arm.hand = arm.joints[5];
  const double palm = L[5];
  arm.p_HE = Vec3(0, 0, palm + 0.6 * c.finger_length);
  arm.spheres.push_back({arm.hand.getMobilizedBodyIndex(), Vec3(0, 0, palm - c.palm_sphere_radius * 0.5),
                         c.palm_sphere_radius});

  // Fingers: hinge i on the palm circle at angle φ_i, axis −t̂ (t̂ the circle's tangent) so q > 0 closes.
  // Joint frame J: x = r̂, y = hand z, z = −t̂. In the finger frame F the link points along
  // (sin θ0, cos θ0, 0), θ0 the open tilt: radial component sin(θ0 − q).
  const double phis[kFingerJoints] = {0.0, 150.0 * kDeg, 210.0 * kDeg};  // thumb opposite two fingers
  const double th0 = c.finger_open_deg * kDeg;
  const Vec3 dir_F(std::sin(th0), std::cos(th0), 0);
  const double Lf = c.finger_length;
  // A thin rod along dir_F: G = a·1 + (b − a) d dᵀ about its centre, a = L²/12 + r²/4, b = r²/2.
  const double ra = 0.01, a = Lf * Lf / 12 + ra * ra / 4, b = ra * ra / 2;
  const SimTK::UnitInertia G_centre(a + (b - a) * dir_F[0] * dir_F[0], a + (b - a) * dir_F[1] * dir_F[1], a,
                                    (b - a) * dir_F[0] * dir_F[1], 0, 0);
  const SimTK::Body::Rigid finger(
      SimTK::MassProperties(c.finger_mass, dir_F * (Lf / 2), G_centre.shiftFromCentroid(dir_F * (Lf / 2))));
  for (int i = 0; i < kFingerJoints; ++i) {
    const double phi = phis[i];
    const Vec3 rhat(std::cos(phi), std::sin(phi), 0);
    const Rotation R_HJ(SimTK::UnitVec3(rhat), SimTK::XAxis, Vec3(0, 0, 1), SimTK::YAxis);
    const Transform X_HJ(R_HJ, Vec3(0, 0, palm) + c.palm_radius * rhat);
    arm.joints[kArmJoints + i] = MobilizedBody::Pin(arm.hand, X_HJ, finger, Transform());
    const auto idx = arm.joints[kArmJoints + i].getMobilizedBodyIndex();
    arm.spheres.push_back({idx, dir_F * (0.5 * Lf), c.tip_radius});
    arm.spheres.push_back({idx, dir_F * (Lf - c.tip_radius), c.tip_radius});
  }
  for (int j = 0; j < kArmDofs; ++j) {
    arm.q_low[j] = c.limits_lower_deg[j] * kDeg;
    arm.q_high[j] = c.limits_upper_deg[j] * kDeg;
  }
  arm.total_mass = 0;
  for (double mi : m) arm.total_mass += mi;
  arm.total_mass += kFingerJoints * c.finger_mass;
  arm.reach = L[0] + L[1] + L[2] + L[3] + L[4] + L[5] + Lf;
  return arm;
}

ArmJointForces::ArmJointForces(const ArmModel& arm, const ArmConfig& c, bool lossless)
    : arm_(arm), k_(lossless ? 0.0 : c.stop_stiffness), d_(lossless ? 0.0 : c.stop_dissipation) {
  for (int j = 0; j < kArmDofs; ++j) {
    c_[j] = lossless ? 0.0 : c.damping[j];
    lo_[j] = arm.q_low[j];
    hi_[j] = arm.q_high[j];
  }
}

// τ_stop = −sign · max(0, k δ (1 + d δ̇)); `elastic` receives the conservative part −sign k δ.
double ArmJointForces::calcStop(int j, double q, double u, double* elastic) const {
  *elastic = 0;
  if (k_ <= 0) return 0;
  double delta, rate, sign;
  if (q > hi_[j]) {
    delta = q - hi_[j], rate = u, sign = 1;
  } else if (q < lo_[j]) {
    delta = lo_[j] - q, rate = -u, sign = -1;
  } else {
    return 0;
  }
  *elastic = -sign * k_ * delta;
  return -sign * std::max(0.0, k_ * delta * (1 + d_ * rate));
}

void ArmJointForces::calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&,
                               SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobility_forces) const {
  for (int j = 0; j < kArmDofs; ++j) {
    const auto& mob = arm_.joints[j];
    const double q = mob.getOneQ(s, 0), u = mob.getOneU(s, 0);
    double elastic;
    const double tau = -c_[j] * u + calcStop(j, q, u, &elastic);
    if (tau != 0) mob.applyOneMobilityForce(s, SimTK::MobilizerUIndex(0), tau, mobility_forces);
  }
}

SimTK::Real ArmJointForces::calcPotentialEnergy(const SimTK::State& s) const {
  double e = 0;
  if (k_ <= 0) return 0;
  for (int j = 0; j < kArmDofs; ++j) {
    const double q = arm_.joints[j].getOneQ(s, 0);
    const double delta = q > hi_[j] ? q - hi_[j] : q < lo_[j] ? lo_[j] - q : 0.0;
    e += 0.5 * k_ * delta * delta;
  }
  return e;
}

double ArmJointForces::calcDissipatedPower(const SimTK::State& s) const {
  double p = 0;
  for (int j = 0; j < kArmDofs; ++j) {
    const double q = arm_.joints[j].getOneQ(s, 0), u = arm_.joints[j].getOneU(s, 0);
    double elastic;
    const double stop = calcStop(j, q, u, &elastic);
    p += c_[j] * u * u + (elastic - stop) * u;
  }
  return p;
}

void setArmPose(const ArmModel& arm, SimTK::State& s, const std::array<double, kArmDofs>& q) {
  for (int j = 0; j < kArmDofs; ++j) {
    arm.joints[j].setOneQ(s, 0, q[j]);
    arm.joints[j].setOneU(s, 0, 0.0);
  }
}

std::array<double, kArmDofs> getHomePose() { return {0.0, 0.5, 1.9, 0.0, 0.74, 0.0, 0.0, 0.0, 0.0}; }

}  // namespace skillspace::dynamics
