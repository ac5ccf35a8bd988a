// Penalty contact for the manipulation scenes. See manipulation_contact.h for the equations.
#include "dynamics/manipulation_contact.h"

#include <cmath>
#include <stdexcept>

namespace skillspace::dynamics {

using SimTK::Vec3;

void ContactConfig::validate() const {
  if (mu_dynamic > mu_static)
    throw std::invalid_argument("env.contact.mu_dynamic must be <= env.contact.mu_static (" +
                                std::to_string(mu_static) + "), got " + std::to_string(mu_dynamic));
}

struct ManipulationContact::Accum {
  SimTK::Vector_<SimTK::SpatialVec>* body_forces = nullptr;
  double energy = 0;
  double power = 0;
  std::vector<ContactReport>* reports = nullptr;
  std::vector<Anchor>* update_anchors = nullptr;  // updateAnchors: write the anchors, no forces
};

namespace {
// The point p (box frame) inside the box of half extents h: depth and outward normal of the nearest face.
bool findPointInBox(const Vec3& p, const Vec3& h, double* depth, Vec3* n) {
  int axis = -1;
  double best = 1e300;
  for (int i = 0; i < 3; ++i) {
    const double d = h[i] - std::abs(p[i]);
    if (d <= 0) return false;
    if (d < best) best = d, axis = i;
  }
  *depth = best;
  *n = Vec3(0);
  (*n)[axis] = p[axis] >= 0 ? 1 : -1;
  return true;
}

// A sphere (centre p, radius r, box frame) against the box: penetration, normal (box → sphere), and the
// contact point on the box surface.
bool findSphereBox(const Vec3& p, double r, const Vec3& h, double* depth, Vec3* n, Vec3* point) {
  Vec3 q;
  bool outside = false;
  for (int i = 0; i < 3; ++i) {
    q[i] = std::clamp(p[i], -h[i], h[i]);
    outside |= q[i] != p[i];
  }
  if (outside) {
    const Vec3 diff = p - q;
    const double dist = diff.norm();
    if (dist >= r || dist == 0) return false;
    *n = diff / dist, *depth = r - dist, *point = q;
    return true;
  }
  double d;
  findPointInBox(p, h, &d, n);
  *depth = r + d;
  *point = p + d * *n;
  return true;
}

void addSamples(const Vec3& h, std::vector<Vec3>* out, double spacing) {
  // Corners, then points along the 12 edges at most `spacing` apart, then face centres.
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2)
      for (int sz = -1; sz <= 1; sz += 2) out->push_back(Vec3(sx * h[0], sy * h[1], sz * h[2]));
  for (int axis = 0; axis < 3; ++axis) {
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const int n = std::max(1, static_cast<int>(std::ceil(2 * h[axis] / spacing)));
    for (int s1 = -1; s1 <= 1; s1 += 2)
      for (int s2 = -1; s2 <= 1; s2 += 2)
        for (int k = 1; k < n + (n == 1 ? 1 : 0); ++k) {
          Vec3 p;
          p[axis] = n == 1 ? 0.0 : -h[axis] + 2 * h[axis] * k / n;
          p[a1] = s1 * h[a1], p[a2] = s2 * h[a2];
          out->push_back(p);
        }
  }
  for (int axis = 0; axis < 3; ++axis)
    for (int s = -1; s <= 1; s += 2) {
      Vec3 p(0);
      p[axis] = s * h[axis];
      out->push_back(p);
    }
}
}  // namespace

ManipulationContact::ManipulationContact(const SimTK::SimbodyMatterSubsystem& matter, const ContactConfig& config,
                                         std::vector<ArmSphere> spheres, SimTK::MobilizedBodyIndex block,
                                         const Vec3& block_half, std::vector<StaticBox> boxes)
    : matter_(matter), cfg_(config), spheres_(std::move(spheres)), block_(block), block_half_(block_half),
      boxes_(std::move(boxes)), active_(boxes_.size(), 1) {
  cfg_.validate();
  addSamples(block_half_, &block_points_, 1e9);  // corners, edge midpoints, face centres
  const double spacing = block_half_.norm();       // the block cannot slip between two samples
  for (const auto& b : boxes_) {
    std::vector<Vec3> local, ground;
    addSamples(b.half, &local, spacing);
    for (const auto& p : local) ground.push_back(b.X_GC * p);
    box_points_.push_back(std::move(ground));
  }
  anchors_.resize(block_points_.size() * (1 + boxes_.size()));
}

void ManipulationContact::updateAnchors(const SimTK::State& s) {
  if (lossless_ || !stiction_enabled_ || cfg_.stiction_stiffness <= 0) return;
  std::vector<Anchor> next(anchors_.size());  // a contact not seen in this state is lost
  Accum acc;
  acc.update_anchors = &next;
  visitContacts(s, acc);
  anchors_ = std::move(next);
}

