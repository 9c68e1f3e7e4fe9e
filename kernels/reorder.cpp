// reorder: the particle store permuted into cell order on the device (gather by perm,
// new index -> old index), for memory locality of the neighbour traversal.
#include "drydem/offload.hpp"
#include "kernels.hpp"

namespace drydem {

// A gather is a load and a store a particle: shared out from this many particles on (the demo's
// 33 gathers a rebuild, 3,110 particles, took 0.29 s in all on 2 threads and 0.12 s on 1).
[[maybe_unused]] constexpr Index kTeamMinGather = 16384;   // unread where a device runs them

void gather_real(const Real* src, Real* dst, const Index* perm, Index n) {
  DRYDEM_FOR_IF(n >= kTeamMinGather, firstprivate(src, dst, perm))
  for (Index i = 0; i < n; ++i) dst[i] = src[perm[i]];
}
void gather_index(const Index* src, Index* dst, const Index* perm, Index n) {
  DRYDEM_FOR_IF(n >= kTeamMinGather, firstprivate(src, dst, perm))
  for (Index i = 0; i < n; ++i) dst[i] = src[perm[i]];
}
void gather_pid(const ParticleId* src, ParticleId* dst, const Index* perm, Index n) {
  DRYDEM_FOR_IF(n >= kTeamMinGather, firstprivate(src, dst, perm))
  for (Index i = 0; i < n; ++i) dst[i] = src[perm[i]];
}

template <class F>
void ParticleStore::for_each_real(F&& f) {
  DeviceArray<Real>* all[] = {&x,  &y,  &z,      &vx,       &vy,          &vz,  &wx, &wy, &wz,
                              &fx, &fy, &fz,     &tx,       &ty,          &tz,  &roll,
                              &radius,  &inv_mass, &inv_inertia, &x0, &y0, &z0, &hs,
                              &wzx, &wzy, &wzz, &ox, &oy, &oz};
  for (auto* a : all) f(*a);
}

void ParticleStore::resize(Index n) {
  n_ = n;
  for_each_real([n](DeviceArray<Real>& a) { a.assign(static_cast<std::size_t>(n), Real(0)); });
  for (auto* a : {&ux, &uy, &uz}) a->assign(static_cast<std::size_t>(n), Real(0));
  id.assign(static_cast<std::size_t>(n), 0);
  body.assign(static_cast<std::size_t>(n), -1);
}

ParticleView ParticleStore::view() const {
  ParticleView v;
  v.n = n_;
  v.x = x.device(); v.y = y.device(); v.z = z.device();
  v.vx = vx.device(); v.vy = vy.device(); v.vz = vz.device();
  v.ux = ux.device(); v.uy = uy.device(); v.uz = uz.device();
  v.wx = wx.device(); v.wy = wy.device(); v.wz = wz.device();
  v.fx = fx.device(); v.fy = fy.device(); v.fz = fz.device();
  v.tx = tx.device(); v.ty = ty.device(); v.tz = tz.device();
  v.roll = roll.device();
  v.radius = radius.device(); v.inv_mass = inv_mass.device(); v.inv_inertia = inv_inertia.device();
  v.x0 = x0.device(); v.y0 = y0.device(); v.z0 = z0.device();
  v.hs = hs.device();
  v.wzx = wzx.device(); v.wzy = wzy.device(); v.wzz = wzz.device();
  v.ox = ox.device(); v.oy = oy.device(); v.oz = oz.device();
  v.id = id.device();
  v.body = body.device();
  return v;
}

std::vector<DeviceArray<Real>*> ParticleStore::real_fields() {
  std::vector<DeviceArray<Real>*> v;
  for_each_real([&](DeviceArray<Real>& a) { v.push_back(&a); });
  return v;
}

void ParticleStore::push_all() {
  for_each_real([](DeviceArray<Real>& a) { a.push(); });
  id.push();
  body.push();
}

void ParticleStore::pull_state() {
  DeviceArray<Real>* s[] = {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz};
  for (auto* a : s) a->pull();
}

void ParticleStore::pull_all() {
  for_each_real([](DeviceArray<Real>& a) { a.pull(); });
  id.pull();
  body.pull();
}

void ParticleStore::reorder(const Index* perm) {
  DeviceArray<Real> tmp(static_cast<std::size_t>(n_));
  auto gather = [&](DeviceArray<Real>& a) {
    gather_real(a.device(), tmp.device(), perm, n_);
    a.swap(tmp);
  };
  for_each_real(gather);
  for (auto* a : {&ux, &uy, &uz}) gather(*a);
  DeviceArray<ParticleId> tid(static_cast<std::size_t>(n_));
  gather_pid(id.device(), tid.device(), perm, n_);
  id.swap(tid);
  DeviceArray<BodyId> tb(static_cast<std::size_t>(n_));
  gather_index(body.device(), tb.device(), perm, n_);
  body.swap(tb);
}

std::size_t ParticleStore::bytes() const {
  return static_cast<std::size_t>(n_) * (31 * sizeof(Real) + sizeof(ParticleId) + sizeof(BodyId));
}

void BodyStore::resize(Index n) {
  n_ = n;
  DeviceArray<Real>* all[] = {&x, &y, &z, &vx, &vy, &vz, &qw, &qx, &qy, &qz, &lx, &ly, &lz, &ix, &iy, &iz,
                              &inv_mass, &fx, &fy, &fz, &tx, &ty, &tz, &roll, &rmax};
  for (auto* a : all) a->assign(static_cast<std::size_t>(n), Real(0));
  member_start.assign(static_cast<std::size_t>(n) + 2, 0);
}

BodyView BodyStore::view() const {
  BodyView v;
  v.n = n_;
  v.x = x.device(); v.y = y.device(); v.z = z.device();
  v.vx = vx.device(); v.vy = vy.device(); v.vz = vz.device();
  v.qw = qw.device(); v.qx = qx.device(); v.qy = qy.device(); v.qz = qz.device();
  v.lx = lx.device(); v.ly = ly.device(); v.lz = lz.device();
  v.ix = ix.device(); v.iy = iy.device(); v.iz = iz.device();
  v.inv_mass = inv_mass.device();
  v.fx = fx.device(); v.fy = fy.device(); v.fz = fz.device();
  v.tx = tx.device(); v.ty = ty.device(); v.tz = tz.device();
  v.roll = roll.device();
  v.rmax = rmax.device();
  v.member_start = member_start.device();
  v.members = members.device();
  return v;
}

std::vector<DeviceArray<Real>*> BodyStore::real_fields() {
  return {&x, &y, &z, &vx, &vy, &vz, &qw, &qx, &qy, &qz, &lx, &ly, &lz, &ix, &iy, &iz,
          &inv_mass, &fx, &fy, &fz, &tx, &ty, &tz, &roll, &rmax};
}

void BodyStore::push_all() {
  for (auto* a : real_fields()) a->push();
}

void BodyStore::pull_all() {
  for (auto* a : real_fields()) a->pull();
}

}  // namespace drydem
