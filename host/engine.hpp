// drydem host: the engine drives one simulation: device-resident store, neighbour list,
// the step pipeline and the time-step control. Output and the CLI sit on top of it.
#pragma once
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>
#include "cell_list.hpp"
#include "checkpoint.hpp"
#include "config.hpp"
#include "kernels.hpp"
#include "scene.hpp"

namespace drydem {

// Raised when a particle's state stops being finite.
struct NonFiniteError : std::runtime_error {
  NonFiniteError(const std::string& m, long long step, std::int64_t id)
      : std::runtime_error(m), step(step), particle(id) {}
  long long step;
  std::int64_t particle;
};

class NeighborList {
 public:
  void allocate(Index n, Index max_nb);
  void unpack_rows();   // rows i * max_nb, as a checkpoint is read (engine.cpp, get_slots)
  bool half = false;
  bool bonds = false;    // binder bonds per slot (allocated only then)
  bool history = true;   // springs and flags per slot (an outer list has none: its slots only)
  NeighborView view() const;
  Index n() const { return n_; }
  Index max_nb() const { return max_nb_; }
  // Where slot (i, k) lies in the host's arrays (nb_slot; a device's rows are not read here).
  Index slot(Index i, Index k) const { return kOffload ? k * n_ + i : row[i] + k; }
  Index listed(Index i) const { return count[i] < max_nb_ ? count[i] : max_nb_; }
  DeviceArray<Index> nbr, count, row;
  DeviceArray<Real> zx, zy, zz;
  DeviceArray<std::uint8_t> flag;
  DeviceArray<Real> bl, bsx, bsy, bsz, bpx, bpy, bpz, btw;   // binder bonds (kernels.hpp)

 private:
  Index n_ = 0, max_nb_ = 0;
};

// The contact history a rebuild carries from the old list to the new one (kernels.hpp,
// HistoryView): only the slots that hold some, so the old list's slots need no second copy.
// Its entries grow with the contacts and are cut back once they hold twice as many.
class HistoryPack {
 public:
  // Packs nl's history (its indices: the particles' before the rebuild's reorder).
  void pack(const NeighborList& nl);
  HistoryView view() const;
  Index entries() const { return entries_; }
  std::size_t bytes() const;

 private:
  void reserve(Index entries, bool bonds);
  Index n_ = 0, entries_ = 0, capacity_ = 0;
  bool half_ = false, bonds_ = false;
  DeviceArray<Index> cnt_, start_, block_sums_, nbr_;
  DeviceArray<Real> zx_, zy_, zz_;
  DeviceArray<std::uint8_t> flag_;
  DeviceArray<Real> bl_, bsx_, bsy_, bsz_, bpx_, bpy_, bpz_, btw_;
};

// Which bound set the step.
enum class DtBound : int { Fixed = 0, Paper, Contact, Damping, Ceiling, Drag, Count };
const char* dt_bound_name(DtBound b);

// The stages of a step, timed (wall seconds) where step() runs them: the drift of particles,
// the neighbour rebuilds it triggers (cell sort, reorder, search, history), the pair forces, the
// rigid bodies (their drift, constituents, force sums and kick) and the kick with the next step's
// bound.
enum class Stage : int { Drift = 0, Rebuild, Pairs, Bodies, Kick, Count };
const char* stage_name(Stage s);
using StageSeconds = std::array<double, static_cast<int>(Stage::Count)>;

// The fields host code may ask the engine for (Engine::particle_field, body_field).
enum class ParticleField { x, y, z, vx, vy, vz, wx, wy, wz, fx, fy, fz, radius };
enum class BodyField { x, y, z, qw, qx, qy, qz };

// A host copy of the particle state sorted by id, for output and tests.
struct Snapshot {
  double time = 0;
  std::vector<std::int64_t> id;
  std::vector<int> body;
  std::vector<double> x, y, z, vx, vy, vz, wx, wy, wz, fx, fy, fz, radius;
  // With binder bonds: each particle's intact bonds, and its broken ones whose pair is still
  // within the neighbour list's reach (empty without binder).
  std::vector<std::int64_t> bonds, bonds_broken;
  // Rigid bodies by index: centre of mass, orientation (w, x, y, z), velocity, angular velocity.
  std::vector<double> bx, by, bz, bqw, bqx, bqy, bqz, bvx, bvy, bvz, bwx, bwy, bwz;
};

class Engine {
 public:
  Engine(const Config& cfg, const Scene& scene);

