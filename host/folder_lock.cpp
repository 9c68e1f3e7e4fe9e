#include "folder_lock.hpp"
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>
#include <filesystem>

namespace drydem {

FolderLock::FolderLock(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError("cannot create output folder '" + dir + "': " + ec.message());
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw OutputError("cannot create the lock file '" + path + "': " + std::strerror(errno));
  // A few tries over 0.2 s: `drydem sweep --status` and the sweep scripts test the lock with
  // a shared lock held for microseconds, which must not refuse a run that starts then.
  int rc = -1, err = 0;
  for (int attempt = 0; attempt < 10; ++attempt) {
    rc = ::flock(fd_, LOCK_EX | LOCK_NB);
    err = errno;
    if (rc == 0 || err != EWOULDBLOCK) break;
    ::usleep(20000);
  }
  if (rc != 0) {
    char pid[32] = {0};
    const ssize_t n = ::pread(fd_, pid, sizeof pid - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK) {
      std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : std::string("?");
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      throw OutputError("the output folder '" + dir + "' is in use by another drydem process (pid " + holder +
                        "); nothing was written. Wait for it, or choose another --out");
    }
    throw OutputError("cannot lock the output folder '" + dir + "': " + std::strerror(err));
  }
  // The holder's pid, for the message of the next one.
  const std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t w = ::pwrite(fd_, me.data(), me.size(), 0);
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);   // releases the flock; the file stays, empty of meaning
}

}  // namespace drydem
