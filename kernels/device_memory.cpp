// device_memory: the data region of the particle store. Every array is mapped once and
// stays on the device; only output and checkpoints pull it back.
#include <omp.h>
#include <cstddef>
#include "drydem/device_array.hpp"

namespace drydem {

#if defined(DRYDEM_OFFLOAD)
void* device_map(void* host, std::size_t bytes) {
  char* p = static_cast<char*>(host);
#pragma omp target enter data map(to: p[0:bytes])
  void* d = nullptr;
#pragma omp target data use_device_ptr(p)
  { d = p; }
  return d;
}
void device_unmap(void* host, std::size_t bytes) {
  char* p = static_cast<char*>(host);
#pragma omp target exit data map(delete: p[0:bytes])
}
void device_push(void* host, std::size_t bytes) {
  char* p = static_cast<char*>(host);
#pragma omp target update to(p[0:bytes])
}
void device_pull(void* host, std::size_t bytes) {
  char* p = static_cast<char*>(host);
#pragma omp target update from(p[0:bytes])
}
#else
void* device_map(void* host, std::size_t) { return host; }
void device_unmap(void*, std::size_t) {}
void device_push(void*, std::size_t) {}
void device_pull(void*, std::size_t) {}
#endif

}  // namespace drydem

namespace drydem {
int offload_device_count() { return omp_get_num_devices(); }
}  // namespace drydem