  // One velocity Verlet step. Throws NonFiniteError (state left as it was computed).
  void step();
  // Forces a neighbour rebuild (sort, reorder, list, history carry) at the current state.
  void rebuild();
  // Recomputes forces at the current state without advancing the springs.
  void compute_forces();

  Snapshot snapshot();                 // pulls the state from the device
  // The whole state (arrays in their current order, the neighbour list and its springs,
  // the bodies, time and step control), for a checkpoint; load() restores it into an
  // engine built from the same configuration and scene, bitwise.
  void save(Blob& b);
  void load(BlobReader& r);
  double time() const { return time_; }
  double dt() const { return dt_; }
  long long steps() const { return steps_; }
  long long rebuilds() const { return rebuilds_; }
  // The rebuilds that searched the cells (all of them, unless two-level rebuilds engaged: the
  // others filtered an outer list), and whether they engaged.
  long long cell_searches() const { return cell_searches_; }
  long long outer_builds() const { return outer_builds_; }   // the outer lists built
  bool two_level() const { return outer_on_; }
  // Wall seconds per stage over every step() of the run, the parts before a resume included.
  const StageSeconds& stage_seconds() const { return stage_s_; }
  double front_z() const;
  const KickOut& last_kick() const { return kick_; }
  const PairOut& last_pair() const { return pair_; }
  // Binder bonds: intact now (each once), and broken since the start (each once).
  long long bonds() const { return pair_.bonds / 2; }
  long long bonds_broken() const { return bonds_broken_; }
  const std::array<long long, static_cast<int>(DtBound::Count)>& bound_counts() const { return bound_counts_; }
  DtBound last_bound() const { return last_bound_; }
  // With a fixed time.dt: the largest ratio of it to the adaptive step seen so far, the bound
  // that set the adaptive step then and the step it happened at (0 with the adaptive step).
  double fixed_dt_ratio() const { return fixed_ratio_; }
  DtBound fixed_dt_ratio_bound() const { return fixed_ratio_bound_; }
  long long fixed_dt_ratio_step() const { return fixed_ratio_step_; }
  const Features& features() const { return feat_; }
  const ContactParams& contact() const { return cp_; }   // r1 > 0: a scene of one radius
  const Config& config() const { return cfg_; }
  Index size() const { return store_.size(); }
  Index max_neighbors() const { return nl_.max_nb(); }
  bool half_list() const { return nl_.half; }
  double cutoff_extra() const { return extra_cut_; }
  double min_radius() const { return rmin_; }
  // Host copies of named fields in the store's current order (a neighbour rebuild permutes it),
  // pulled from the device: with snapshot(), the way host code reads the state. The engine is
  // the only code that moves data between host and device.
  std::vector<double> particle_field(ParticleField f);
  std::vector<BodyId> particle_bodies();
  std::vector<double> body_field(BodyField f);
  // The stores themselves, for white-box tests (which pull what they read: the host copies are
  // checked, device_array.hpp).
  ParticleStore& store() { return store_; }
  BodyStore& bodies() { return bodies_; }
  Index body_count() const { return bodies_.size(); }
  NeighborList& neighbors() { return nl_; }
  HalfBuffers& half_buffers() { return half_buffers_; }   // a half list's (pair_forces)
  const CellList& cells() const { return cells_; }   // the cell grid and order of the last cell search
  const HistoryPack& history() const { return history_; }   // as packed at the last rebuild
  // Bytes of device memory held (store, list, history, cells), and the same by part: the store,
  // the list's indices (slots, counts, rows), its springs, its flags and bond lengths, the outer
  // list with its positions, the packed history, the cells. The parts add up to the whole.
  std::size_t device_bytes() const;
  std::vector<std::pair<std::string, std::size_t>> device_bytes_parts() const;

