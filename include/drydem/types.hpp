// drydem: the scalar and index types shared by host and kernels.
#pragma once
#include <cstdint>

namespace drydem {

#if defined(DRYDEM_REAL_IS_FLOAT)
using Real = float;
#else
using Real = double;
#endif

// Particle and slot indices. 32 bits: a DEM particle with its neighbour slots and contact
// history costs about 1.5 KB, so 2^31 particles exceed the memory of any single device.
using Index = std::int32_t;
// Body id of a DEM particle: -1 for a free sphere, otherwise the platelet it belongs to.
using BodyId = std::int32_t;
// Original particle id from the scene: survives every reorder, used for output and history.
using ParticleId = std::int64_t;

}  // namespace drydem
