// Neighbour lists against a brute-force O(N^2) search, contact history across rebuilds
// and reorders, and Newton's third law for every pair term.
#include <gtest/gtest.h>
#include <omp.h>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>
#include "cell_list.hpp"
#include "checkpoint.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {

using Pair = std::pair<std::int64_t, std::int64_t>;

double min_image(double d, double L, bool periodic) { return periodic ? d - L * std::rint(d / L) : d; }

// Pairs (id_i, id_j) the engine's list holds.
std::set<Pair> listed_pairs(Engine& e) {
  auto& st = e.store();
  auto& nl = e.neighbors();
  st.id.pull();
  nl.nbr.pull();
  nl.count.pull();
  std::set<Pair> out;
  const Index n = e.size();
  for (Index i = 0; i < n; ++i) {
    EXPECT_LE(nl.count[i], nl.max_nb());
    for (Index k = 0; k < nl.listed(i); ++k) {
      const std::int64_t a = st.id[i], b = st.id[nl.nbr[nl.slot(i, k)]];
      EXPECT_TRUE(out.insert({a, b}).second) << "pair listed twice";
      if (nl.half) EXPECT_TRUE(out.insert({b, a}).second) << "half list holds both directions";
    }
  }
  return out;
}

// Every pair within R_i + R_j + extra + hs_i + hs_j (the particles' half skins at the last
// build) of the positions at that build (at_build), or within R_i + R_j + extra of the current
// positions, the pairs the forces need now. With a front, only a pair whose higher particle lies
// above it (dried) has the extra reach.
std::set<Pair> brute_force(Engine& e, bool at_build = true, double front = -1e30) {
  auto& st = e.store();
  auto& px = at_build ? st.x0 : st.x;
  auto& py = at_build ? st.y0 : st.y;
  auto& pz = at_build ? st.z0 : st.z;
  px.pull(); py.pull(); pz.pull(); st.radius.pull(); st.id.pull(); st.hs.pull();
  const Config& c = e.config();
  std::set<Pair> out;
  const Index n = e.size();
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) {
      if (i == j) continue;
      const double dx = min_image(double(px[i]) - px[j], c.box.lx, c.box.periodic);
      const double dy = min_image(double(py[i]) - py[j], c.box.ly, c.box.periodic);
      const double dz = double(pz[i]) - pz[j];
      const bool dried = std::max(double(pz[i]), double(pz[j])) > front;
      const double skin = at_build ? double(st.hs[i]) + st.hs[j] : 0.0;
      const double rc = double(st.radius[i]) + st.radius[j] + (dried ? e.cutoff_extra() : 0.0) + skin;
      if (dx * dx + dy * dy + dz * dz < rc * rc) out.insert({st.id[i], st.id[j]});
    }
  return out;
}

void expect_same(const std::set<Pair>& a, const std::set<Pair>& b) {
  EXPECT_EQ(a.size(), b.size());
  int shown = 0;
  for (const auto& p : b)
    if (!a.count(p) && shown++ < 5) ADD_FAILURE() << "missing pair " << p.first << "-" << p.second;
  for (const auto& p : a)
    if (!b.count(p) && shown++ < 10) ADD_FAILURE() << "extra pair " << p.first << "-" << p.second;
}

Config packing_config(bool periodic, double lx, double ly) {
  Config c = bare();
  c.box.periodic = periodic;
  c.box.lx = lx;
  c.box.ly = ly;
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  c.time.dt = 2e-10;
  return c;
}

// A packing's config with bridges in air (bridged wherever in reach) and the demo's rolling lever.
Config bridged_config(bool periodic, double lx, double ly, bool wall) {
  Config c = packing_config(periodic, lx, ly);
  c.bridge.enabled = true;
  c.fluid.medium = "air";
  c.material.rolling_friction = 2.5e-8;
  c.wall.enabled = wall;
  return c;
}

// Every particle's position, velocity, spin and force the same to the bit in a and b (by id),
// but the particle `skip`'s. Call it through ASSERT_NO_FATAL_FAILURE.
void expect_same_bits(const Snapshot& a, const Snapshot& b, int step, std::int64_t skip = -1) {
  ASSERT_EQ(a.id, b.id);
  for (std::size_t i = 0; i < a.id.size(); ++i) {
    if (a.id[i] == skip) continue;
    for (const auto f : {&Snapshot::x, &Snapshot::y, &Snapshot::z, &Snapshot::vx, &Snapshot::vy, &Snapshot::vz,
                         &Snapshot::wx, &Snapshot::wy, &Snapshot::wz, &Snapshot::fx, &Snapshot::fy, &Snapshot::fz})
      ASSERT_EQ((a.*f)[i], (b.*f)[i]) << "step " << step << ", particle " << a.id[i];
  }
}

// Steps e `steps` times: after each rebuild its list holds exactly the brute force's pairs
// (`compared` counts those rebuilds), and after every step every pair in reach of the current
// positions is listed (`checked` counts them). Call it through ASSERT_NO_FATAL_FAILURE.
void step_checking_lists(Engine& e, int steps, const std::string& what, long long& compared, long long& checked) {
  long long seen = e.rebuilds();
  for (int step = 0; step < steps; ++step) {
    e.step();
    const std::set<Pair> listed = listed_pairs(e);
    if (e.rebuilds() != seen) {
      seen = e.rebuilds();
      ++compared;
      ASSERT_NO_FATAL_FAILURE(expect_same(listed, brute_force(e))) << what << ", step " << step;
    }
    for (const Pair& p : brute_force(e, false)) {
      ++checked;
      ASSERT_TRUE(listed.count(p)) << what << ", step " << step << ": pair " << p.first << "-" << p.second
                                   << " in reach but not listed";
    }
  }
}

}  // namespace

// bin_sort against a brute-force stable sort, by key and, in the first nsorted bins, by id:
// a few bins (the bodies' sort: one bin holds most entries, as the free spheres do) and many
// (the cells'), at 1 to 4 threads. The host counts and scatters with a histogram a thread,
// without atomics, unless the histograms would be large; the result is the same either way.
TEST(BinSort, MatchesAStableSortByKeyThenIdAtEveryThreadCount) {
  std::mt19937_64 rng(17);
  for (const Index nbins : {Index(8), Index(3000), Index(200000)}) {
    const Index n = 5000, nsorted = nbins == 8 ? 7 : nbins;
    DeviceArray<Index> key(n), count(nbins), start(nbins + 1), cursor(nbins), order(n), bs(kScanBlocks);
    DeviceArray<ParticleId> id(n);
    std::vector<ParticleId> ids(static_cast<std::size_t>(n));
    std::vector<Index> keys(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) ids[i] = 3 * i + 1;
    std::shuffle(ids.begin(), ids.end(), rng);
    for (Index i = 0; i < n; ++i)   // a few bins: 3 entries in 4 in the last one
      keys[i] = nbins == 8 ? (rng() % 4 != 0 ? Index(7) : Index(rng() % 7)) : Index(rng() % nbins);
    std::copy(keys.begin(), keys.end(), key.host_for_overwrite());
    std::copy(ids.begin(), ids.end(), id.host_for_overwrite());
    key.push(); id.push();
    std::vector<Index> want(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) want[i] = i;
    std::sort(want.begin(), want.end(), [&](Index a, Index b) {   // by key, then id or index
      if (keys[a] != keys[b]) return keys[a] < keys[b];
      return keys[a] < nsorted ? ids[a] < ids[b] : a < b;
    });
    const int saved = omp_get_max_threads();
    for (int threads = 1; threads <= 4; ++threads) {
      omp_set_num_threads(threads);
      bin_sort(key.device(), id.device(), n, nbins, count.device(), start.device(), cursor.device(), order.device(),
               bs.device(), kScanBlocks, nsorted);
      order.pull(); start.pull(); count.pull();
      Index total = 0;
      for (Index c = 0; c < nbins; ++c) {
        ASSERT_EQ(start[c], total) << nbins << " bins, " << threads << " threads, bin " << c;
        total += count[c];
      }
      ASSERT_EQ(start[nbins], n);
      // The unsorted bin's order is the scatter's; every sorted bin's is the ids'.
      for (Index s = 0; s < n; ++s) {
        if (keys[want[s]] >= nsorted) {
          ASSERT_EQ(keys[order[s]], keys[want[s]]) << nbins << " bins, " << threads << " threads, slot " << s;
        } else {
          ASSERT_EQ(order[s], want[s]) << nbins << " bins, " << threads << " threads, slot " << s;
        }
      }
    }
    omp_set_num_threads(saved);
  }
}

