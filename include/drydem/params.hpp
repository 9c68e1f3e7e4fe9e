// drydem: the physical and numerical parameters that kernels read. Plain data, SI units.
#pragma once
#include "drydem/types.hpp"

namespace drydem {

// Which force terms a scene uses. The pair kernel is instantiated per combination, so a
// scene without friction, rolling, bridges or the plate runs code without those terms.
struct Features {
  bool friction = true;   // tangential spring with Coulomb limit
  bool rolling = true;    // rolling resistance
  bool bridges = false;   // Richefeu liquid bridges between dried particles
  bool wall = true;       // printing plate at z = 0
  bool gravity = true;
  bool drag = true;       // Stokes drag of the background fluid
  bool bodies = false;    // rigid platelets present: body kernels and arrays
  bool binder = false;    // binder bonds between dried particles (kernels/contact_binder.hpp)
};

// Binder bonds (kernels/contact_binder.hpp, docs/model.md section 12).
struct BinderParams {
  Real E = 0;             // bond modulus E_b, Pa
  Real G = 0;             // bond shear modulus E_b / (2 (1 + nu_b)), Pa
  Real radius_ratio = 0;  // lambda: the bond's radius is lambda min(R_i, R_j)
  Real reach = 0;         // a bond forms where the gap d - R_i - R_j is below this, m
  Real sigma_c = 0;       // tensile strength, Pa
  Real tau_c = 0;         // shear strength, Pa
  Real eta = 0;           // the contact viscosity, Pa s (the bond's damping is eta Rb)
  bool on_approach = false;  // false: only at the step the second particle dries; true: any time both are dried
};

struct ContactParams {
  Real E_eff = 0;         // E / (1 - nu^2), Pa
  Real G_eff = 0;         // E / (2 (1 + nu)), Pa
  Real eta_contact = 0;   // contact viscosity of the normal damping, Pa s
  Real mu_coulomb = 0;    // sliding friction coefficient, 1
  Real mu_roll = 0;       // rolling friction lever arm, m
  // Liquid bridge (Richefeu et al. 2006).
  Real bridge_volume = 0; // V_b, m^3
  Real kappa = 0;         // 2 pi gamma cos(theta_s), N/m
  Real d_rupt = 0;        // (1 + theta_s / 2) V_b^(1/3), m
  bool bridge_needs_contact = false;  // bridge forms at contact, ruptures beyond d_rupt
  bool bridge_one_dried = false;      // a bridge needs one dried particle (else both)
  // A scene of one radius, r1 (-1 otherwise; the engine sets it): its pairs' effective radius
  // r1 r1 / (r1 + r1), and the bridge's prefactor kappa R and inverse decay length, as the general
  // path computes them, so such a pair skips two roots and four divisions (the values are the
  // same to the bit). Only a scene whose every particle has radius r1 may set it.
  Real r1 = -1, reff1 = 0, bridge_kR1 = 0, bridge_inv_lambda1 = 0;
  BinderParams binder;
  // Beyond R_i + R_j + pair_reach a pair that holds no bond exerts nothing: the bridge's
  // d_rupt, or the binder's reach where that is larger, m.
  Real pair_reach = 0;
};

struct Box {
  Real lx = 0, ly = 0;    // periodic lengths along x and y, m
  bool periodic_x = true, periodic_y = true;
};

// Per-step values the host sets before each step.
struct StepParams {
  Real dt = 0;            // s
  Real front_z = 0;       // drying front: particles with z above it are dried, m
  Real gx = 0, gy = 0, gz = 0;  // gravity, m/s^2
  Real eta_wet = 0;       // drag viscosity below the front, Pa s
  Real eta_dry = 0;       // drag viscosity above the front, Pa s
  // Free spheres of one radius (drag_r1 > 0; -1 otherwise) and so one inverse mass: the kicks
  // take the drag's rate and exponentials once a viscosity, not once a sphere (the same bits).
  Real drag_r1 = -1, drag_im1 = 0;
  // Binder bonds at drying: a particle less than this above the front dried within the step
  // (2 (front speed + fastest particle) dt; unbounded in the evaluation of the start state,
  // whose dried pairs bond), m.
  Real dry_window = 0;
};

}  // namespace drydem
