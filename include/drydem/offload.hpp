// drydem: the one place where the kernel pragma is chosen.
//
// Every kernel is one loop body. DRYDEM_FOR puts it on the offload device as a combined
// `target teams distribute parallel for` (data already resident, pointers are device
// addresses), or on host OpenMP threads when the build has no offload target.
// Kernel arguments are view structs of raw pointers: pass them with firstprivate.
#pragma once

// Two levels so that the clause list is macro-expanded before it is stringized.
#define DRYDEM_PRAGMA(...) DRYDEM_PRAGMA_I(__VA_ARGS__)
#define DRYDEM_PRAGMA_I(...) _Pragma(#__VA_ARGS__)
#define DRYDEM_UNPAREN(...) __VA_ARGS__

// DRYDEM_FOR(clauses): one kernel loop.
// DRYDEM_FOR_REDUCE((reduction clauses), (reduced variables), clauses): a kernel loop whose
// reduced scalars come back to the host (mapped tofrom on a device).
#if defined(DRYDEM_OFFLOAD)
#define DRYDEM_FOR(...) DRYDEM_PRAGMA(omp target teams distribute parallel for __VA_ARGS__)
#define DRYDEM_FOR_REDUCE(reds, vars, ...)                                           \
  DRYDEM_PRAGMA(omp target teams distribute parallel for DRYDEM_UNPAREN reds        \
                map(tofrom: DRYDEM_UNPAREN vars) __VA_ARGS__)
#else
#define DRYDEM_FOR(...) DRYDEM_PRAGMA(omp parallel for schedule(static) __VA_ARGS__)
#define DRYDEM_FOR_REDUCE(reds, vars, ...) \
  DRYDEM_PRAGMA(omp parallel for schedule(static) DRYDEM_UNPAREN reds __VA_ARGS__)
#endif
// DRYDEM_FOR_REDUCE_SIMD: the same, and on the host also `simd`: the loop's particles go 4 to
// a vector (AVX2, double). Only for bodies without calls that have no vector form (exp).
#if defined(DRYDEM_OFFLOAD)
#define DRYDEM_FOR_REDUCE_SIMD(reds, vars, ...) DRYDEM_FOR_REDUCE(reds, vars, __VA_ARGS__)
#else
#define DRYDEM_FOR_REDUCE_SIMD(reds, vars, ...) \
  DRYDEM_PRAGMA(omp parallel for simd schedule(static) DRYDEM_UNPAREN reds __VA_ARGS__)
#endif
// DRYDEM_FOR_IF(cond, clauses): a loop too short to share out unless cond holds, on the host,
// where starting the team costs more than such a loop (a few microseconds here). One thread
// runs it otherwise. A device runs it as DRYDEM_FOR, cond unread.
#if defined(DRYDEM_OFFLOAD)
#define DRYDEM_FOR_IF(cond, ...) DRYDEM_FOR(__VA_ARGS__)
#else
#define DRYDEM_FOR_IF(cond, ...) DRYDEM_PRAGMA(omp parallel for schedule(static) if (cond) __VA_ARGS__)
#endif
#define DRYDEM_ATOMIC_CAPTURE DRYDEM_PRAGMA(omp atomic capture)
#define DRYDEM_ATOMIC_UPDATE DRYDEM_PRAGMA(omp atomic update)

// Per-pair physics must inline into the traversal loops (a call per neighbour costs a third
// of the pair kernel's time otherwise).
#define DRYDEM_INLINE inline __attribute__((always_inline))

namespace drydem {
// True when kernels run on an offload device with memory of its own.
#if defined(DRYDEM_OFFLOAD)
inline constexpr bool kOffload = true;
#else
inline constexpr bool kOffload = false;
#endif
}  // namespace drydem