// The cell order puts the axis with the fewest cells fastest and the one with the most
// slowest, and numbers every cell once: a wide flat packing (the peer scene tiled 7 x 7: 229 x
// 318 x 20 cells) runs z, then x, then y; a tall filament runs x, y, then z.
TEST(CellGrid, TheAxisWithTheFewestCellsIsFastestAndEveryCellHasOneIndex) {
  const double cell = 0.55e-6;
  const CellGrid flat = cell_grid_for(cell, 0, 10.5e-6, 965888, true, 126e-6, 175e-6);
  EXPECT_EQ(flat.nx, 229);
  EXPECT_EQ(flat.ny, 318);
  EXPECT_EQ(flat.nz, 20);
  EXPECT_EQ(flat.sz, 1);
  EXPECT_EQ(flat.sx, flat.nz);
  EXPECT_EQ(flat.sy, flat.nz * flat.nx);
  const CellGrid tall = cell_grid_for(cell, 0, 60e-6, 200000, true, 18e-6, 25e-6);
  EXPECT_EQ(tall.sx, 1);
  EXPECT_EQ(tall.sy, tall.nx);
  EXPECT_EQ(tall.sz, tall.nx * tall.ny);
  for (const CellGrid& g : {flat, tall}) {
    std::vector<char> seen(static_cast<std::size_t>(g.cells()), 0);
    for (Index z = 0; z < g.nz; ++z)
      for (Index y = 0; y < g.ny; ++y)
        for (Index x = 0; x < g.nx; ++x) {
          const Index c = cell_index(g, x, y, z);
          ASSERT_GE(c, 0);
          ASSERT_LT(c, g.cells());
          ASSERT_EQ(seen[c]++, 0) << "cell " << c << " numbered twice";
        }
  }
}

TEST(NeighborList, MatchesBruteForceOnARandomOpenBox) {
  Config c = packing_config(false, 6e-6, 6e-6);
  Engine e(c, random_packing(600, 6e-6, 6e-6, 6e-6, 1));
  expect_same(listed_pairs(e), brute_force(e));
}

TEST(NeighborList, MatchesBruteForceInAPeriodicBox) {
  Config c = packing_config(true, 5e-6, 4e-6);
  c.bridge.enabled = true;   // the bridge rupture distance widens the cutoff
  c.fluid.medium = "air";
  Engine e(c, random_packing(500, 5e-6, 4e-6, 3e-6, 2));
  EXPECT_GT(e.cutoff_extra(), 0);
  expect_same(listed_pairs(e), brute_force(e));
}

TEST(NeighborList, MatchesBruteForceInADensePackingAndGrowsOnOverflow) {
  Config c = packing_config(true, 3e-6, 3e-6);
  c.neighbor.max_neighbors = 2;   // far too few: the list must grow and rebuild
  Engine e(c, random_packing(1500, 3e-6, 3e-6, 3e-6, 3));
  EXPECT_GT(e.max_neighbors(), 2);
  expect_same(listed_pairs(e), brute_force(e));
}

TEST(NeighborList, MatchesBruteForceAfterStepsAndReorders) {
  Config c = packing_config(true, 5e-6, 5e-6);
  c.neighbor.skin = 5e-9;   // rebuild often
  Engine e(c, random_packing(400, 5e-6, 5e-6, 4e-6, 4, 0.2e-6, 0.3e-6, 2.0));
  const long long r0 = e.rebuilds();
  for (int i = 0; i < 200; ++i) e.step();
  EXPECT_GT(e.rebuilds(), r0 + 2);
  expect_same(listed_pairs(e), brute_force(e));
  e.rebuild();
  expect_same(listed_pairs(e), brute_force(e));
}

// While drying, a pair gets the bridges' reach only where its higher particle can be dried
// before the next rebuild, and the engine rebuilds when the front passes that limit: at every
// step every pair in contact reach is listed, and every pair in bridge reach with a dried
// particle, while wet pairs in bridge reach but out of contact are left out.
namespace {
// A 4 x 4 x 12 um packing of heavy particles (each keeps its speed, bridges or not) under a
// front that passes through it in 400 steps of 1e-10 s, with bridges and the given skin.
Config drying_packing_config(double skin) {
  Config c = packing_config(true, 4e-6, 4e-6);
  c.material.friction = 0;
  c.material.contact_viscosity = 0;
  c.bridge.enabled = true;
  c.drying.enabled = true;
  c.drying.front_speed = 300;
  c.neighbor.skin = skin;
  c.material.density = 4e9;
  c.time.dt = 1e-10;
  return c;
}
}  // namespace

TEST(NeighborList, ADryingPackingListsTheBridgeReachOnlyWhereAPairCanDry) {
  // A skin less than the bridges' reach; particles that hardly move: only the front rebuilds.
  const Config c = drying_packing_config(2e-8);
  Engine e(c, random_packing(300, 4e-6, 4e-6, 12e-6, 9, 0.2e-6, 0.3e-6, 0.0));
  ASSERT_GT(e.cutoff_extra(), 0);
  const long long r0 = e.rebuilds();
  long long checked = 0, left_out = 0;
  for (int step = 0; step < 400; ++step) {
    e.step();
    const std::set<Pair> listed = listed_pairs(e);
    left_out += static_cast<long long>(brute_force(e).size() - listed.size());   // beyond contact reach, wet
    for (const Pair& p : brute_force(e, false, e.front_z())) {
      ++checked;
      ASSERT_TRUE(listed.count(p)) << "step " << step << ": pair " << p.first << "-" << p.second
                                   << " in reach (bridge reach where dried) but not listed";
    }
  }
  EXPECT_GT(e.rebuilds(), r0 + 1);   // the front passed the list's limit
  EXPECT_GT(checked, 1000);
  EXPECT_GT(left_out, 1000);         // pairs in bridge reach of the build, wet: not listed
}

// The list holds while the two largest displacements since the build add up to less than the
// skin: one particle alone may travel the whole skin, two together half of it each.
TEST(NeighborList, ARebuildWaitsUntilTheTwoLargestDisplacementsCloseTheSkin) {
  for (const int moving : {1, 2}) {
    Config c = bare();
    const double step = c.neighbor.skin / 100;   // displacement per step
    const double v = step / c.time.dt;
    Scene s;
    add(s, 0, 0, 0, v);
    add(s, 0, 5e-6, 0, moving == 2 ? -v : 0);
    add(s, 0, 0, 5e-6);
    Engine e(c, s);
    const long long r0 = e.rebuilds();
    // Closed at 100 steps with one moving, at 50 with two; 1 % either side.
    const int closes = moving == 2 ? 50 : 100;
    for (int k = 1; k <= closes - 1; ++k) e.step();
    EXPECT_EQ(e.rebuilds(), r0) << moving << " moving: rebuilt before the skin was closed";
    e.step();
    e.step();
    EXPECT_EQ(e.rebuilds(), r0 + 1) << moving << " moving: not rebuilt once the skin was closed";
  }
}

