// drydem: an array owned on the host and mapped once to the offload device.
//
// The host vector owns the storage; map() places a copy on the device with
// `target enter data` and remembers its device address, which kernels use. On the
// host backend the device address is the host address and push/pull do nothing.
// The pragmas live in kernels/device_memory.cpp, the one file compiled for the device
// that does the mapping, so host files need no offload flags.
#pragma once
#include <cstddef>
#include <utility>
#include <vector>

namespace drydem {

// kernels/device_memory.cpp
void* device_map(void* host, std::size_t bytes);      // enter data map(to), returns device address
void device_unmap(void* host, std::size_t bytes);     // exit data map(delete)
void device_push(void* host, std::size_t bytes);      // update to
void device_pull(void* host, std::size_t bytes);      // update from

template <class T>
class DeviceArray {
 public:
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
  T* host() { return host_.data(); }
  const T* host() const { return host_.data(); }
  T& operator[](std::size_t i) { return host_[i]; }
  const T& operator[](std::size_t i) const { return host_[i]; }
  std::vector<T>& host_vector() { return host_; }
  // The address kernels use.
  T* device() const { return dev_; }

  // host -> device
  void push() { if (!host_.empty()) device_push(host_.data(), bytes()); }
  // device -> host
  void pull() { if (!host_.empty()) device_pull(host_.data(), bytes()); }
  void swap(DeviceArray& o) noexcept {
    host_.swap(o.host_);
    std::swap(dev_, o.dev_);
  }
  std::size_t bytes() const { return host_.size() * sizeof(T); }

 private:
  void map() { dev_ = host_.empty() ? nullptr : static_cast<T*>(device_map(host_.data(), bytes())); }
  void release() {
    if (!host_.empty() && dev_) device_unmap(host_.data(), bytes());
    host_.clear();
    host_.shrink_to_fit();
    dev_ = nullptr;
  }

  std::vector<T> host_;
  T* dev_ = nullptr;
};

}  // namespace drydem
