// drydem memory benchmark: what this machine's memory gives one thread at a given footprint,
// in the memory the particle store uses (huge_pages.hpp). It explains throughput's cost
// against N: a scene's arrays are about 900 bytes a particle (throughput's device_bytes), so
// 1e6 particles stand on about 0.9 GB, and a particle-step there waits on what a load costs
// at that footprint.
//
// For each footprint (MiB, doubling from --min-mib to --max-mib):
//   read_gb_per_s  a sequential sum over the array (eight sums, so the adds do not bound it);
//   load_ns        a dependent load: a pointer chase through every cache line of the array
//                  in one random cycle, so neither the prefetchers nor the out-of-order core
//                  hide it (the latency a gather of a far neighbour meets).
// JSON goes to stdout (and --json FILE).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numeric>
#include <random>
#include <vector>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include "drydem/huge_pages.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Lines = std::vector<std::uint64_t, drydem::HugePageAllocator<std::uint64_t>>;
constexpr std::size_t kLine = 64 / sizeof(std::uint64_t);   // words in a cache line

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Bytes per second of a sequential read, the best of `repeats` passes of at least `bytes`.
double read_rate(const Lines& a, int repeats, double& sink) {
  const std::size_t n = a.size();
  double best = 0;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    std::uint64_t s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (std::size_t i = 0; i + 8 <= n; i += 8)
      for (int k = 0; k < 8; ++k) s[k] += a[i + k];
    const double t = seconds_since(t0);
    sink += double(s[0] + s[1] + s[2] + s[3] + s[4] + s[5] + s[6] + s[7]);
    best = std::max(best, double(n * sizeof(std::uint64_t)) / t);
  }
  return best;
}

// Seconds per load of a chase through the lines of `a` in one random cycle.
double load_time(Lines& a, std::uint64_t seed, long long loads, double& sink) {
  const std::size_t lines = a.size() / kLine;
  std::vector<std::uint32_t> order(lines);
  std::iota(order.begin(), order.end(), 0u);
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  for (std::size_t k = 0; k < lines; ++k) a[order[k] * kLine] = order[(k + 1) % lines] * kLine;
  std::uint64_t at = order[0] * kLine;
  for (std::size_t k = 0; k < std::min<std::size_t>(lines, 1 << 16); ++k) at = a[at];   // warm the start
  const auto t0 = Clock::now();
  for (long long k = 0; k < loads; ++k) at = a[at];
  const double t = seconds_since(t0);
  sink += double(at);
  return t / double(loads);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"drydem memory benchmark: one thread's sequential read rate and dependent-load time against the footprint"};
  int min_mib = 1, max_mib = 1024;
  long long loads = 4000000;
  std::uint64_t seed = 1;
  std::string json_path;
  app.add_option("--min-mib", min_mib, "smallest footprint, MiB")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--max-mib", max_mib, "largest footprint, MiB (doubling from --min-mib)")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--loads", loads, "dependent loads timed at each footprint")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--seed", seed, "seed of the random cycles")->capture_default_str();
  app.add_option("--json", json_path, "also write the JSON to this file");
  CLI11_PARSE(app, argc, argv);
  if (max_mib < min_mib) {
    std::cerr << "memory: --max-mib (" << max_mib << ") is below --min-mib (" << min_mib << ")\n";
    return 2;
  }
  nlohmann::json out;
  out["benchmark"] = "memory";
  out["threads"] = 1;
  out["memory"] = "huge pages where Linux gives them (include/drydem/huge_pages.hpp), as the particle store";
  double sink = 0;
  for (long long mib = min_mib; mib <= max_mib; mib *= 2) {
    const std::size_t words = std::size_t(mib) << 17;   // 2^20 / 8
    Lines a(words);
    for (std::size_t i = 0; i < words; ++i) a[i] = i;   // touched: no first-touch faults timed
    const int repeats = int(std::clamp<long long>(4096 / mib, 3, 64));
    const double rate = read_rate(a, repeats, sink);
    const double load = load_time(a, seed, loads, sink);
    std::cerr << "memory: " << mib << " MiB: read " << rate / 1e9 << " GB/s, dependent load " << load * 1e9 << " ns\n";
    out["footprints"].push_back({{"mib", mib}, {"read_gb_per_s", rate / 1e9}, {"load_ns", load * 1e9}});
  }
  out["checksum"] = sink;   // keeps the sums and the chase from being optimised away
  const std::string text = out.dump(2);
  std::cout << text << "\n";
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << text << "\n";
    if (!f) {
      std::cerr << "memory: cannot write " << json_path << "\n";
      return 1;
    }
  }
  return 0;
}