// A particle's half skin at a build is what it would move in neighbor.skin_steps steps at the
// rate it moved since the last build, within [skin, skin_max_ratio skin] / 2, and the list holds
// while the two largest excesses of a displacement over its particle's half skin add up to at
// most 0. Three particles far apart, at 100 m/s (capped: half skin 3e-8 m), 30 m/s (1.2e-8 m)
// and at rest (1e-8 m, half the skin), dt 1e-11 s: the first list gives every particle half
// the skin and holds for 15 steps (1.3e-9 m a step against 2e-8 m); the next holds for 32
// (against 4.2e-8 m). One skin for all: every 15 steps.
TEST(NeighborList, AFastParticlesSkinGrowsWithItsSpeedAndTheListOutlastsIt) {
  for (const double ratio : {3.0, 1.0}) {
    Config c = bare();   // skin 2e-8 m, dt 1e-11 s
    c.neighbor.skin_max_ratio = ratio;
    Scene s;
    add(s, 0, 0, 0, 100);
    add(s, 0, 5e-6, 0, 0, 30);
    add(s, 0, 0, 5e-6);
    Engine e(c, s);
    const long long r0 = e.rebuilds();
    const auto step_to = [&](int k) {
      while (e.steps() < k) e.step();
    };
    step_to(15);
    EXPECT_EQ(e.rebuilds(), r0) << ratio;
    step_to(16);
    ASSERT_EQ(e.rebuilds(), r0 + 1) << ratio;
    auto& st = e.store();
    st.hs.pull(); st.id.pull();
    std::map<std::int64_t, double> hs;
    for (Index i = 0; i < e.size(); ++i) hs[st.id[i]] = st.hs[i];
    const double big = ratio > 1 ? 3e-8 : 1e-8, mid = ratio > 1 ? 1.2e-8 : 1e-8;
    // A displacement of nanometres at micrometres from the origin: float keeps 4 digits of it.
    const double tol = sizeof(Real) == 8 ? 1e-12 : 1e-3;
    EXPECT_NEAR(hs[0], big, tol * big) << ratio;
    EXPECT_NEAR(hs[1], mid, tol * mid) << ratio;
    EXPECT_EQ(hs[2], double(Real(0.5) * Real(c.neighbor.skin))) << ratio;
    const int next = ratio > 1 ? 16 + 33 : 16 + 16;
    step_to(next - 1);
    EXPECT_EQ(e.rebuilds(), r0 + 1) << ratio << ": rebuilt before the skins were closed";
    step_to(next);
    EXPECT_EQ(e.rebuilds(), r0 + 2) << ratio << ": not rebuilt once the skins were closed";
  }
}

// Where a few particles are fast and the rest slow, the fast ones' wider skins let the list
// last several times longer, with every pair in reach listed at every step and every rebuild
// listing the brute force's pairs (each within reach + hs_i + hs_j of the build).
TEST(NeighborList, FastParticlesWiderSkinsRebuildLessAndListEveryPairInReach) {
  std::map<double, long long> rebuilds;
  for (const double ratio : {1.0, 4.0}) {
    Config c = packing_config(true, 4e-6, 4e-6);
    c.material.friction = 0;
    c.material.contact_viscosity = 0;
    c.material.density = 4e9;   // heavy: each keeps its speed
    c.neighbor.skin = 2e-8;
    c.neighbor.skin_max_ratio = ratio;
    c.time.dt = 1e-10;
    Scene s = random_packing(300, 4e-6, 4e-6, 4e-6, 11, 0.2e-6, 0.3e-6, 0.4);
    for (std::size_t i = 0; i < s.size(); i += 20) {   // 15 fast ones, 20 m/s along each axis
      s.vx[i] = 20; s.vy[i] = -20; s.vz[i] = 20;
    }
    Engine e(c, s);
    const long long r0 = e.rebuilds();
    long long compared = 0, checked = 0;
    ASSERT_NO_FATAL_FAILURE(step_checking_lists(e, 200, "ratio " + std::to_string(ratio), compared, checked));
    rebuilds[ratio] = e.rebuilds() - r0;
    EXPECT_GT(compared, 5) << ratio;
    EXPECT_GT(checked, 10000) << ratio;
  }
  // Two fast ones closing at 2 x 3.5e-9 m a step: one skin lasts 3 steps, four 11.
  EXPECT_GT(rebuilds[1.0], 50);
  EXPECT_LT(3 * rebuilds[4.0], rebuilds[1.0]);
}

// At every step, every pair within reach of the current positions is in the list, with pairs
// approaching each other fast enough to close the skin between two steps' checks.
TEST(NeighborList, EveryPairInReachIsListedAtEveryStep) {
  Config c = packing_config(true, 4e-6, 4e-6);
  c.material.friction = 0;
  c.material.contact_viscosity = 0;
  c.neighbor.skin = 2e-8;
  c.time.dt = 1e-10;
  Engine e(c, random_packing(300, 4e-6, 4e-6, 4e-6, 9, 0.2e-6, 0.3e-6, 40.0));
  const long long r0 = e.rebuilds();
  long long compared = 0, checked = 0;
  ASSERT_NO_FATAL_FAILURE(step_checking_lists(e, 150, "fast packing", compared, checked));
  EXPECT_GT(e.rebuilds(), r0 + 10);
  EXPECT_GT(compared, 10);
  EXPECT_GT(checked, 1000);
}

// Two-level rebuilds (Engine::rebuild): in a packing that rebuilds every few steps, the outer
// list engages, most rebuilds filter it, and the cells are searched again only once two
// particles together moved farther than the outer skin less the skin, or the front passed the
// outer list's reach. Every rebuild then lists exactly the pairs within reach + skin of its
// positions (the brute force), and at every step every pair in reach is listed. Both lists,
// the full (each pair twice) and, on the host, the half one.
TEST(NeighborList, TwoLevelRebuildsListThePairsTheCellsWouldAtEveryRebuild) {
  for (const char* kind : {"full", "half"}) {
    if (std::string(kind) == "half" && !half_list_supported()) continue;
    Config c = packing_config(true, 5e-6, 5e-6);
    c.neighbor.skin = 5e-9;   // rebuilt every few steps
    c.neighbor.list = kind;
    Engine e(c, random_packing(400, 5e-6, 5e-6, 4e-6, 4, 0.2e-6, 0.3e-6, 2.0));
    long long compared = 0, checked = 0;
    ASSERT_NO_FATAL_FAILURE(step_checking_lists(e, 300, kind, compared, checked));
    EXPECT_TRUE(e.two_level()) << kind;
    EXPECT_GE(e.cell_searches(), 4) << kind;                    // the outer list was outrun
    EXPECT_GT(e.rebuilds() - e.cell_searches(), 20) << kind;    // and filtered in between
    EXPECT_GT(compared, 20) << kind;
    EXPECT_GT(checked, 10000) << kind;
  }
}

// The same while drying: the outer list gives the bridges' reach from four cells lower than the
// rebuild that searched the cells, so the rebuilds that filter it as the front falls list every
// pair in bridge reach with a dried particle, and the cells are searched again once the front
// passed that; at every step that and contact reach are listed, while the wet pairs in bridge
// reach but out of contact stay out.
TEST(NeighborList, TwoLevelRebuildsKeepTheBridgeReachWhereAPairCanDry) {
  Config c = drying_packing_config(5e-9);   // rebuilt every few steps at speeds up to 2 m/s
  c.neighbor.outer_ratio = 40;              // an outer list that outlasts the front's fall by its margin
  c.neighbor.skin_max_ratio = 1;            // one skin: the rebuilds' count is the front's and the skin's
  Engine e(c, random_packing(300, 4e-6, 4e-6, 12e-6, 9, 0.2e-6, 0.3e-6, 4.0));
  ASSERT_GT(e.cutoff_extra(), 0);
  long long checked = 0, left_out = 0;
  for (int step = 0; step < 400; ++step) {
    e.step();
    const std::set<Pair> listed = listed_pairs(e);
    const std::set<Pair> widest = brute_force(e);   // the bridges' reach for every pair, at the build
    for (const Pair& p : listed) ASSERT_TRUE(widest.count(p)) << "step " << step << ": pair listed beyond its reach";
    left_out += static_cast<long long>(widest.size() - listed.size());
    for (const Pair& p : brute_force(e, false, e.front_z())) {
      ++checked;
      ASSERT_TRUE(listed.count(p)) << "step " << step << ": pair " << p.first << "-" << p.second
                                   << " in reach (bridge reach where dried) but not listed";
    }
  }
  EXPECT_TRUE(e.two_level());
  EXPECT_GE(e.cell_searches(), 4);
  EXPECT_GT(e.rebuilds() - e.cell_searches(), 20);
  EXPECT_GT(checked, 1000);
  EXPECT_GT(left_out, 1000);
}

