// Helpers of the tests that drive the drydem binary: a shell command's exit code and output,
// a scratch folder per test binary and name, whole files written and read.
#pragma once
#include <sys/wait.h>
#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include "test_util.hpp"

namespace drydem::test {

struct Result {
  int code = -1;
  std::string output;
};

// A shell command's exit code and output (stdout and stderr together).
inline Result shell(const std::string& cmd) {
  Result r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) r.output += buf;
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// `drydem ARGS` (the binary under test).
inline Result run_cli(const std::string& args) { return shell(binary_path() + " " + args); }

inline void write_file(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace drydem::test
