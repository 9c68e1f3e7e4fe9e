#include "checkpoint.hpp"
#include <fcntl.h>
#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <xxhash.h>
#include "output.hpp"

namespace drydem {
namespace {

// The footer after the payload: a tag, the payload's length and its XXH3-64 hash, so that a
// truncated, extended or flipped file is refused before any byte of it is used.
constexpr char kFooterTag[8] = {'X', 'X', 'H', '3', '-', '6', '4', '\0'};
constexpr std::size_t kFooterSize = sizeof kFooterTag + 2 * sizeof(std::uint64_t);

std::string footer(const std::string& payload) {
  const std::uint64_t n = payload.size(), h = XXH3_64bits(payload.data(), payload.size());
  std::string f(kFooterTag, sizeof kFooterTag);
  f.append(reinterpret_cast<const char*>(&n), sizeof n);
  f.append(reinterpret_cast<const char*>(&h), sizeof h);
  return f;
}

std::string hex(std::uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

}  // namespace

std::uint64_t checksum(const std::string& bytes) { return XXH3_64bits(bytes.data(), bytes.size()); }

void write_checkpoint_file(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  auto fail = [&](const std::string& what) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw OutputError("checkpoint: " + what + ": " + std::strerror(err) +
                      (access(path.c_str(), F_OK) == 0 ? "; the previous checkpoint '" + path + "' is intact"
                                                       : "; no earlier checkpoint exists"));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("cannot create '" + tmp + "'");
  const std::string data = bytes + footer(bytes);
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t w = ::write(fd, data.data() + done, data.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      errno = err;
      fail("writing '" + tmp + "' failed");
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    errno = err;
    fail("flushing '" + tmp + "' failed");
  }
  if (::close(fd) != 0) fail("closing '" + tmp + "' failed");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename '" + tmp + "' to '" + path + "'");
}

std::string read_checkpoint_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw CheckpointError("'" + path + "' is not a file (a folder?); the run cannot be resumed");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("cannot read checkpoint '" + path + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw CheckpointError("cannot read checkpoint '" + path + "': " + std::strerror(errno));
  std::string data = ss.str();
  const std::string damaged = path + " is damaged";
  const std::string tail = "; the run cannot be resumed";
  if (data.size() < kFooterSize || std::memcmp(data.data() + data.size() - kFooterSize, kFooterTag, sizeof kFooterTag) != 0)
    throw CheckpointError(damaged + " (no checksum footer: truncated, or written by a drydem before checkpoints had one)" + tail);
  std::uint64_t n = 0, stored = 0;
  std::memcpy(&n, data.data() + data.size() - 2 * sizeof(std::uint64_t), sizeof n);
  std::memcpy(&stored, data.data() + data.size() - sizeof(std::uint64_t), sizeof stored);
  if (n != data.size() - kFooterSize)
    throw CheckpointError(damaged + " (" + std::to_string(data.size() - kFooterSize) + " bytes of payload, the footer says " +
                          std::to_string(n) + ")" + tail);
  data.resize(static_cast<std::size_t>(n));
  const std::uint64_t h = checksum(data);
  if (h != stored)
    throw CheckpointError(damaged + " (checksum " + hex(h) + ", stored " + hex(stored) + ")" + tail);
  return data;
}

}  // namespace drydem