// A checkpoint holds the outer list: an engine loaded from one goes on to the bit as the one
// that saved it, through rebuilds that filter the outer list and those that search the cells.
TEST(NeighborList, AResumeWithTwoLevelRebuildsIsBitwise) {
  Config c = packing_config(true, 5e-6, 5e-6);
  c.neighbor.skin = 5e-9;
  const Scene s = random_packing(400, 5e-6, 5e-6, 4e-6, 4, 0.2e-6, 0.3e-6, 2.0);
  Engine a(c, s);
  for (int i = 0; i < 100; ++i) a.step();
  ASSERT_TRUE(a.two_level());
  Blob blob;
  a.save(blob);
  Engine b(c, s);
  BlobReader r(blob.bytes());
  b.load(r);
  const long long r0 = a.rebuilds(), s0 = a.cell_searches();
  for (int step = 0; step < 200; ++step) {
    a.step();
    b.step();
    ASSERT_NO_FATAL_FAILURE(expect_same_bits(a.snapshot(), b.snapshot(), step));
  }
  EXPECT_EQ(a.rebuilds(), b.rebuilds());
  EXPECT_EQ(a.cell_searches(), b.cell_searches());
  EXPECT_GE(a.cell_searches(), s0 + 2);
  EXPECT_GE(a.rebuilds() - r0, a.cell_searches() - s0 + 10);
}

// Where an outer list runs out at the next rebuild (here its margin, half a skin, is less than
// the skin the particles close between rebuilds), the rebuilds back off to one level: only the
// first outer list and the back-off's trials (after 8, 16, 32, ... rebuilds) are built, and every
// rebuild searches the cells and lists the brute force's pairs.
TEST(NeighborList, TwoLevelRebuildsBackOffWhereTheOuterListRunsOutAtOnce) {
  Config c = packing_config(true, 5e-6, 5e-6);
  c.neighbor.skin = 5e-9;
  c.neighbor.outer_ratio = 1.5;
  c.neighbor.skin_max_ratio = 1;   // one skin, which the particles close every other step or so
  Engine e(c, random_packing(400, 5e-6, 5e-6, 4e-6, 4, 0.2e-6, 0.3e-6, 2.0));
  long long seen = e.rebuilds();
  for (int step = 0; step < 300; ++step) {
    e.step();
    if (e.rebuilds() != seen) {
      seen = e.rebuilds();
      ASSERT_NO_FATAL_FAILURE(expect_same(listed_pairs(e), brute_force(e))) << "step " << step;
    }
  }
  ASSERT_TRUE(e.two_level());
  EXPECT_GT(e.rebuilds(), 150);
  EXPECT_EQ(e.cell_searches(), e.rebuilds());
  // The first and the trials after 8, 16, 32 and 64 more rebuilds (5 of the 188 rebuilds);
  // without the back-off, one at every rebuild.
  EXPECT_GE(e.outer_builds(), 3);
  EXPECT_LE(e.outer_builds(), 7);
}

// neighbor.outer_ratio = 0: every rebuild searches the cells.
TEST(NeighborList, WithoutAnOuterRatioEveryRebuildSearchesTheCells) {
  Config c = packing_config(true, 5e-6, 5e-6);
  c.neighbor.skin = 5e-9;
  c.neighbor.outer_ratio = 0;
  Engine e(c, random_packing(400, 5e-6, 5e-6, 4e-6, 4, 0.2e-6, 0.3e-6, 2.0));
  for (int i = 0; i < 100; ++i) e.step();
  EXPECT_FALSE(e.two_level());
  EXPECT_GT(e.rebuilds(), 10);
  EXPECT_EQ(e.cell_searches(), e.rebuilds());
}

namespace {

// Tangential springs keyed by the ids of the pair (smaller first); plate springs by (id, -1).
std::map<Pair, std::array<double, 3>> springs(Engine& e) {
  auto& st = e.store();
  auto& nl = e.neighbors();
  st.id.pull(); st.wzx.pull(); st.wzy.pull(); st.wzz.pull();
  nl.nbr.pull(); nl.count.pull(); nl.zx.pull(); nl.zy.pull(); nl.zz.pull();
  std::map<Pair, std::array<double, 3>> out;
  const Index n = e.size();
  for (Index i = 0; i < n; ++i) {
    for (Index k = 0; k < nl.listed(i); ++k) {
      const Index s = nl.slot(i, k);
      if (nl.zx[s] != 0 || nl.zy[s] != 0 || nl.zz[s] != 0) {
        // Keyed from the smaller id; the spring seen from the other side is the negative.
        const std::int64_t a = st.id[i], b = st.id[nl.nbr[s]];
        const double sg = a < b ? 1 : -1;
        out[{std::min(a, b), std::max(a, b)}] = {sg * nl.zx[s], sg * nl.zy[s], sg * nl.zz[s]};
      }
    }
    if (st.wzx[i] != 0 || st.wzy[i] != 0 || st.wzz[i] != 0)
      out[{st.id[i], -1}] = {double(st.wzx[i]), double(st.wzy[i]), double(st.wzz[i])};
  }
  return out;
}

// The peer scene's settings, cut to its lowest 2 um.
Config peer_cut(const char* list) {
  Config c;
  c.neighbor.list = list;
  c.scene.file = peer_data_path();
  c.scene.max_z = 2e-6;
  c.gravity.gz = -1e7;
  c.fluid.drag = false;
  c.bridge.enabled = false;
  c.time.dt = 5e-9;
  c.run.progress = false;
  return c;
}

std::vector<std::int64_t> id_order(Engine& e) {
  auto& st = e.store();
  st.id.pull();
  return std::vector<std::int64_t>(st.id.host(), st.id.host() + e.size());
}

}  // namespace

class ContactHistory : public ::testing::TestWithParam<const char*> {};
INSTANTIATE_TEST_SUITE_P(Lists, ContactHistory, ::testing::Values("full", "auto"));

TEST_P(ContactHistory, SpringsUnchangedAcrossAForcedRebuildAndReorder) {
  Config c = peer_cut(GetParam());
  Engine e(c, make_scene(c));
  for (int i = 0; i < 100; ++i) e.step();
  const auto before = springs(e);
  e.rebuild();
  const auto after = springs(e);
  ASSERT_GT(before.size(), e.size());   // many contacts carry a spring
  EXPECT_EQ(before.size(), after.size());
  int mismatches = 0;
  for (const auto& [k, v] : before) {
    auto it = after.find(k);
    if (it == after.end() || it->second != v) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0);
}

// A rebuild carries the history in a pack of the slots that hold some (HistoryPack): as many
// entries as the list had slots with a spring or a flag, a fraction of its slots, and nothing
// lost (the test above: every spring is there after the rebuild).
TEST_P(ContactHistory, TheRebuildPacksOnlyTheSlotsThatHoldHistory) {
  Config c = peer_cut(GetParam());
  Engine e(c, make_scene(c));
  for (int i = 0; i < 100; ++i) e.step();
  auto& nl = e.neighbors();
  nl.count.pull(); nl.zx.pull(); nl.zy.pull(); nl.zz.pull(); nl.flag.pull();
  const Index n = e.size(), m = nl.max_nb();
  Index held = 0, listed = 0;
  for (Index i = 0; i < n; ++i)
    for (Index k = 0; k < nl.listed(i); ++k) {
      const Index s = nl.slot(i, k);
      held += nl.zx[s] != 0 || nl.zy[s] != 0 || nl.zz[s] != 0 || nl.flag[s] != 0;
      ++listed;
    }
  e.rebuild();
  EXPECT_EQ(e.history().entries(), held);
  ASSERT_GT(held, n / 2);            // the packing is in contact
  EXPECT_LT(held, listed);           // and its list holds pairs within a skin that do not touch
  EXPECT_LT(2 * held, Index(n) * m); // most slots carry nothing
}

TEST_P(ContactHistory, SpringsFollowTheirParticlesThroughAReorder) {
  // Same as above, but the particles are first displaced so that many change cell: the
  // reorder then permutes the store, and each spring must follow its pair.
  Config c = peer_cut(GetParam());
  Engine e(c, make_scene(c));
  for (int i = 0; i < 100; ++i) e.step();
  const auto before = springs(e);
  // Shift everything by a third of a box: every particle changes cell, no pair changes.
  auto& st = e.store();
  st.x.pull();
  for (Index i = 0; i < e.size(); ++i) {
    double x = st.x[i] + c.box.lx / 3;
    if (x >= c.box.lx) x -= c.box.lx;
    st.x[i] = Real(x);
  }
  st.x.push();
  const auto order_before = id_order(e);
  e.rebuild();
  const auto order_after = id_order(e);
  EXPECT_NE(order_before, order_after);   // the reorder really moved particles
  const auto after = springs(e);
  EXPECT_EQ(before.size(), after.size());
  int mismatches = 0;
  for (const auto& [k, v] : before) {
    auto it = after.find(k);
    if (it == after.end() || it->second != v) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0);
}