 private:
  StepParams step_params() const;
  // The same at dt = 0: an evaluation, not a step (springs keep their length, kicks change nothing).
  StepParams evaluation_params() const;
  void choose_dt();
  double adaptive_dt(DtBound& which) const;   // the smallest bound of docs/model.md section 7
  void check_finite();
  void check_derived(const Scene& sc);
  void update_members();
  void engage_two_level();
  double half_skin_cap() const;   // the largest half skin a particle gets (rebuild)
  double outer_margin() const;   // what the outer list adds to each half skin
  double outer_reach(double hs_max) const;   // the outer list's largest reach, half skins up to hs_max
  void setup_bodies(const Scene& scene, Index first);
  // The constructor's steps, in order.
  Index count_particles(const Scene& sc) const;
  double load_spheres(const Scene& sc);
  void check_bodies_fit(const Scene& sc);
  double bodies_top(const Scene& sc) const;
  void check_box_and_list();
  void to_device(Index n);
  void first_evaluation();

  Config cfg_;
  Features feat_;
  ContactParams cp_;
  Box box_;
  ParticleStore store_;
  NeighborList nl_;
  HistoryPack history_;   // the old list's contacts, at a rebuild
  HalfBuffers half_buffers_;   // a half list's per-thread force buffers (pair_forces)
  BodyStore bodies_;
  DeviceArray<Index> body_key_, body_count_, body_cursor_;
  Real drag_r1_ = -1, drag_im1_ = 0;   // free spheres of one radius, and their inverse mass (StepParams)
  double dt_drag_bodies_ = 0;   // 0.5 x the fastest body drag relaxation time (explicit drag)
  CellList cells_;
  // Two-level rebuilds (rebuild()): the outer list, searched in the cells with each particle's
  // half skin widened by (neighbor.outer_ratio - 1) half skins, its build's positions (the
  // store's x0 is the inner list's), half skins and extra_above.
  // A rebuild from it keeps the order (carry_history without a perm). Engaged at the first
  // rebuild the motion brings within kEngageSteps of the one before (engage_two_level; a scene
  // that rebuilds rarely never holds it).
  NeighborList outer_;
  DeviceArray<Real> xo_, yo_, zo_, hso_;   // its build's positions and half skins
  double build_time_ = -1;   // the time of the last neighbour build, inner or outer (-1: none yet)
  bool outer_on_ = false, outer_valid_ = false;
  double outer_above_ = -1e30;
  Index outer_need_ = 0;
  long long last_rebuild_step_ = -1, cell_searches_ = 0, outer_builds_ = 0;
  long long served_ = 0, backoff_ = 0, next_backoff_ = 8;   // rebuilds an outer list served; the back-off
  DeviceArray<Index> block_sums_;   // the body map's scan scratch
  double rmin_ = 0, rmax_ = 0, mmin_ = 0, extra_cut_ = 0, front_start_ = 0;
  double time_ = 0, dt_ = 0;
  long long steps_ = 0, rebuilds_ = 0, bonds_broken_ = 0;
  double extra_above_ = -1e30;   // pairs wholly below lack the extra reach (rebuild)
  Index last_need_ = 0;   // the most neighbours a particle had at the last build (0: none yet)
  StageSeconds stage_s_{};
  KickOut kick_;
  PairOut pair_;
  std::array<long long, static_cast<int>(DtBound::Count)> bound_counts_{};
  DtBound last_bound_ = DtBound::Ceiling;
  double fixed_ratio_ = 0;
  DtBound fixed_ratio_bound_ = DtBound::Ceiling;
  long long fixed_ratio_step_ = 0;
};

}  // namespace drydem
