// drydem host: an exclusive lock on an output folder (flock on DIR/.lock), held by a run,
// a resumed run or build-scene for as long as it writes there, so that a second drydem
// process into the same folder is refused before it touches anything.
#pragma once
#include <string>
#include "output.hpp"

namespace drydem {

class FolderLock {
 public:
  // Creates dir if needed and takes the lock; throws OutputError naming the folder and the
  // holder's pid when another process holds it (exit code 1).
  explicit FolderLock(const std::string& dir);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace drydem
