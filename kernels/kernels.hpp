// drydem: the kernel entry points, one pipeline stage a file (cell_sort, neighbor_build,
// pair_forces, reorder, integrate). Host code calls these; each runs as one offloaded
// region (or host OpenMP loop) over device-resident data.
#pragma once
#include <array>
#include <cstdint>
#include <utility>
#include <vector>
#include "drydem/offload.hpp"
#include "drydem/params.hpp"
#include "drydem/store.hpp"
#include "cell_grid.hpp"

namespace drydem {

// Full Verlet list with contact history; slot (i, k) is at nb_slot(nl, i, k).
struct NeighborView {
  Index n = 0, max_nb = 0;
  bool half = false;     // host only: each pair once, at the smaller index
  Index* nbr;            // neighbour index per slot
  Index* count;          // neighbours of each particle (may exceed max_nb: overflow)
  Index* row;            // host: the slot of each particle's first neighbour (nb_slot)
  Real *zx, *zy, *zz;    // tangential spring per slot, m
  std::uint8_t* flag;    // the kFlag bits below
  // Binder bond per slot (null without binder): rest length, shear displacement, bending
  // rotation, twist (kernels/contact_binder.hpp).
  Real *bl = nullptr, *bsx = nullptr, *bsy = nullptr, *bsz = nullptr;
  Real *bpx = nullptr, *bpy = nullptr, *bpz = nullptr, *btw = nullptr;
};

// Where slot (i, k), particle i's k-th neighbour, lives. On a device, k * n + i: threads of
// neighbouring particles read neighbouring addresses. On the host, row[i] + k: a thread walks
// one particle's neighbours, which are one run of memory, and the build packs the rows of the
// particles it takes one after another (neighbor_build), so the pair pass streams the listed
// slots alone, not the max_nb - count unused ones of each row as well (a few streams for the
// prefetcher, none of them padded). A row holds at most max_nb slots; an allocated list's
// rows are i * max_nb until its first build. A checkpoint stores the device order on both
// (host/engine.cpp, save).
DRYDEM_INLINE Index nb_slot(const NeighborView& nl, Index i, Index k) {
  return kOffload ? k * nl.n + i : nl.row[i] + k;
}

// The neighbours listed in particle i's slots: its count, which a build that overflowed
// leaves above max_nb.
DRYDEM_INLINE Index listed(const NeighborView& nl, Index i) {
  return nl.count[i] < nl.max_nb ? nl.count[i] : nl.max_nb;
}

// NeighborView::flag bits.
constexpr std::uint8_t kFlagBridge = 1;       // bridge formed (bridges that need a prior contact)
constexpr std::uint8_t kFlagBond = 2;         // binder bond intact
constexpr std::uint8_t kFlagBondBroken = 4;   // binder bond broken (no new bond while the pair is listed)
constexpr std::uint8_t kFlagBondDecided = 8;  // the pair was both dried: a bond formed then or never

// The cell list's device arrays (owned by the host's CellList, host/cell_list.hpp): per
// particle its cell; per cell its count, its first sorted slot (cells + 1 entries) and the
// scatter's cursor; order maps a sorted slot to its particle; block_sums is the scan's scratch.
struct CellListView {
  CellGrid grid;
  Index* cell = nullptr;
  Index* count = nullptr;
  Index* start = nullptr;
  Index* cursor = nullptr;
  Index* order = nullptr;
  Index* block_sums = nullptr;
  Index nblocks = 0;
};

// cell_sort: count, exclusive scan, scatter. Fills the cell list, ordered by cell and, inside
// a cell, by particle id so the result does not depend on thread timing.
void cell_sort(ParticleView p, CellListView cl);
// The three passes on any integer key in [0, nbins): order lists the entries bin by bin,
// by id inside each of the first nsorted bins (all by default); start has nbins + 1 entries.
void bin_sort(const Index* key, const ParticleId* id, Index n, Index nbins, Index* count, Index* start,
              Index* cursor, Index* order, Index* block_sums, Index nblocks, Index nsorted = -1);
// Key of each particle for the body -> constituents map: its body, or nbodies for a sphere.
void body_keys(ParticleView p, Index nbodies, Index* key);
// Exclusive scan of n entries; out has n + 1 entries, out[n] the total.
void exclusive_scan(const Index* in, Index* out, Index n, Index* block_sums, Index nblocks);

// reorder: gathers one field by perm (new -> old) into tmp.
void gather_real(const Real* src, Real* dst, const Index* perm, Index n);
void gather_index(const Index* src, Index* dst, const Index* perm, Index n);
void gather_pid(const ParticleId* src, ParticleId* dst, const Index* perm, Index n);

// neighbor_build: particles already reordered by cell. Stores x0 for the skin check.
// nl.half keeps only neighbours of larger index. A pair is listed within its reach plus
// hs_i + hs_j, the particles' half skins (p.hs: set_half_skins, or an outer list's); `skin`, the
// largest skin, is the margin below extra_above that the extra reach takes.
// Returns the largest neighbour count (> max_nb means overflow: grow and rebuild).
// A pair gets the bridges' and bonds' extra reach only where its higher particle lies within a
// skin of extra_above or above it: below, both stay wet until the front passes extra_above
// (Engine::rebuild), and a wet pair has neither a bridge nor a bond.
Index neighbor_build(ParticleView p, CellListView cl, Box box, NeighborView nl, Real skin, Real extra_cut,
                     Real extra_above);
// neighbor_filter: the list nl from an outer list built by neighbor_build at a larger
// skin, each outer row's candidates tested as neighbor_build tests them (the same pairs, where
// no two particles together moved farther than the outer skin less the skin since the outer
// build, and the outer build's extra_above lies at or below this one's). Stores x0.
Index neighbor_filter(ParticleView p, NeighborView outer, Box box, NeighborView nl, Real skin, Real extra_cut,
                      Real extra_above);
// Lowest and highest particle centre (the z extent of the cell grid).
void z_range(ParticleView p, Real* lo, Real* hi);
// A list's contact history packed to the slots that carry some (a spring or a flag bit), in
// the list's slot order: what a rebuild carries from the old list into the new one, held in
// the memory of the contacts instead of a second list's slots. Particle i's entries are
// [start[i], start[i + 1]); indices are the old list's.
struct HistoryView {
  Index n = 0;
  bool half = false;     // packed from a half list: a pair is under its smaller index only
  Index* start;          // n + 1 entries
  Index* nbr;
  Real *zx, *zy, *zz;
  std::uint8_t* flag;
  Real *bl = nullptr, *bsx = nullptr, *bsy = nullptr, *bsz = nullptr;   // binder bonds, as in
  Real *bpx = nullptr, *bpy = nullptr, *bpz = nullptr, *btw = nullptr;  // NeighborView
  Index* inv = nullptr;  // scratch, n entries: carry_history's old -> new index
};
// history_count: per particle the slots of nl that carry history, into cnt (nl.n entries);
// returns their total. history_pack: those slots into pk, whose start is the exclusive scan
// of cnt (a slot without a spring and flags carries nothing: dropping it loses nothing).
Index history_count(NeighborView nl, Index* cnt);
void history_pack(NeighborView nl, HistoryView pk);
// Carries tangential springs and bridge flags from the old list's packed history (old
// particle indices) into the new list; perm maps new -> old index (null: the same indices,
// as after a rebuild that does not reorder). The new slots start empty
// and each packed entry goes to its pair's slot, found among the new list's neighbours of the
// particle that holds it there (a half list: the smaller new index, the spring negated where
// that is the other particle); a pair no longer listed loses its history. Binder bonds travel
// with them where both hold them (nl.bl, old.bl non-null).
void carry_history(NeighborView nl, HistoryView old, const Index* perm);

// True where pair_forces has the half-list traversal (the host backend).
bool half_list_supported();
// PairOut::bond_length_min where there is no intact bond.
constexpr Real kNoBondLength = Real(1e30);
// pair_forces: one thread per particle over its neighbour list, plus the plate.
// Writes f, t, roll once per particle and updates the springs. Returns max overlap / R.
struct PairOut {
  Real max_overlap_ratio = 0;   // max h / min(R_i, R_j) over contacts (plate included)
  Index contacts = 0;           // particle-particle contacts (counted from both sides)
  Index bonds = 0;              // intact binder bonds (counted from both sides)
  Index bonds_broken = 0;       // binder bonds that broke in this evaluation (from both sides)
  Real bond_length_min = kNoBondLength;  // min over intact bonds of L / min(R_i, R_j) (the step bound)
};
// A half list's per-thread force buffers (7 values a particle) and, per thread, a flag for
// each block of 2^kHalfBlockBits particles it added to; pair_forces grows them as needed.
constexpr int kHalfBlockBits = 9;   // 512 particles
struct HalfBuffers {
  std::vector<Real> sums;
  std::vector<Index> touched;   // not bytes: a byte store may alias anything, which costs the pair loop its registers
  // Thread t's rows, [split[t], split[t + 1]): shares of about equal work (listed pairs, and
  // one for each row), from half_list_split, which whoever builds or reads a list calls. A
  // split for another thread count or particle count is made again in pair_forces.
  std::vector<Index> split;
  // Row i's leading pairs that run every term in the host's vector loop: its count of pairs up
  // to the last that touched at the last pass (all of them for a new list, half_list_split).
  // Only the speed depends on it, not the forces.
  std::vector<Index> near;
};
void half_list_split(NeighborView nl, HalfBuffers* half_buffers);
// A half list (host backend) needs half_buffers, the caller's, kept between calls; a full
// list does not use them.
PairOut pair_forces(Features f, ParticleView p, NeighborView nl, Box box, ContactParams c,
                    StepParams s, HalfBuffers* half_buffers = nullptr);

// integrate: velocity Verlet. kick_drift does the first half kick and the drift (wrapping
// into the periodic box) and returns the largest max(0, u_i^2 - hs_i^2) of its free particles
// (u_i: the displacement since the last neighbour build, hs_i: the half skin), positive once
// one passed its half skin; kick does the second half kick and the reductions the host needs.
struct KickOut {
  Real a_max = 0;     // max |F/m + g| (drag excluded, it is integrated exactly), m/s^2
  Real v_max = 0;     // m/s
  Real kinetic = 0;   // translational + rotational kinetic energy, J
  Index nonfinite = 0;
};
// kick_drift also writes u, the velocity predicted to the end of the step, for the damping.
Real kick_drift(Features f, ParticleView p, Box box, StepParams s);
KickOut kick(Features f, ParticleView p, StepParams s);
// With each particle's excess e_i = |x_i - x0_i| - p.hs[i] (+ give[i] where give is not null):
// the sum of the two largest, e_1 + e_2 (-inf for one particle). A pair listed within
// reach + hs_i + hs_j changed its distance by at most the sum of its two displacements, so the
// list holds while this is at most 0. kick_drift and place_constituents give the largest
// max(0, |x_i - x0_i|^2 - hs_i^2), so a step where none passed its half skin needs no pass.
// The outer list's test (Engine::rebuild): x0 its build's positions, hs its half skins and give
// the new half skins.
Real skin_overrun(ParticleView p, Box box, const Real* give = nullptr);
// Each particle's half skin for the next build, p.hs: factor |x_i - x0_i| (its displacement
// since the last build, scaled to the span the next list should last), within [lo, hi]; returns
// the largest. Before the build that writes x0.
Real set_half_skins(ParticleView p, Box box, Real lo, Real hi, Real factor);
// out[i] = hs[i] + margin: the outer list's half skins.
void widen_half_skins(const Real* hs, Real* out, Real margin, Index n);
// u = v for every particle: forces evaluated outside a step (dt = 0) see the velocity itself.
void predict_current(ParticleView p);

// rigid_body: constituent forces and torques (plus Stokes drag at each constituent's velocity)
// summed to the bodies: F = sum f_i, T = sum (r_i - r_cm) x f_i + sum t_i; deterministic
// (a fixed member order per body).
void rigid_reduce(Features f, ParticleView p, BodyView b, StepParams s);
// First half kick and drift of the bodies (Omelyan's quaternion step for the orientation).
void body_kick_drift(Features f, BodyView b, Box box, StepParams s);
// Second half kick and the reductions (constituent speed bound |v| + |omega| r_max).
KickOut body_kick(Features f, BodyView b, StepParams s);
// Constituent positions, velocities and angular velocities from the body poses, and u, the
// constituent velocity predicted to the end of the step from the bodies' forces and torques
// (s.dt = 0: u = v); returns kick_drift's measure, max(0, u_i^2 - hs_i^2), of the constituents.
Real place_constituents(Features f, ParticleView p, BodyView b, Box box, StepParams s);

}  // namespace drydem
