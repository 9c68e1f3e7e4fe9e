// Backend tier: the device has memory of its own on offload builds (X86 emulated device in
// CI), so a kernel's result reaches the host only through an explicit pull.
#include <gtest/gtest.h>
#include <cstdint>
#include <algorithm>
#include <numeric>
#include "commands.hpp"
#include "drydem/offload.hpp"
#include "kernels.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {
// An offload build on a machine without its device runs the kernels on the host.
bool separate_device_memory() { return kOffload && offload_device_count() > 0; }
}  // namespace

TEST(Backends, TheEmulatedDeviceIsPresentInX86Builds) {
  // Otherwise the X86 build would fall back to the host and check nothing about mapping.
  if (std::string(DRYDEM_BACKEND_NAME) != "X86") GTEST_SKIP() << "not an X86 build (" << DRYDEM_BACKEND_NAME << ")";
  EXPECT_GT(offload_device_count(), 0);
}

TEST(Backends, KernelResultsReachTheHostOnlyThroughAPull) {
  const Index n = 1000;
  DeviceArray<Real> src(n), dst(n, Real(-1));
  DeviceArray<Index> perm(n);
  for (Index i = 0; i < n; ++i) {
    src[i] = Real(i);
    perm[i] = n - 1 - i;
  }
  src.push();
  perm.push();
  gather_real(src.device_read(), dst.device(), perm.device_read(), n);
  if (separate_device_memory()) {
    // The host copy is untouched until it is pulled: a kernel that wrote through a host
    // pointer, or a missing map, would show here. The array knows it is stale.
    EXPECT_EQ(dst.host_for_overwrite()[0], Real(-1));
    EXPECT_TRUE(dst.host_stale());
    EXPECT_FALSE(src.host_stale());   // only read by the kernel
    EXPECT_NE(src.device_read(), src.host());
  } else {
    EXPECT_FALSE(dst.host_stale());   // one buffer: never stale
    EXPECT_EQ(src.device_read(), src.host());
  }
  dst.pull();
  for (Index i = 0; i < n; ++i) ASSERT_EQ(dst[i], Real(n - 1 - i));
}

TEST(Backends, AHostReadOfAStaleCopyThrowsWhereTheDeviceHasItsOwnMemory) {
  if (!separate_device_memory() || !kCheckHostCopies) GTEST_SKIP() << "host and device share the buffer, or unchecked";
  DeviceArray<Real> a(8, Real(1)), b(8, Real(0));
  DeviceArray<Index> perm(8);
  perm.push();
  gather_real(a.device_read(), b.device(), perm.device_read(), 8);
  EXPECT_THROW((void)b[0], std::logic_error);
  const DeviceArray<Real>& cb = b;
  EXPECT_THROW((void)cb.host(), std::logic_error);
  b.pull();
  EXPECT_EQ(b[0], Real(1));   // perm is all zeros: b[i] = a[0]
  // A write needs the current copy too (a push would carry the stale rest to the device).
  (void)b.device();
  EXPECT_THROW(b[3] = Real(2), std::logic_error);
  std::fill(b.host_for_overwrite(), b.host_for_overwrite() + 8, Real(3));
  b.push();
  EXPECT_EQ(b[3], Real(3));
}

TEST(Backends, EngineStateIsDeviceResidentAndPulledForSnapshots) {
  Config c = bare();
  c.gravity.enabled = true;
  c.time.dt = 1e-6;
  Scene s;
  add(s, 5e-6, 5e-6, 5e-6);
  Engine e(c, s);
  for (int i = 0; i < 10; ++i) e.step();
  // Free fall under velocity Verlet is exact: z = z0 - g t^2 / 2.
  if (separate_device_memory()) {   // the host copy is stale until pulled
    EXPECT_TRUE(e.store().z.host_stale());
    EXPECT_EQ(double(e.store().z.host_for_overwrite()[0]), 5e-6);
  }
  const Snapshot q = e.snapshot();
  const double t = 1e-5;
  EXPECT_NEAR(q.z[0], 5e-6 - 0.5 * 9.81 * t * t, sizeof(Real) == 8 ? 1e-15 : 2e-12);
  EXPECT_NEAR(q.vz[0], -9.81 * t, sizeof(Real) == 8 ? 1e-15 : 1e-9);
}

// The host copies of arrays of 2 MiB and more start on a 2 MiB boundary, where the system can
// give them huge pages (huge_pages.hpp); smaller ones come from the ordinary heap. Both hold
// what was assigned, keep it through a move, and give their memory back on reassignment.
TEST(Backends, LargeHostArraysStartOnAHugePageBoundary) {
  DeviceArray<double> big(kHugePage / sizeof(double) + 1, 2.5), small(1000, 1.5);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.host_for_overwrite()) % kHugePage, 0u);
  EXPECT_EQ(big[0], 2.5);
  EXPECT_EQ(big[big.size() - 1], 2.5);
  EXPECT_EQ(small[999], 1.5);
  DeviceArray<double> moved(std::move(big));
  EXPECT_EQ(moved.size(), kHugePage / sizeof(double) + 1);
  EXPECT_EQ(moved[moved.size() - 1], 2.5);
  moved.assign(10, 3.0);   // back to the heap
  EXPECT_EQ(moved[9], 3.0);
  std::vector<double, HugePageAllocator<double>> v(3 * kHugePage / sizeof(double), 1.0);
  v.resize(v.size() / 3);   // shrinking keeps the block
  v.shrink_to_fit();        // and this frees it through the allocator's large branch
  EXPECT_EQ(v.back(), 1.0);
}

TEST(Backends, ScanMatchesASerialPrefixSum) {
  const Index n = 10007, nb = 64;
  DeviceArray<Index> in(n), out(n + 1), bs(nb);
  for (Index i = 0; i < n; ++i) in[i] = (i * 7919) % 13;
  in.push();
  exclusive_scan(in.device_read(), out.device(), n, bs.device(), nb);
  out.pull();
  Index acc = 0;
  for (Index i = 0; i < n; ++i) {
    ASSERT_EQ(out[i], acc) << i;
    acc += in[i];
  }
  EXPECT_EQ(out[n], acc);
}
