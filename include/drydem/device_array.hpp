// drydem: an array owned on the host and mapped once to the offload device.
//
// The host vector owns the storage; map() places a copy on the device with
// `target enter data` and remembers its device address, which kernels use. On the
// host backend the device address is the host address and push/pull do nothing.
// The pragmas live in kernels/device_memory.cpp, the one file compiled for the device
// that does the mapping, so host files need no offload flags.
//
// Where the device has memory of its own, the array knows whether its host copy is current:
// handing out the device address (to a kernel, a view or a gather, which may write through
// it) makes the host copy stale, and pull(), push() and assign() make the two equal again.
// With DRYDEM_CHECK_HOST_COPIES (debug builds and the X86 emulated device, see
// CMakeLists.txt) every host access to a stale copy throws std::logic_error, so code that
// forgets a pull fails in the tests instead of reading old values.
#pragma once
#include <cstddef>
#include <stdexcept>
#include <utility>
#include <vector>
#include "drydem/huge_pages.hpp"

namespace drydem {

#if defined(DRYDEM_CHECK_HOST_COPIES)
inline constexpr bool kCheckHostCopies = true;
#else
inline constexpr bool kCheckHostCopies = false;
#endif

// kernels/device_memory.cpp
void* device_map(void* host, std::size_t bytes);      // enter data map(to), returns device address
void device_unmap(void* host, std::size_t bytes);     // exit data map(delete)
void device_push(void* host, std::size_t bytes);      // update to
void device_pull(void* host, std::size_t bytes);      // update from

template <class T>
class DeviceArray {
 public:
  // The host copy: in huge pages where it is large (huge_pages.hpp).
  using HostVector = std::vector<T, HugePageAllocator<T>>;
  DeviceArray() = default;
  explicit DeviceArray(std::size_t n, T value = T{}) { assign(n, value); }
  DeviceArray(const DeviceArray&) = delete;
  DeviceArray& operator=(const DeviceArray&) = delete;
  DeviceArray(DeviceArray&& o) noexcept { swap(o); }
  DeviceArray& operator=(DeviceArray&& o) noexcept { release(); swap(o); return *this; }
  ~DeviceArray() { release(); }

  // Resize on the host and the device; contents become `value` on both.
  void assign(std::size_t n, T value = T{}) {
    release();
    host_.assign(n, value);
    map();
  }
  std::size_t size() const { return host_.size(); }
  // The host copy (checked: see above).
  T* host() { check_host(); return host_.data(); }
  const T* host() const { check_host(); return host_.data(); }
  T& operator[](std::size_t i) { check_host(); return host_[i]; }
  const T& operator[](std::size_t i) const { check_host(); return host_[i]; }
  const HostVector& host_vector() const { check_host(); return host_; }
  // The host buffer, to be overwritten whole and then pushed (not checked: what it held does
  // not matter).
  T* host_for_overwrite() { return host_.data(); }
  // The address kernels use. The host copy is stale from here until the next pull or push.
  T* device() const {
    stale_ = separate();
    return dev_;
  }
  // The address for a kernel that only reads the array: the host copy stays current.
  const T* device_read() const { return dev_; }
  // Whether a kernel may have changed the device copy since the host copy was last made equal.
  bool host_stale() const { return stale_; }

  // host -> device
  void push() {
    if (!host_.empty()) device_push(host_.data(), bytes());
    stale_ = false;
  }
  // device -> host
  void pull() {
    if (!host_.empty()) device_pull(host_.data(), bytes());
    stale_ = false;
  }
  void swap(DeviceArray& o) noexcept {
    host_.swap(o.host_);
    std::swap(dev_, o.dev_);
    std::swap(stale_, o.stale_);
  }
  std::size_t bytes() const { return host_.size() * sizeof(T); }

 private:
  void map() {
    dev_ = host_.empty() ? nullptr : static_cast<T*>(device_map(host_.data(), bytes()));
    stale_ = false;
  }
  bool separate() const { return dev_ != nullptr && static_cast<const void*>(dev_) != static_cast<const void*>(host_.data()); }
  void check_host() const {
    if constexpr (kCheckHostCopies)
      if (stale_)
        throw std::logic_error("DeviceArray: host access to a copy that a kernel may have changed on the device "
                               "since the last pull (pull it first, or use host_for_overwrite)");
  }
  void release() {
    if (!host_.empty() && dev_) device_unmap(host_.data(), bytes());
    host_.clear();
    host_.shrink_to_fit();
    dev_ = nullptr;
  }

  HostVector host_;
  T* dev_ = nullptr;
  mutable bool stale_ = false;
};

}  // namespace drydem