// A list is sized to its densest particle: started with far too many slots (or far too few),
// both lists end with what the last build needed and an eighth more and 2, and the run is the
// same to the bit as the one that grew its list from 2 slots.
TEST_P(ContactHistory, ListsAreCutBackToTheDensestParticleWithTheSameRun) {
  Config big = peer_cut(GetParam());
  big.neighbor.max_neighbors = 64;
  big.neighbor.outer_ratio = 0;   // one list: its bytes alone (the packing rebuilds often enough to engage two levels)
  Config small = big;
  small.neighbor.max_neighbors = 2;   // grows on overflow at the first build
  Engine a(big, make_scene(big)), b(small, make_scene(small));
  const std::size_t bytes0 = a.device_bytes(), pack0 = a.history().bytes();
  for (int i = 0; i < 100; ++i) { a.step(); b.step(); }
  a.rebuild(); b.rebuild();
  a.rebuild(); b.rebuild();
  auto& nl = a.neighbors();
  nl.count.pull();
  const Index need = *std::max_element(nl.count.host(), nl.count.host() + a.size());
  // At least what the last build needs with its margin, at most half as much again (a list
  // is not cut back for a particle that lost one neighbour).
  const Index want = need + need / 8 + 2;
  EXPECT_GE(a.max_neighbors(), want);
  EXPECT_LE(a.max_neighbors(), want + want / 2);
  EXPECT_EQ(b.max_neighbors(), a.max_neighbors());
  // The list's 29-byte slots (index 4, spring 24, flags 1) went from 64 to need + need/8 + 2;
  // the packed history (HistoryPack) grew from none to the contacts the rebuilds carried.
  EXPECT_GT(a.history().bytes(), pack0);
  EXPECT_EQ(bytes0 - a.device_bytes() + (a.history().bytes() - pack0),
            std::size_t(64 - a.max_neighbors()) * (sizeof(Index) + 3 * sizeof(Real) + 1) * a.size());
  // The same bytes by part (throughput's device_bytes_parts): the slots' indices with each row's
  // count and start, their springs, their flags, no outer list; the parts add up to the whole.
  std::map<std::string, std::size_t> part;
  std::size_t sum = 0;
  for (const auto& [name, bytes] : a.device_bytes_parts()) {
    part[name] = bytes;
    sum += bytes;
  }
  const std::size_t n = a.size(), slots = n * std::size_t(a.max_neighbors());
  EXPECT_EQ(part.size(), 7u);
  EXPECT_EQ(sum, a.device_bytes());
  EXPECT_EQ(part["list_indices"], (slots + 2 * n) * sizeof(Index));
  EXPECT_EQ(part["list_springs"], slots * 3 * sizeof(Real));
  EXPECT_EQ(part["list_flags_bonds"], slots);
  EXPECT_EQ(part["outer_list"], 0u);
  EXPECT_EQ(part["history"], a.history().bytes());
  EXPECT_EQ(part["store"], a.store().bytes());
  EXPECT_EQ(springs(a), springs(b));
  const Snapshot qa = a.snapshot(), qb = b.snapshot();
  EXPECT_EQ(qa.fx, qb.fx);
  EXPECT_EQ(qa.x, qb.x);
}

namespace {

struct Sums {
  double F[3] = {0, 0, 0}, L[3] = {0, 0, 0}, Fabs = 0, Labs = 0;
};

Sums force_sums(Engine& e) {
  const Snapshot q = e.snapshot();
  auto& st = e.store();
  st.tx.pull(); st.ty.pull(); st.tz.pull(); st.id.pull();
  std::map<std::int64_t, std::array<double, 3>> torque;
  for (Index i = 0; i < e.size(); ++i) torque[st.id[i]] = {double(st.tx[i]), double(st.ty[i]), double(st.tz[i])};
  Sums s;
  for (std::size_t i = 0; i < q.x.size(); ++i) {
    const double f[3] = {q.fx[i], q.fy[i], q.fz[i]}, r[3] = {q.x[i], q.y[i], q.z[i]};
    const auto& t = torque[q.id[i]];
    const double rxf[3] = {r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]};
    for (int d = 0; d < 3; ++d) {
      s.F[d] += f[d];
      s.L[d] += rxf[d] + t[d];
      s.Fabs += std::abs(f[d]);
      s.Labs += std::abs(rxf[d]) + std::abs(t[d]);
    }
  }
  return s;
}

}  // namespace

TEST(PairForces, NewtonThirdLawAndAngularMomentumForEveryPairTerm) {
  // Hertz, damping, tangential springs and bridges; rolling resistance is not a pair
  // torque (it only stops rotation) and the plate is off, so sum F = 0 and
  // sum (r x F + T) = 0 up to summation rounding.
  Config c = packing_config(false, 4e-6, 4e-6);
  c.bridge.enabled = true;
  c.fluid.medium = "air";
  Engine e(c, random_packing(300, 4e-6, 4e-6, 4e-6, 9, 0.2e-6, 0.3e-6, 0.05));
  for (int i = 0; i < 50; ++i) e.step();
  e.compute_forces();
  const Sums s = force_sums(e);
  EXPECT_GT(e.last_pair().contacts, 100);
  const double tol = sizeof(Real) == 8 ? 1e-13 : 1e-5;
  for (int d = 0; d < 3; ++d) {
    EXPECT_LT(std::abs(s.F[d]), tol * s.Fabs) << "force component " << d;
    EXPECT_LT(std::abs(s.L[d]), tol * s.Labs) << "angular momentum component " << d;
  }
}

TEST(PairForces, TwoParticlesFeelExactlyOppositeForces) {
  Config c = bare();
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  c.bridge.enabled = true;
  c.fluid.medium = "air";
  c.time.dt = 1e-10;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    Scene s;
    add(s, 3e-6, 3e-6, 3e-6, 0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng), 1e4 * u(rng), 1e4 * u(rng), 1e4 * u(rng));
    const double d = 2 * kR * (0.9 + 0.1 * std::abs(u(rng)));
    double dir[3] = {u(rng), u(rng), u(rng)};
    const double nd = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    add(s, 3e-6 + d * dir[0] / nd, 3e-6 + d * dir[1] / nd, 3e-6 + d * dir[2] / nd, 0.01 * u(rng), 0.01 * u(rng),
        0.01 * u(rng), 1e4 * u(rng), 1e4 * u(rng), 1e4 * u(rng));
    Engine e(c, s);
    for (int i = 0; i < 5; ++i) e.step();
    const Snapshot q = e.snapshot();
    ASSERT_NE(q.fx[0], 0.0);
    EXPECT_EQ(q.fx[0], -q.fx[1]);
    EXPECT_EQ(q.fy[0], -q.fy[1]);
    EXPECT_EQ(q.fz[0], -q.fz[1]);
  }
}

TEST(PairForces, CoincidentCentresGiveAFiniteDefinedForce) {
  Config c = bare();
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  Scene s;
  add(s, 3e-6, 3e-6, 3e-6);
  add(s, 3e-6, 3e-6, 3e-6);
  Engine e(c, s);
  const Snapshot q = e.snapshot();
  EXPECT_TRUE(std::isfinite(q.fz[0]));
  EXPECT_NE(q.fz[0], 0.0);
  EXPECT_EQ(q.fz[0], -q.fz[1]);
  EXPECT_EQ(q.fx[0], 0.0);
  for (int i = 0; i < 10; ++i) e.step();
  const Snapshot r = e.snapshot();
  EXPECT_TRUE(std::isfinite(r.z[0]) && std::isfinite(r.z[1]));
  EXPECT_GT(std::abs(r.z[0] - r.z[1]), 0.0);   // pushed apart along the defined normal
}

