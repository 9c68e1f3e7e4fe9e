// drydem: the structure-of-arrays particle store and the views kernels receive.
#pragma once
#include <vector>
#include <cstdint>
#include "drydem/device_array.hpp"
#include "drydem/types.hpp"

namespace drydem {

// Raw device pointers to every per-particle field. Kernels take this by value.
struct ParticleView {
  Index n = 0;
  Real *x, *y, *z;          // position, m
  Real *vx, *vy, *vz;       // velocity, m/s (at mid-step between kick_drift and kick)
  Real *ux, *uy, *uz;       // velocity predicted to the end of the step, m/s: what the
                            // velocity-dependent forces see (kick_drift, place_constituents)
  Real *wx, *wy, *wz;       // angular velocity, rad/s
  Real *fx, *fy, *fz;       // force, N (contacts + wall; gravity and drag act in integrate)
  Real *tx, *ty, *tz;       // torque, N m
  Real *roll;               // rolling resistance limit sum(mu_roll f_n), N m
  Real *radius;             // m
  Real *inv_mass;           // 1/kg
  Real *inv_inertia;        // 1/(kg m^2), sphere: 1 / (2/5 m R^2)
  Real *x0, *y0, *z0;       // positions at the last neighbour build
  Real *hs;                 // half the particle's skin at that build, m (Engine::rebuild)
  Real *wzx, *wzy, *wzz;    // tangential spring against the plate, m
  Real *ox, *oy, *oz;       // body-frame offset from the body's centre of mass (constituents), m
  ParticleId* id;           // original id, unchanged by reorders
  BodyId* body;             // -1 free sphere, else platelet index
};

class ParticleStore {
 public:
  void resize(Index n);
  Index size() const { return n_; }
  ParticleView view() const;
  // Field groups for host<->device transfers.
  void push_all();
  void pull_state();   // positions, velocities, angular velocities
  void pull_all();
  // Reorder every field by perm (new index -> old index), on the device.
  void reorder(const Index* perm_device);
  std::size_t bytes() const;
  // Every Real field, in a fixed order (checkpoints).
  std::vector<DeviceArray<Real>*> real_fields();

  DeviceArray<Real> x, y, z, vx, vy, vz, wx, wy, wz, fx, fy, fz, tx, ty, tz, roll;
  DeviceArray<Real> radius, inv_mass, inv_inertia, x0, y0, z0, hs, wzx, wzy, wzz, ox, oy, oz;
  // The predicted velocity: rewritten before every use, so not part of a checkpoint
  // (real_fields), but reordered with the rest.
  DeviceArray<Real> ux, uy, uz;
  DeviceArray<ParticleId> id;
  DeviceArray<BodyId> body;

 private:
  template <class F> void for_each_real(F&& f);
  Index n_ = 0;
};

}  // namespace drydem

namespace drydem {

// Rigid bodies (platelets): pose, momenta, principal inertia, the reduced force and torque,
// and the CSR map body -> constituents (current particle indices, rebuilt at each reorder).
struct BodyView {
  Index n = 0;
  Real *x, *y, *z;          // centre of mass, m
  Real *vx, *vy, *vz;       // m/s
  Real *qw, *qx, *qy, *qz;  // orientation, body -> lab (kernels/quaternion.hpp)
  Real *lx, *ly, *lz;       // angular momentum, lab frame, kg m^2/s
  Real *ix, *iy, *iz;       // principal moments of inertia, body frame, kg m^2
  Real *inv_mass;           // 1/kg
  Real *fx, *fy, *fz;       // reduced force (contacts, drag), N
  Real *tx, *ty, *tz;       // reduced torque about the centre of mass, N m
  Real *roll;               // rolling resistance limit, N m
  Real *rmax;               // largest constituent distance from the centre of mass, m
  Index* member_start;      // n + 2 entries into members (the last bin holds the spheres)
  Index* members;           // particle indices, body by body
};

class BodyStore {
 public:
  void resize(Index n);
  Index size() const { return n_; }
  BodyView view() const;
  void push_all();
  void pull_all();
  // Every Real field, in a fixed order (checkpoints).
  std::vector<DeviceArray<Real>*> real_fields();
  DeviceArray<Real> x, y, z, vx, vy, vz, qw, qx, qy, qz, lx, ly, lz, ix, iy, iz, inv_mass, fx, fy, fz, tx, ty, tz,
      roll, rmax;
  DeviceArray<Index> member_start, members;

 private:
  Index n_ = 0;
};

}  // namespace drydem