void ManipulationContact::clearAnchors() {
  for (Anchor& a : anchors_) a = Anchor();
}

void ManipulationContact::visitContacts(const SimTK::State& s, Accum& acc) const {
  const SimTK::MobilizedBody& blk = matter_.getMobilizedBody(block_);
  const SimTK::Transform& X_GK = blk.getBodyTransform(s);
  const double k_block = cfg_.stiffness * cfg_.block_stiffness_scale;

  // A body's pose and spatial velocity, fetched at its first contact and once per call (each Simbody
  // accessor is a cache look-up); ground (index 0) is at rest.
  struct Kin {
    const SimTK::MobilizedBody* body = nullptr;
    const SimTK::State* state = nullptr;
    SimTK::MobilizedBodyIndex index;
    bool fetched = false;
    Vec3 p_GB{0}, w_GB{0}, v_GB{0};
    Kin(const SimTK::MobilizedBody& B, const SimTK::State& st) : body(&B), state(&st), index(B.getMobilizedBodyIndex()) {
      fetched = index == 0;
    }
    Vec3 calcVelocity(const Vec3& P_G) {
      fetch();
      return v_GB + w_GB % (P_G - p_GB);
    }
    void fetch() {
      if (fetched) return;
      fetched = true;
      p_GB = body->getBodyOriginLocation(*state);
      const SimTK::SpatialVec& V = body->getBodyVelocity(*state);
      w_GB = V[0], v_GB = V[1];
    }
  };
  Kin ground(matter_.getGround(), s), block(blk, s);
  // The force F at P_G on body B, as Simbody's applyForceToBodyPoint adds it (moment about B's origin).
  const auto apply = [&acc](Kin& B, const Vec3& P_G, const Vec3& F) {
    if (B.index != 0) (*acc.body_forces)[B.index] += SimTK::SpatialVec((P_G - B.p_GB) % F, F);
  };

  // One contact: body A is pushed along n_G at P_G, body B the other way.
  // anchor: the stiction anchor's index (a block point on the floor or a static box), or −1.
  const bool stiction = !lossless_ && stiction_enabled_ && cfg_.stiction_stiffness > 0;
  auto contact = [&](Kin& A, Kin& B, const Vec3& P_G, const Vec3& n_G, double delta, double k, int anchor = -1) {
    const Vec3 v = A.calcVelocity(P_G) - B.calcVelocity(P_G);
    const double vn = ~v * n_G;
    const double rate = -vn;  // δ̇
    const double c = lossless_ ? 0.0 : cfg_.damping;
    const double fn = std::max(0.0, k * delta + c * rate);
    const Vec3 vt = v - vn * n_G;
    const double slip = vt.norm();
    if (stiction && anchor >= 0) {
      // Stiction (header): the spring to the anchor, capped at the Coulomb limit. The previous anchor
      // comes from anchors_ (calcForce) or, in updateAnchors, from the state of record it is rewritten in.
      const Anchor& old = anchors_[anchor];
      const double kt = cfg_.stiction_stiffness;
      Vec3 d(0);
      if (old.active) d = P_G - old.a_G, d -= (~d * n_G) * n_G;
      const Vec3 Fs = -kt * d - cfg_.stiction_damping * vt;
      const double fs = Fs.norm();
      const bool sliding = fs > cfg_.mu_static * fn || (old.sliding && slip > cfg_.transition_velocity);
      const double limit = (sliding ? cfg_.mu_dynamic : cfg_.mu_static) * fn;
      const bool slips = fs > limit;
      const Vec3 Ft = slips ? (limit / fs) * Fs : Fs;
      if (acc.update_anchors) {
        Anchor& nw = (*acc.update_anchors)[anchor];
        nw.active = fn > 0;
        nw.sliding = sliding;
        const double dn = d.norm();
        // Drag the anchor so that the spring alone holds at most the limit: k_t |d| ≤ μ f_n.
        nw.a_G = !old.active ? P_G : (kt * dn > limit ? P_G - (limit / (kt * dn)) * d : old.a_G);
        return;
      }
      const double dc = std::min(d.norm(), limit / kt);
      acc.energy += 0.5 * k * delta * delta + 0.5 * kt * dc * dc;
      acc.power += (fn - k * delta) * rate + (slips ? -(~Ft * vt) : cfg_.stiction_damping * (~vt * vt));
      if (acc.body_forces) {
        const Vec3 F = fn * n_G + Ft;
        apply(A, P_G, F);
        apply(B, P_G, -F);
      }
      if (acc.reports) acc.reports->push_back({P_G, n_G, fn, Ft.norm(), slip});
      return;
    }
    if (acc.update_anchors) return;
    double mu = 0;
    if (!lossless_ && slip > 0) {
      const double v_tr = cfg_.max_friction_slope > 0
                              ? std::max(cfg_.transition_velocity, cfg_.mu_static * fn / cfg_.max_friction_slope)
                              : cfg_.transition_velocity;
      const double vr = slip / v_tr;
      mu = vr < 1 ? cfg_.mu_static * (2 - vr) * vr
                  : cfg_.mu_dynamic + (cfg_.mu_static - cfg_.mu_dynamic) / (1 + (vr - 1) * (vr - 1));
    }
    const double ft = mu * fn;
    acc.energy += 0.5 * k * delta * delta;
    acc.power += (fn - k * delta) * rate + ft * slip;
    if (acc.body_forces) {
      Vec3 F = fn * n_G;
      if (slip > 0) F -= (ft / slip) * vt;
      apply(A, P_G, F);
      apply(B, P_G, -F);
    }
    if (acc.reports) acc.reports->push_back({P_G, n_G, fn, ft, slip});
  };

  double depth;
  Vec3 n, pt;
  const int n_surfaces = 1 + static_cast<int>(boxes_.size());
  for (const ArmSphere& sp : spheres_) {
    if (acc.update_anchors) break;  // no stiction on the hand
    const SimTK::MobilizedBody& body = matter_.getMobilizedBody(sp.body);
    const Vec3 c_G = body.getBodyTransform(s) * sp.p_BS;
    Kin kin(body, s);
    // vs the floor z = 0
    if (c_G[2] < sp.radius)
      contact(kin, ground, Vec3(c_G[0], c_G[1], 0), Vec3(0, 0, 1), sp.radius - c_G[2], cfg_.stiffness);
    // vs the block
    const Vec3 c_K = ~X_GK * c_G;
    if (c_K.norm() < sp.radius + block_half_.norm() && findSphereBox(c_K, sp.radius, block_half_, &depth, &n, &pt))
      contact(kin, block, X_GK * pt, X_GK.R() * n, depth, cfg_.stiffness);
    // vs static boxes
    for (std::size_t b = 0; b < boxes_.size(); ++b) {
      if (!active_[b]) continue;
      const Vec3 c_C = ~boxes_[b].X_GC * c_G;
      if (c_C.norm() > sp.radius + boxes_[b].half.norm()) continue;
      if (findSphereBox(c_C, sp.radius, boxes_[b].half, &depth, &n, &pt))
        contact(kin, ground, boxes_[b].X_GC * pt, boxes_[b].X_GC.R() * n, depth, cfg_.stiffness);
    }
  }
  // Block points vs the floor.
  for (std::size_t i = 0; i < block_points_.size(); ++i) {
    const Vec3 p_G = X_GK * block_points_[i];
    if (p_G[2] < 0) contact(block, ground, p_G, Vec3(0, 0, 1), -p_G[2], k_block, static_cast<int>(i) * n_surfaces);
  }
  // Block vs static boxes, both ways.
  const double r_block = block_half_.norm();
  for (std::size_t b = 0; b < boxes_.size(); ++b) {
    if (!active_[b]) continue;
    const StaticBox& box = boxes_[b];
    if ((X_GK.p() - box.X_GC.p()).norm() > r_block + box.half.norm()) continue;
    for (std::size_t i = 0; i < block_points_.size(); ++i) {
      const Vec3 p_G = X_GK * block_points_[i];
      if (findPointInBox(~box.X_GC * p_G, box.half, &depth, &n))
        contact(block, ground, p_G, box.X_GC.R() * n, depth, k_block, static_cast<int>(i) * n_surfaces + 1 + static_cast<int>(b));
    }
    for (const Vec3& p_G : box_points_[b]) {
      if ((p_G - X_GK.p()).norm() > r_block) continue;
      if (findPointInBox(~X_GK * p_G, block_half_, &depth, &n)) contact(ground, block, p_G, X_GK.R() * n, depth, k_block);
    }
  }
}

void ManipulationContact::calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                                    SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector&) const {
  Accum acc;
  acc.body_forces = &body_forces;
  visitContacts(s, acc);
}

SimTK::Real ManipulationContact::calcPotentialEnergy(const SimTK::State& s) const {
  Accum acc;
  visitContacts(s, acc);
  return acc.energy;
}

double ManipulationContact::calcDissipatedPower(const SimTK::State& s) const {
  Accum acc;
  visitContacts(s, acc);
  return acc.power;
}

std::vector<ContactReport> ManipulationContact::findContacts(const SimTK::State& s) const {
  std::vector<ContactReport> out;
  Accum acc;
  acc.reports = &out;
  visitContacts(s, acc);
  return out;
}

}  // namespace skillspace::dynamics