// A host searches a run of up to three cells at a time along the axis of stride 1, the one
// with the fewest cells (kernels/neighbor_build.cpp, host_row). In tall, narrow periodic boxes
// that axis is x, with two, three and five cells, so a run wraps across the box or is the
// whole of it (a flat packing runs along z, which ends at the plate and the top; an open box
// has one cell in x and y, and runs along z too: the tests above). Each list, full and half,
// matches brute force, and the grid is the one named.
TEST(NeighborList, MatchesBruteForceWhereTheRunsOfCellsWrapAcrossTheBox) {
  struct Box { double lx, ly; Index nx, ny; };
  const Box boxes[] = {{1.3e-6, 2.6e-6, 2, 4}, {2.0e-6, 3.2e-6, 3, 5}, {3.3e-6, 4.5e-6, 5, 7}};
  for (const Box& b : boxes)
    for (const char* kind : {"full", "half"}) {
      if (std::string(kind) == "half" && !half_list_supported()) continue;
      Config c = packing_config(true, b.lx, b.ly);
      c.neighbor.list = kind;
      const double lz = 6e-6;
      const int n = int(0.3 * b.lx * b.ly * lz / (4.0 / 3.0 * kPi * 0.25e-6 * 0.25e-6 * 0.25e-6));
      Engine e(c, random_packing(n, b.lx, b.ly, lz, 31));
      const CellGrid& g = e.cells().grid();
      EXPECT_EQ(g.nx, b.nx) << b.lx;
      EXPECT_EQ(g.ny, b.ny) << b.ly;
      EXPECT_GT(g.nz, g.ny);
      EXPECT_EQ(g.sx, 1);
      SCOPED_TRACE(std::string(kind) + " list, " + std::to_string(g.nx) + " x " + std::to_string(g.ny) + " x " +
                   std::to_string(g.nz) + " cells, " + std::to_string(n) + " particles");
      const std::set<Pair> want = brute_force(e);
      EXPECT_GT(want.size(), std::size_t(2 * n));
      expect_same(listed_pairs(e), want);
    }
}

TEST(NeighborList, HalfAndFullListsMatchBruteForce) {
  for (const char* kind : {"full", "half"}) {
    if (std::string(kind) == "half" && !half_list_supported()) continue;
    Config c = packing_config(true, 4e-6, 4e-6);
    c.neighbor.list = kind;
    Engine e(c, random_packing(500, 4e-6, 4e-6, 3e-6, 21));
    EXPECT_EQ(e.half_list(), std::string(kind) == "half");
    expect_same(listed_pairs(e), brute_force(e));
  }
}

// The host packs each thread's run of rows (nb_slot): particle i + 1's row starts right after
// i's listed slots, except where one thread's run ends and the next one's begins at its first
// particle's i * max_nb. So the listed slots are the front of each run, no two rows share a
// slot, and the unused max_nb - count of every row lie at the run's end, where the pair pass
// does not stream them. A checkpoint is read into rows i * max_nb (unpack_rows).
TEST(NeighborList, TheHostPacksItsRowsAndNoTwoShareASlot) {
  if (kOffload) GTEST_SKIP() << "a device's slot (i, k) is k * n + i";
  for (const char* kind : {"full", "half"}) {
    Config c = packing_config(true, 4e-6, 4e-6);
    c.neighbor.list = kind;
    Engine e(c, random_packing(1500, 4e-6, 4e-6, 3e-6, 5));
    for (int step = 0; step < 20; ++step) e.step();
    e.rebuild();
    auto& nl = e.neighbors();
    const Index n = e.size(), m = nl.max_nb();
    const int threads = omp_get_max_threads();
    Index breaks = 0, listed = 0;
    std::vector<int> used(static_cast<std::size_t>(n) * m, 0);
    for (Index i = 0; i < n; ++i) {
      ASSERT_GE(nl.row[i], 0);
      ASSERT_LE(nl.row[i] + nl.listed(i), n * m) << i;
      for (Index k = 0; k < nl.listed(i); ++k) ASSERT_EQ(++used[nl.slot(i, k)], 1) << "slot shared at " << i;
      listed += nl.listed(i);
      if (i + 1 < n && nl.row[i + 1] != nl.row[i] + nl.listed(i)) {
        ++breaks;
        EXPECT_EQ(nl.row[i + 1], (i + 1) * m) << "a run starts at its first particle's i * max_nb";
      }
    }
    EXPECT_EQ(nl.row[0], 0);
    EXPECT_LE(breaks, threads - 1) << kind;
    // Packed: the listed slots are the front of each run, a small part of n * max_nb.
    EXPECT_GT(listed, n);
    EXPECT_LT(listed, n * m * 3 / 4) << kind;
    expect_same(listed_pairs(e), brute_force(e));
  }
}

// A host's row lists its pairs in three groups, by the positions at the build: those touching
// (d < R_i + R_j), those in the bridges' reach (d < R_i + R_j + d_rupt), then those in the skin.
// The pair pass's vector loop takes a row's first whole vectors, mostly contacts, and its
// branching scalar remainder the rest, in an order its branches predict. The list is the same
// set of pairs as before (brute force), and each group is well filled.
TEST(NeighborList, AHostRowListsItsTouchingPairsFirstThenThoseInReachThenThoseInTheSkin) {
  if (kOffload) GTEST_SKIP() << "a device's row is built as the cells are searched";
  for (const char* kind : {"full", "half"}) {
    if (std::string(kind) == "half" && !half_list_supported()) continue;
    Config c = bridged_config(true, 4e-6, 4e-6, false);
    c.neighbor.list = kind;
    c.neighbor.skin = 1e-7;
    Engine e(c, random_packing(1200, 4e-6, 4e-6, 3e-6, 8));   // radii 0.2 to 0.3 um, overlapping
    for (int step = 0; step < 10; ++step) e.step();
    e.rebuild();
    const double extra = e.cutoff_extra();
    ASSERT_GT(extra, 0);
    auto& st = e.store();
    auto& nl = e.neighbors();
    st.x0.pull(); st.y0.pull(); st.z0.pull(); st.radius.pull();
    nl.nbr.pull(); nl.count.pull();
    long long in_group[3] = {0, 0, 0}, rows_with_two = 0;
    for (Index i = 0; i < e.size(); ++i) {
      int last = 0;
      std::set<int> seen;
      for (Index k = 0; k < nl.listed(i); ++k) {
        const Index j = nl.nbr[nl.slot(i, k)];
        const double dx = min_image(double(st.x0[i]) - st.x0[j], c.box.lx, true);
        const double dy = min_image(double(st.y0[i]) - st.y0[j], c.box.ly, true);
        const double dz = double(st.z0[i]) - st.z0[j];
        const double d = std::sqrt(dx * dx + dy * dy + dz * dz), sum = double(st.radius[i]) + st.radius[j];
        const int g = d < sum ? 0 : d < sum + extra ? 1 : 2;
        ASSERT_GE(g, last) << kind << ": particle " << i << ", slot " << k << " (group " << g << " after " << last << ")";
        last = g;
        ++in_group[g];
        seen.insert(g);
      }
      rows_with_two += seen.size() >= 2;
    }
    for (int g = 0; g < 3; ++g) EXPECT_GT(in_group[g], e.size()) << kind << ": group " << g;
    EXPECT_GT(rows_with_two, e.size() * 9 / 10) << kind;
    expect_same(listed_pairs(e), brute_force(e));
  }
}

// At every thread count: a thread's reactions land in its own run, the blocks past it and across
// the periodic wrap, and the pass that sums the buffers reads only the blocks each thread marked
// (1,500 particles: 3 blocks of 512, so 3 and 4 threads add to blocks they do not own).
class HalfListThreads : public ::testing::TestWithParam<int> {};
INSTANTIATE_TEST_SUITE_P(Threads, HalfListThreads, ::testing::Values(1, 2, 3, 4));

TEST_P(HalfListThreads, HalfListGivesTheFullListsForcesToRounding) {
  if (!half_list_supported()) GTEST_SKIP() << "the half list is a host-backend traversal";
  const int before = omp_get_max_threads();
  omp_set_num_threads(GetParam());
  Config c = packing_config(true, 6e-6, 6e-6);
  c.bridge.enabled = true;
  c.fluid.medium = "air";
  c.wall.enabled = true;
  c.material.rolling_friction = 0.3e-3;
  const Scene s = random_packing(1500, 6e-6, 6e-6, 3e-6, 17, 0.2e-6, 0.3e-6, 0.05);
  c.neighbor.list = "full";
  Engine full(c, s);
  c.neighbor.list = "half";
  Engine half(c, s);
  for (int step = 0; step < 30; ++step) {
    full.step();
    half.step();
  }
  omp_set_num_threads(before);
  const Snapshot a = full.snapshot(), b = half.snapshot();
  double fscale = 0;
  for (std::size_t i = 0; i < a.x.size(); ++i) fscale = std::max(fscale, std::abs(a.fx[i]) + std::abs(a.fz[i]));
  for (std::size_t i = 0; i < a.x.size(); ++i) {
    const double dx = sizeof(Real) == 8 ? 1e-15 : 1e-11;   // positions ~4e-6 m
    ASSERT_NEAR(a.x[i], b.x[i], dx) << i;
    ASSERT_NEAR(a.z[i], b.z[i], dx) << i;
    const double df = sizeof(Real) == 8 ? 1e-9 : 1e-3;
    ASSERT_NEAR(a.fx[i], b.fx[i], df * fscale) << i;
    ASSERT_NEAR(a.fz[i], b.fz[i], df * fscale) << i;
  }
  EXPECT_EQ(full.last_pair().contacts, half.last_pair().contacts);
}

