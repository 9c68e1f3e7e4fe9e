// drydem host: checkpoints. A checkpoint is one binary file holding the whole state of a
// run (the engine's arrays in their current order, the neighbour list with its spring
// history, the bodies, the time-step state, the diagnostics' start values, the output's
// frames and series so far, the run loop's counters), so a resumed run continues bitwise as
// if it had not stopped (same backend, same thread count). It is written to NAME.tmp,
// flushed to disk and renamed over NAME: a failed write leaves the previous checkpoint.
#pragma once
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace drydem {

// A checkpoint that cannot be read or does not belong to this run (exit 2).
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Blob {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T, class A>
  void put(const std::vector<T, A>& v) {
    put(static_cast<std::uint64_t>(v.size()));
    bytes_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void put(const std::string& s) {
    put(static_cast<std::uint64_t>(s.size()));
    bytes_.append(s);
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

class BlobReader {
 public:
  explicit BlobReader(std::string bytes) : bytes_(std::move(bytes)) {}
  template <class T>
  void get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof v);
    std::memcpy(&v, bytes_.data() + at_, sizeof v);
    at_ += sizeof v;
  }
  template <class T>
  void get(std::vector<T>& v) {
    std::uint64_t n = 0;
    get(n);
    if (n > (bytes_.size() - at_) / (sizeof(T) ? sizeof(T) : 1)) throw CheckpointError("checkpoint: truncated");
    v.resize(static_cast<std::size_t>(n));
    std::memcpy(v.data(), bytes_.data() + at_, v.size() * sizeof(T));
    at_ += v.size() * sizeof(T);
  }
  void get(std::string& s) {
    std::uint64_t n = 0;
    get(n);
    need(static_cast<std::size_t>(n));
    s.assign(bytes_.data() + at_, static_cast<std::size_t>(n));
    at_ += static_cast<std::size_t>(n);
  }
  // Reads a value and checks it against the expected one (a header field).
  template <class T>
  void expect(const T& want, const char* what) {
    T v{};
    get(v);
    if (!(v == want)) throw CheckpointError(std::string("checkpoint: ") + what + " differs from this run's");
  }
  bool done() const { return at_ == bytes_.size(); }

 private:
  void need(std::size_t n) const {
    if (bytes_.size() - at_ < n) throw CheckpointError("checkpoint: truncated");
  }
  std::string bytes_;
  std::size_t at_ = 0;
};

// Writes bytes and a footer (tag, length, XXH3-64 of the bytes) to path through path.tmp,
// fsync and rename; throws OutputError with a message that says the previous checkpoint (if
// any) is intact.
void write_checkpoint_file(const std::string& path, const std::string& bytes);
// Reads a whole file and returns the bytes before its footer; throws CheckpointError when it is
// missing or unreadable, or when the length or the checksum differ from the footer's.
std::string read_checkpoint_file(const std::string& path);
// XXH3-64 of bytes (also the resolved configuration's hash in a checkpoint).
std::uint64_t checksum(const std::string& bytes);

}  // namespace drydem