// The half list's rows are shared out by work, not by count (half_list_split): thread u's
// share ends at the first row where the work so far (listed pairs, plus one a row) reaches u /
// T of the whole, checked by brute force. The packing is tall (z is the cell order's slowest
// axis) and twice as dense in its lower half, so a share by count would be unequal.
TEST_P(HalfListThreads, EachThreadGetsAnEqualShareOfTheHalfListsWork) {
  if (!half_list_supported()) GTEST_SKIP() << "the half list is a host-backend traversal";
  const int threads = GetParam(), before = omp_get_max_threads();
  Config c = packing_config(true, 3e-6, 3e-6);
  c.neighbor.list = "half";
  Scene s = random_packing(600, 3e-6, 3e-6, 4e-6, 23, 0.25e-6, 0.25e-6, 0.0);
  const Scene upper = random_packing(300, 3e-6, 3e-6, 4e-6, 29, 0.25e-6, 0.25e-6, 0.0);
  for (std::size_t k = 0; k < upper.size(); ++k)
    add(s, upper.x[k], upper.y[k], upper.z[k] + 4e-6, 0, 0, 0, 0, 0, 0, 0.25e-6);
  Engine e(c, s);
  const NeighborList& nl = e.neighbors();
  const Index n = e.size();
  std::vector<long long> prefix(static_cast<std::size_t>(n) + 1, 0);
  for (Index i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + nl.listed(i) + 1;
  const long long total = prefix[n];
  omp_set_num_threads(threads);
  HalfBuffers hb;
  half_list_split(e.neighbors().view(), &hb);
  omp_set_num_threads(before);
  ASSERT_EQ(hb.split.size(), static_cast<std::size_t>(threads) + 1);
  EXPECT_EQ(hb.split.front(), 0);
  EXPECT_EQ(hb.split.back(), n);
  for (int u = 1; u < threads; ++u) {
    const Index b = hb.split[u];
    ASSERT_GT(b, hb.split[u - 1]);
    EXPECT_GE(prefix[b] * threads, total * u) << "share " << u;
    EXPECT_LT(prefix[b - 1] * threads, total * u) << "share " << u;
  }
  if (threads == 2) {   // the dense half's rows hold more pairs: its share has fewer rows
    std::printf("the first share: %d of %d rows; by count it would hold %.3f of the work\n", hb.split[1], n,
                double(prefix[n / 2]) / total);
    EXPECT_GT(double(prefix[n / 2]) / total, 0.55);
    EXPECT_LT(hb.split[1], n * 9 / 20);
  }
}

// A CPU's pair loop runs a row's whole fours as vectors and the rest with the branching scalar
// term (pair_forces.cpp); the two must give a pair the same bits. Five satellites round a hub,
// none near another, so each satellite's only pair is with the hub: on the full list each
// satellite's row holds that pair alone (the scalar term), on the half list the hub's row holds
// all five (four in a vector, one in the remainder), and the hub's row is the same on both.
// The two runs then differ only in which term a satellite's pair got, and every step's state
// is the same to the bit: touching pairs with friction, rolling and damping, a bridged pair
// with a gap, and one listed within the skin but out of the bridge's reach.
TEST(PairForces, TheVectorAndTheScalarTermGiveAPairTheSameBits) {
  if (!half_list_supported()) GTEST_SKIP() << "the half list is a host-backend traversal";
  Config c = bridged_config(false, 4e-6, 4e-6, false);
  const double R = 0.4e-6, r = 0.1e-6, z0 = 1e-6;
  Scene s;
  add(s, 2e-6, 2e-6, z0, 0.01, -0.02, 0.005, 2e4, -1e4, 3e4, R);   // the hub, id 0: first in its cell
  // Distance from the hub: overlaps of 20 and 8 nm, touching by 2 nm, a 30 nm gap (bridged),
  // and one beyond the bridge's reach but within the skin of the list.
  const double gap[5] = {-20e-9, -8e-9, -2e-9, 30e-9, 0.0};
  const double dir[5][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  for (int k = 0; k < 5; ++k) {
    const double d = R + r + gap[k];
    add(s, 2e-6 + d * dir[k][0], 2e-6 + d * dir[k][1], z0 + d * dir[k][2], -0.03 * dir[k][0] + 0.01 * k,
        -0.03 * dir[k][1] - 0.02, -0.03 * dir[k][2] + 0.004 * k, 1e5 * k, -5e4, 2e4 * (k - 2), r);
  }
  // The fifth just past the bridge's reach, within the skin; the satellites' listing reach
  // (2 r + d_rupt + skin) short of their nearest spacing, (R + r) sqrt(2).
  const double d_rupt = contact_params(c).d_rupt;
  ASSERT_GT(d_rupt, 0.0);
  ASSERT_LT(2 * r + d_rupt + c.neighbor.skin, std::sqrt(2.0) * (R + r - 20e-9)) << "the satellites must not pair";
  s.z[5] = z0 + R + r + d_rupt + 0.2 * c.neighbor.skin;
  c.neighbor.list = "full";
  Engine full(c, s);
  c.neighbor.list = "half";
  Engine half(c, s);
  ASSERT_EQ(full.last_pair().contacts, 6);   // three touching pairs, counted at both particles
  {   // the start's forces are the states named (a test of zeros would pass anyway); by id
    const Snapshot a = full.snapshot();
    const double pull = contact_params(c).kappa * std::sqrt(R * r);   // the bridge in contact
    EXPECT_GT(a.fx[1], -0.99 * pull) << "Hertz pushes the +x satellite against the bridge's pull";
    EXPECT_GT(a.fy[4], 0.0) << "the bridged -y satellite is pulled to the hub";
    EXPECT_EQ(std::abs(a.fx[5]) + std::abs(a.fy[5]) + std::abs(a.fz[5]), 0.0) << "beyond the bridge's reach";
  }
  for (int step = 0; step < 40; ++step) {
    full.step();
    half.step();
    ASSERT_NO_FATAL_FAILURE(expect_same_bits(full.snapshot(), half.snapshot(), step));
  }
  // The bridges pull the satellites in (about 60 nm in the 40 steps): each pair touches by the end.
  EXPECT_EQ(full.last_pair().contacts, 8);
  EXPECT_EQ(half.last_pair().contacts, full.last_pair().contacts);
}

// A scene of one radius runs the half list's vector loop with the scene's radius, effective
// radius and bridge constants (ContactParams::r1) and the largest overlap ratio from the largest
// overlap, and the kicks take the drag once a viscosity (StepParams::drag_r1); the same scene
// with one far particle a little smaller runs the general terms. Every other particle is the
// same in both and the far one pairs with nothing, so for 60 steps and a rebuild every state,
// the contact count and the largest overlap ratio are the same to the bit: an overlapping
// packing on the plate, with friction, rolling, damping and drag, in air (bridged) and in water.
TEST(PairForces, TheOneRadiusTermGivesTheGeneralTermsBits) {
  if (!half_list_supported()) GTEST_SKIP() << "the half list is a host-backend traversal";
  for (const char* medium : {"air", "water"}) {
    Config c = bridged_config(true, 3e-6, 3e-6, true);
    c.fluid.medium = medium;
    c.fluid.drag = true;
    c.neighbor.list = "half";
    const double R = 0.25e-6;
    Scene one = random_packing(150, 3e-6, 3e-6, 2.5e-6, 7, R, R, 0.5);
    add(one, 1.5e-6, 1.5e-6, 4.5e-6, 0, 0, 0, 0, 0, 0, R);   // far from the packing: the odd one
    add(one, 0.3e-6, 0.3e-6, 6.5e-6, 0, 0, 0, 0, 0, 0, R);   // the highest, in both
    Scene general = one;
    general.radius[150] = 0.9 * R;
    Engine a(c, one), b(c, general);
    ASSERT_EQ(a.contact().r1, Real(R));
    ASSERT_LT(b.contact().r1, 0);
    ASSERT_GT(a.last_pair().contacts, 100) << "the packing must overlap";
    ASSERT_GT(a.last_pair().max_overlap_ratio, 0.05);
    for (int step = 0; step < 60; ++step) {
      if (step == 30) {
        a.rebuild();
        b.rebuild();
      }
      a.step();
      b.step();
      ASSERT_NO_FATAL_FAILURE(expect_same_bits(a.snapshot(), b.snapshot(), step, 150)) << medium;
      ASSERT_EQ(a.last_pair().contacts, b.last_pair().contacts) << medium << ", step " << step;
      ASSERT_EQ(a.last_pair().max_overlap_ratio, b.last_pair().max_overlap_ratio) << medium << ", step " << step;
    }
    const Snapshot s = a.snapshot();
    EXPECT_EQ(s.fx[150] + s.fy[150], 0.0) << "the odd one pairs with nothing";
  }
}

// A CPU's vector loop runs every term for a row's pairs up to its last touching one at the
// last pass (HalfBuffers::near), and the distance and the bridge alone for the vectors after
// it, again with every term where one of those touches after all. The hint changes only the
// speed: with it zero before each pass (every vector runs apart first, and each that touches
// runs again), or past every pair (every term for every pair), each step's state, contact
// count and largest overlap ratio are those of the kept hint, to the bit. A packing that
// closes in (bridged, in air, with friction, rolling and damping, on the plate), of one radius
// (the one-radius term) and of several, for 60 steps and a rebuild, with the printed bridge
// law and with bridges that form only at a contact (whose flag a pair that touches late must
// get from the rerun, not from the apart term). The float build runs the scalar loop, which
// has no hint.
TEST(PairForces, TheHintOfTheLastTouchingPairChangesNoBit) {
  if (!half_list_supported()) GTEST_SKIP() << "the half list is a host-backend traversal";
  for (const bool needs_contact : {false, true})
  for (const double rmin : {0.25e-6, 0.2e-6}) {
    SCOPED_TRACE(std::string(needs_contact ? "bridges at contacts" : "the printed law") + ", rmin " +
                 std::to_string(rmin * 1e6) + " um");
    Config c = bridged_config(true, 3e-6, 3e-6, true);
    c.bridge.needs_contact = needs_contact;
    c.neighbor.list = "half";
    const Scene s = random_packing(300, 3e-6, 3e-6, 3e-6, 31, rmin, 0.25e-6, 0.3);
    Engine kept(c, s), zero(c, s), every(c, s);
    ASSERT_GT(kept.last_pair().contacts, 100) << "the packing must overlap";
    long long reran = 0;
    for (int step = 0; step < 60; ++step) {
      if (step == 30) {
        kept.rebuild();
        zero.rebuild();
        every.rebuild();
      }
      std::vector<Index>& z = zero.half_buffers().near;
      std::vector<Index>& a = every.half_buffers().near;
      ASSERT_EQ(z.size(), static_cast<std::size_t>(zero.size()));
      std::fill(z.begin(), z.end(), Index(0));
      std::fill(a.begin(), a.end(), every.max_neighbors());
      kept.step();
      zero.step();
      every.step();
      // A row's hint after a pass is 1 + its last touching pair in whole vectors: with a zero
      // hint, every such vector ran apart first and then again with every term.
      for (const Index h : z) reran += h > 0;
      ASSERT_NO_FATAL_FAILURE(expect_same_bits(kept.snapshot(), zero.snapshot(), step));
      ASSERT_NO_FATAL_FAILURE(expect_same_bits(kept.snapshot(), every.snapshot(), step));
      for (Engine* e : {&zero, &every}) {
        ASSERT_EQ(kept.last_pair().contacts, e->last_pair().contacts) << "step " << step;
        ASSERT_EQ(kept.last_pair().max_overlap_ratio, e->last_pair().max_overlap_ratio) << "step " << step;
      }
    }
    if (sizeof(Real) == 8) EXPECT_GT(reran, 60 * 300 / 2) << "rows whose touching vectors ran again (of 300 a step)";
  }
}

// The largest overlap ratio the force pass reports (it divides only where a ratio may beat the
// largest so far) is the brute-force largest over every pair, h / min(R_i, R_j), and the plate,
// h / R, on both lists: in a sparse packing the plate's is the largest, in a dense one a pair's.
TEST(PairForces, TheLargestOverlapRatioIsTheBruteForceOne) {
  for (const int count : {144, 500})
  for (const bool wall : {true, false})
    for (const char* kind : {"full", "half"}) {
      if (std::string(kind) == "half" && !half_list_supported()) continue;
      Config c = packing_config(true, 3.3e-6, 3.3e-6);
      c.neighbor.list = kind;
      c.wall.enabled = wall;
      Scene sc;
      if (count == 500) {
        sc = random_packing(count, 3.3e-6, 3.3e-6, 3e-6, 31, 0.2e-6, 0.3e-6, 0.0);
      } else {   // a lattice at 0.55 um of radii 0.2 to 0.3 um: overlaps up to a quarter of R
        std::mt19937_64 rng(31);
        std::uniform_real_distribution<double> u(0.2e-6, 0.3e-6);
        for (int k = 0; k < 6 * 6 * 4; ++k)
          add(sc, 0.55e-6 * (k % 6), 0.55e-6 * (k / 6 % 6), 0.55e-6 * (k / 36), 0, 0, 0, 0, 0, 0, u(rng));
      }
      for (double& z : sc.z) z += 0.3e-6;   // clear of the plate (R <= 0.3 um) but one:
      sc.z[7] = 0.4 * sc.radius[7];          // into the plate by 0.6 R
      Engine e(c, sc);
      auto& st = e.store();
      st.x.pull(); st.y.pull(); st.z.pull(); st.radius.pull();
      double best = 0, plate = 0;
      const Index n = e.size();
      for (Index i = 0; i < n; ++i) {
        plate = std::max(plate, (double(st.radius[i]) - st.z[i]) / st.radius[i]);
        for (Index j = i + 1; j < n; ++j) {
          const double dx = min_image(double(st.x[i]) - st.x[j], c.box.lx, true);
          const double dy = min_image(double(st.y[i]) - st.y[j], c.box.ly, true);
          const double dz = double(st.z[i]) - st.z[j];
          const double h = double(st.radius[i]) + st.radius[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
          best = std::max(best, h / std::min<double>(st.radius[i], st.radius[j]));
        }
      }
      ASSERT_GT(best, 0.02) << "the packing must overlap";
      std::printf("largest overlap ratio: pairs %.6f, plate %.6f (%d particles, %s list)\n", best, plate, count, kind);
      if (count == 144) EXPECT_LT(best, plate);   // the plate's is the one to find
      else EXPECT_GT(best, plate);
      const double expect = wall ? std::max(best, plate) : best;
      if (wall) EXPECT_NEAR(plate, 0.6, 1e-6);
      const double tol = sizeof(Real) == 8 ? 1e-12 : 1e-5;
      EXPECT_NEAR(double(e.last_pair().max_overlap_ratio), expect, tol * expect) << kind << " wall " << wall;
    }
}

TEST(Scenes, TiledFileSceneFillsTheLargerBoxWithoutNewOverlaps) {
  // Tiling copies the periodic scene side by side: the engine's box grows with it, so the
  // copies neither sit on each other nor change any contact.
  Config c = peer_cut("full");
  Engine one(c, make_scene(c));
  c.scene.tile_x = 2;
  c.scene.tile_y = 3;
  const Scene s = make_scene(c);
  EXPECT_EQ(s.lx, 2 * c.box.lx);
  EXPECT_EQ(s.ly, 3 * c.box.ly);
  Engine six(c, s);
  EXPECT_EQ(six.size(), 6 * one.size());
  EXPECT_EQ(six.last_pair().contacts, 6 * one.last_pair().contacts);
  EXPECT_NEAR(six.last_pair().max_overlap_ratio, one.last_pair().max_overlap_ratio, 1e-12);
  EXPECT_EQ(six.config().box.lx, 2 * c.box.lx);
}
