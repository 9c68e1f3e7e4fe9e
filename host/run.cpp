// drydem run CONFIG.toml [--out DIR] [--section.key VALUE ...]
#include <omp.h>
#include <unistd.h>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <memory>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include "checkpoint.hpp"
#include "commands.hpp"
#include "config_cli.hpp"
#include "drydem/constants.hpp"
#include "diagnostics.hpp"
#include "shapes.hpp"
#include "suggest.hpp"
#include "engine.hpp"
#include "output.hpp"
#include "folder_lock.hpp"
#include <map>
#include <sstream>

namespace drydem {
namespace {

using Clock = std::chrono::steady_clock;

std::vector<std::pair<std::string, double>> series_row(const Engine& e) {
  const auto& k = e.last_kick();
  const auto& p = e.last_pair();
  std::vector<std::pair<std::string, double>> row = {{"time", e.time()},
          {"dt", e.dt()},
          {"kinetic_energy", k.kinetic},
          {"a_max", k.a_max},
          {"v_max", k.v_max},
          {"max_overlap_ratio", p.max_overlap_ratio},
          {"contacts_per_particle", e.size() ? double(p.contacts) / e.size() : 0.0},
          {"front_z", e.config().drying.enabled ? e.front_z() : std::nan("")},
          {"neighbor_rebuilds", double(e.rebuilds())},
          {"dt_bound", double(static_cast<int>(e.last_bound()))}};
  if (e.features().binder) {
    row.emplace_back("bonds", double(e.bonds()));
    row.emplace_back("bonds_broken", double(e.bonds_broken()));
  }
  return row;
}

// Where a run's wall time went: the engine's stages, and the rest of the run loop (frames,
// series, diagnostics, checkpoints, progress) as "output_and_other", each in seconds and as a
// fraction of the run's wall time.
nlohmann::json stage_json(const Engine& e, double wall) {
  nlohmann::json j, frac;
  double sum = 0;
  for (int k = 0; k < static_cast<int>(Stage::Count); ++k) {
    const double v = e.stage_seconds()[k];
    j[stage_name(static_cast<Stage>(k))] = v;
    frac[stage_name(static_cast<Stage>(k))] = wall > 0 ? v / wall : 0.0;
    sum += v;
  }
  j["output_and_other"] = std::max(0.0, wall - sum);
  frac["output_and_other"] = wall > 0 ? std::max(0.0, wall - sum) / wall : 0.0;
  j["fraction"] = frac;
  return j;
}

// Rewrites `CONFIG.toml` (the first bare argument, not the value of an option before it) as
// `--config CONFIG.toml`.
std::vector<std::string> with_config_flag(int argc, char** argv) {
  std::vector<std::string> a;
  bool done = false;
  auto takes_value = [](const std::string& o) {
    return o.rfind("--", 0) == 0 && o.find('=') == std::string::npos && o != "--quiet" && o != "--help" &&
           o != "--version";
  };
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    if (!done && !s.empty() && s[0] != '-' && (i == 1 || !takes_value(argv[i - 1]))) {
      a.push_back("--config");
      done = true;
    }
    a.push_back(s);
  }
  return a;
}

// The long names of app's options without their dashes; keys_only: only `section.key` ones.
std::vector<std::string> option_names(const CLI::App& app, bool keys_only) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options())
    for (const auto& n : o->get_lnames())
      if (!keys_only || n.find('.') != std::string::npos) names.push_back(n);
  return names;
}

// For the arguments CLI11 did not expect: the known option nearest to the first unknown one,
// "; did you mean '--material.density'?" for --materail.density, or "".
std::string unexpected_hint(const CLI::App& app) {
  const std::vector<std::string> names = option_names(app, false);
  for (const auto& a : app.remaining())
    if (a.size() > 2 && a.rfind("--", 0) == 0) return did_you_mean(a.substr(2, a.find('=') - 2), names, "--");
  return std::string();
}

std::string explain(const CLI::ParseError& e, const std::string& config, const CLI::App& app) {
  std::string m = e.what();
  if (m.rfind("line ", 0) == 0) return config + ": " + m;   // FlatToml: where in the file, and what
  const std::string unk = "INI was not able to parse ";
  if (m.rfind(unk, 0) == 0) {
    const std::string key = m.substr(unk.size());
    return "unknown key '" + key + "' in " + config + did_you_mean(key, option_names(app, true));
  }
  return m;
}

const std::string kVersion = std::string("drydem ") + DRYDEM_VERSION;

volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_signal(int sig) { g_signal = sig; }

// The run loop's own state, saved with every checkpoint.
struct LoopState {
  double next_frame = -1, next_sample = 0, last_frame = -1, last_sample = -1, quiet_since = -1;
  double wall_before = 0;   // wall seconds of the earlier parts of a resumed run
  long long steps_before = 0;
  int threads = 0;
  int end = 0;   // 0: the loop is going; 1: it ended (run.max_time / max_steps); 2: converged
};

// v4: a checksum footer (checkpoint.cpp) and the resolved configuration with its hash.
// v5: the predicted velocity of the damping (kernels/integrate.cpp) changed the trajectory,
// so a v4 checkpoint cannot continue bitwise.
// v6: the engine's wall seconds per stage (Engine::stage_seconds), so that summary.json's
// breakdown covers the whole of a resumed run.
// v7: binder bonds (their per-slot arrays and the broken count, with binder on) and PairOut's
// bond counts.
// v8: the neighbour list's wet limit (Engine::extra_above_, below which pairs lack the bridges'
// reach), and the slot arrays always in the device's order.
// v9: the outer list of two-level rebuilds and its state.
// v10: each particle's half skin (ParticleStore::hs, the neighbour list's skins grow with the
// particles' speeds) and the outer list's.
constexpr char kMagic[16] = "drydem-ckpt-v10";
constexpr std::size_t kMagicStem = 12;   // "drydem-ckpt-": the rest is the format version

// The keys --resume may change; every other key must be as the checkpoint saved it.
const char* const kResumableKeys[] = {"run.max_time", "run.checkpoint_interval", "run.progress", "run.threads"};

bool resumable(const std::string& key) {
  for (const char* k : kResumableKeys)
    if (key == k) return true;
  return false;
}

// `section.key` -> its value text, from the resolved TOML that resolved_toml() writes.
std::map<std::string, std::string> resolved_values(const std::string& text) {
  std::map<std::string, std::string> v;
  std::istringstream in(text);
  std::string line, section;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      section = line.substr(1, line.find(']') - 1);
      continue;
    }
    const auto eq = line.find(" = ");
    if (eq == std::string::npos) continue;
    v[(section.empty() ? "" : section + ".") + line.substr(0, eq)] = line.substr(eq + 3);
  }
  return v;
}

// The model a checkpoint belongs to: the resolved configuration without the resumable keys.
// Changing which keys are resumable changes this hash: bump kMagic's version with it.
std::string model_text(const std::string& resolved) {
  std::string m;
  for (const auto& [k, v] : resolved_values(resolved))
    if (!resumable(k)) m += k + " = " + v + "\n";
  return m;
}

// Throws CheckpointError naming the first key that differs between the checkpoint's
// configuration and this one (the resumable keys aside).
void check_same_model(const std::string& saved, std::uint64_t saved_hash, const std::string& now,
                      const std::string& dir) {
  if (checksum(model_text(now)) == saved_hash) return;
  const auto a = resolved_values(saved), b = resolved_values(now);
  std::string keys;
  for (const auto& [k, v] : a) {
    if (resumable(k)) continue;
    const auto it = b.find(k);
    const std::string w = it == b.end() ? "(absent)" : it->second;
    if (w != v) keys += (keys.empty() ? "" : "; ") + k + " was " + v + ", is now " + w;
  }
  for (const auto& [k, v] : b)
    if (!resumable(k) && !a.count(k)) keys += (keys.empty() ? "" : "; ") + k + " is new (" + v + ")";
  throw CheckpointError("the configuration differs from the one the checkpoint ran with (" +
                        (keys.empty() ? std::string("no key differs: the checkpoint was hashed by another build of drydem") : keys) + " in " + dir +
                        "/config.toml); only run.max_time, run.checkpoint_interval, run.progress and run.threads may change on "
                        "--resume. Undo the change, or start a new run");
}

std::string checkpoint_bytes(Engine& E, const DryingDiagnostics& diag, const RunOutput& out, const LoopState& ls,
                             const std::string& resolved) {
  Blob b;
  for (char c : kMagic) b.put(c);
  b.put(std::string(DRYDEM_BACKEND_NAME));
  b.put(static_cast<int>(sizeof(Real)));
  b.put(ls.threads);
  b.put(resolved);
  b.put(checksum(model_text(resolved)));
  b.put(ls.end);   // a run that stopped writing its last frame resumes without stepping
  E.save(b);
  diag.save(b);
  out.save(b);
  b.put(ls);
  return b.bytes();
}

// One `drydem run`, in the order it happens: open (the engine, from the scene or a checkpoint,
// then the folder and the log), the loop with its timed events, the end of the loop (how the
// run ended), the summary. Each step returns -1 to go on, or the exit code.
class RunSession {
 public:
  RunSession(const Config& cfg, const std::string& resolved, const std::string& out_dir, bool resume)
      : cfg_(cfg), resolved_(resolved), out_dir_(out_dir), resume_(resume), ckpt_path_(out_dir + "/checkpoint.bin") {}

  int run() {
    if (cfg_.run.threads > 0) omp_set_num_threads(cfg_.run.threads);
    // From the start: a signal while the scene is built stops the run at its first step, with
    // a checkpoint.
    g_signal = 0;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    int code = open_engine();
    if (code < 0) code = open_folder();
    if (code >= 0) return code;
    prepare_loop();
    try {
      first_output();
      loop();
      end_loop();
    } catch (const NonFiniteError& e) {
      if (tty_) std::fprintf(stderr, "\n");
      // The frames written so far are the good ones; the bad state goes to /failure for
      // diagnosis, outside /frames.
      try { out_->failure_state(E().snapshot(), e.step, e.particle); } catch (...) {}
      status_ = "failed";
      message_ = e.what();
      code_ = kExitNonFinite;
      log_->error("stopped: {}", e.what());
    } catch (const OutputError& e) {
      if (tty_) std::fprintf(stderr, "\n");
      log_->error("stopped: {}", e.what());
      // The frames so far stay in run.h5.partial; a checkpoint of this state (if it fits) lets
      // the run go on once there is room: the frame that failed is written again.
      try {
        checkpoint();
        log_->error("the state is in {}: free space, then `drydem run --resume {}` goes on", ckpt_path_, out_dir_);
      } catch (const std::exception& c) {
        log_->error("{}", c.what());
      }
      log_->flush();
      return kExitIo;
    }
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    return write_summary();
  }

 private:
  Engine& E() { return *eng_; }

  // The engine: the configuration checked, the checkpoint's header read (on --resume), the
  // scene built.
  int open_engine() {
    try {
      validate(cfg_);
      if (resume_) {
        ck_ = std::make_unique<BlobReader>(read_checkpoint_file(ckpt_path_));
        char magic[sizeof kMagic];
        for (char& c : magic) ck_->get(c);
        if (std::memcmp(magic, kMagic, kMagicStem) != 0) throw CheckpointError("the file type (not a drydem checkpoint)");
        if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) {
          magic[sizeof magic - 1] = '\0';
          throw CheckpointError(std::string("it was written by another version of drydem (format ") +
                                (magic + kMagicStem) + "; this build reads " + (kMagic + kMagicStem) +
                                "); rerun without --resume, or resume with the drydem that wrote it");
        }
        ck_->expect(std::string(DRYDEM_BACKEND_NAME), "the backend");
        ck_->expect(static_cast<int>(sizeof(Real)), "the precision");
      }
      const Scene scene = make_scene(cfg_);
      eng_ = std::make_unique<Engine>(cfg_, scene);
    } catch (const ConfigError& e) {
      std::fprintf(stderr, "drydem run: error: %s\n", e.what());
      return kExitConfig;
    } catch (const CheckpointError& e) {
      std::fprintf(stderr, "drydem run: error: cannot resume from '%s': %s\n", ckpt_path_.c_str(), e.what());
      return kExitConfig;
    } catch (const NonFiniteError& e) {
      std::fprintf(stderr, "drydem run: error: the start state: %s\n", e.what());
      return kExitConfig;
    } catch (const std::bad_alloc&) {
      std::fprintf(stderr, "drydem run: error: out of memory setting up the scene (neighbor.max_neighbors, scene size)\n");
      return kExitIo;
    }
    // Platelet volume for phi: the solid disc of the configured shape.
    double vpl = 0;
    if (E().body_count() > 0) {
      const PlateletConfig& pc = cfg_.platelet;
      const double rho = cfg_.material.density;
      vpl = (pc.shape_file.empty() ? make_platelet(pc.aspect_ratio, pc.layers, pc.radius, rho)
                                   : read_shape_csv(pc.shape_file, rho)).mass / rho;
    }
    diag_ = std::make_unique<DryingDiagnostics>(E(), cfg_.filament.bins, vpl);
    return -1;
  }

  // The folder: locked, its output opened (a fresh run.h5.partial, or the resumed one with the
  // checkpoint's state loaded), config.toml written, the log.
  int open_folder() {
    try {
      if (resume_) {
        resume_state();
      } else {
        lock_ = std::make_unique<FolderLock>(out_dir_);
        if (std::filesystem::exists(ckpt_path_) && !cfg_.overwrite) {
          std::fprintf(stderr, "drydem run: error: %s holds an interrupted run (checkpoint.bin): go on with "
                               "`drydem run --resume %s`, or start afresh there with --overwrite (which deletes it)\n",
                       out_dir_.c_str(), out_dir_.c_str());
          return kExitConfig;
        }
        out_ = std::make_unique<RunOutput>(out_dir_);
        out_->set_meta(cfg_, resolved_);
        write_atomic(out_dir_ + "/config.toml", resolved_);
        std::error_code ec;
        std::filesystem::remove(ckpt_path_, ec);   // the interrupted run's, with --overwrite
      }
      auto file_sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(out_dir_ + "/run.log", !resume_);
      auto err_sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
      if (cfg_.quiet) err_sink->set_level(spdlog::level::warn);   // run.log still gets every line
      log_ = std::make_shared<spdlog::logger>("drydem", spdlog::sinks_init_list{err_sink, file_sink});
      log_->set_pattern("[%Y-%m-%d %H:%M:%S] %v");
      log_->flush_on(spdlog::level::info);   // every line on disk at once: a crash or a full disk keeps the log
    } catch (const CheckpointError& e) {
      std::fprintf(stderr, "drydem run: error: cannot resume from '%s': %s\n", ckpt_path_.c_str(), e.what());
      return kExitConfig;
    } catch (const DamagedOutput& e) {
      std::fprintf(stderr, "drydem run: error: cannot resume %s: %s (start again with --overwrite)\n", out_dir_.c_str(),
                   e.what());
      return kExitConfig;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drydem run: error: %s\n", e.what());
      return kExitIo;
    }
    return -1;
  }

  // --resume: the rest of the checkpoint (the model it ran, the engine, the diagnostics, the
  // output's state, the loop's), checked against this configuration; throws CheckpointError.
  void resume_state() {
    int threads = 0;
    std::string saved;
    std::uint64_t saved_hash = 0;
    int ended = 0;
    ck_->get(threads);
    ck_->get(saved);
    ck_->get(saved_hash);
    ck_->get(ended);
    check_same_model(saved, saved_hash, resolved_, out_dir_);
    E().load(*ck_);
    diag_->load(*ck_);
    // A run whose loop had reached run.max_time (killed while finishing) just finishes; a
    // --run.max_time given now that is not after the checkpoint would stop at once: refused.
    const bool same_max_time = resolved_values(saved)["run.max_time"] == resolved_values(resolved_)["run.max_time"];
    if (!ended && !same_max_time && !(cfg_.run.max_time > E().time())) {
      char m[320];
      std::snprintf(m, sizeof m, "run.max_time = %.9g s is not after the checkpoint's time %.9g s, so the run would "
                    "stop at once; give a later --run.max_time (the checkpoint is kept)", cfg_.run.max_time, E().time());
      throw CheckpointError(m);
    }
    // Nothing in the folder changes before this: another drydem there is refused untouched.
    lock_ = std::make_unique<FolderLock>(out_dir_);
    out_ = std::make_unique<RunOutput>(out_dir_, *ck_);
    out_->set_meta(cfg_, resolved_);
    write_atomic(out_dir_ + "/config.toml", resolved_);   // the resumable keys as they are now
    ck_->get(ls_);
    if (!ck_->done()) throw CheckpointError("checkpoint: trailing bytes");
    if (threads != omp_get_max_threads())
      std::fprintf(stderr, "drydem run: warning: the checkpoint ran with %d threads, this run has %d: it goes on, "
                           "but not bitwise as the uninterrupted run would\n", threads, omp_get_max_threads());
  }

  void prepare_loop() {
    // Room for one more checkpoint (half as large again as one now) beside every frame, so that
    // a filling disk stops the run with a checkpoint it can be resumed from.
    out_->set_reserve(checkpoint_bytes(E(), *diag_, *out_, ls_, resolved_).size() * 3 / 2 + (1u << 20));
    ls_.threads = omp_get_max_threads();
    const long long n = E().size();
    if (resume_)
      log_->info("drydem {}: resuming {} at t = {:.6g} s, step {} ({} particles, {} threads)", DRYDEM_VERSION, out_dir_,
                 E().time(), E().steps(), n, omp_get_max_threads());
    else
      log_->info("drydem {} ({} backend, {} precision): {} particles, {} threads, features: friction={} rolling={} bridges={} binder={} wall={} gravity={} drag={}",
                 DRYDEM_VERSION, DRYDEM_BACKEND_NAME, sizeof(Real) == 8 ? "double" : "float", n,
                 omp_get_max_threads(), E().features().friction, E().features().rolling, E().features().bridges,
                 E().features().binder, E().features().wall, E().features().gravity, E().features().drag);
    tty_ = cfg_.run.progress && isatty(2);
    t0_ = last_progress_ = last_log_ = last_ckpt_ = Clock::now();
    mark_[0] = mark_[1] = {t0_, E().steps(), E().time()};
    fixed_warned_ = resume_ && E().fixed_dt_ratio() > 1;   // a resumed run was warned before its checkpoint
  }

  std::vector<std::pair<std::string, double>> row() {
    auto r = series_row(E());
    for (auto& kv : diag_->sample(E())) r.push_back(kv);
    return r;
  }
  void write_frame() {
    out_->frame(E().snapshot());
    ls_.last_frame = E().time();
  }
  void checkpoint() {
    ls_.wall_before += std::chrono::duration<double>(Clock::now() - last_ckpt_).count();
    last_ckpt_ = Clock::now();
    const std::string bytes = checkpoint_bytes(E(), *diag_, *out_, ls_, resolved_);
    write_checkpoint_file(ckpt_path_, bytes);
    out_->set_reserve(bytes.size() * 3 / 2 + (1u << 20));   // the next one, with room to grow
    ++checkpoints_;
  }

  // One line: simulated time, the front, speed, and the time left to run.max_time (an upper
  // bound where the run stops on convergence). The rates are those since the mark before the
  // last one (10 to 20 s ago, the start before that), not since the start: a run that slows
  // down (a packing that collapses, a front that reaches a denser region) is not promised the
  // early rate.
  std::string progress_text(Clock::time_point now) {
    const double frac = E().time() / cfg_.run.max_time;
    const double wall = std::max(std::chrono::duration<double>(now - mark_[0].at).count(), 1e-9);
    const double rate = (E().steps() - mark_[0].steps) / wall;
    const double sim_rate = (E().time() - mark_[0].time) / wall;
    const double left = sim_rate > 0 ? (cfg_.run.max_time - E().time()) / sim_rate : 0;
    char b[320];
    // A run that may stop on convergence says its time left is at most that.
    const char* bound = cfg_.run.stop_speed > 0 && left > 0 ? "at most " : "";
    std::snprintf(b, sizeof b, "t = %.4g / %.4g s (%.1f %%), front %s, step %lld, %.3g steps/s, %.3g particle-steps/s, %s%s left",
                  E().time(), cfg_.run.max_time, 100 * frac,
                  cfg_.drying.enabled ? fmt::format("{:.4g} m", E().front_z()).c_str() : "off", E().steps(), rate,
                  rate * double(E().size()), bound, left > 0 ? fmt::format("{:.0f} s", left).c_str() : "?");
    return std::string(b);
  }
  // The marks the rates are measured from: every 10 s log line shifts them.
  void shift_marks(Clock::time_point now) {
    mark_[0] = mark_[1];
    mark_[1] = {now, E().steps(), E().time()};
  }

  // The first frame and sample; a run stopped by a failed frame write (a full disk)
  // checkpointed the state after the step whose frame was due: its resume writes that frame
  // first, as the uninterrupted run did.
  void first_output() {
    if (!resume_ || out_->frames() == 0) {
      ls_.next_frame = cfg_.output.frame_interval > 0 ? 0.0 : -1.0;
      write_frame();
      if (ls_.next_frame >= 0) ls_.next_frame += cfg_.output.frame_interval;
      out_->sample(row());
      ls_.last_sample = E().time();
      ls_.next_sample = cfg_.output.series_interval;
    } else if (ls_.next_frame >= 0 && E().time() >= ls_.next_frame && E().time() > ls_.last_frame) {
      write_frame();
      ls_.next_frame += cfg_.output.frame_interval * std::floor((E().time() - ls_.next_frame) / cfg_.output.frame_interval + 1);
    }
  }

  void loop() {
    while (ls_.end == 0 && E().time() < cfg_.run.max_time && (cfg_.run.max_steps == 0 || E().steps() < cfg_.run.max_steps)) {
      if (g_signal) {
        interrupted_ = true;
        break;
      }
      E().step();
      warn_fixed_dt();
      warn_collapse();
      if (stopped_moving()) {
        converged_ = true;
        break;
      }
      timed_events();
    }
    if (tty_) std::fprintf(stderr, "\n");
  }

  // A packing whose particles touch more than 12 others on average (the most equal spheres can
  // touch without overlapping) is passing through itself: overlaps of a radius and more, far
  // outside the small overlaps Hertz's law is for (the E = 1e7 collapse, docs/model.md section
  // 11). Said once, in run.log, on stderr and in summary.json ("collapse"); the run goes on.
  void warn_collapse() {
    const Index n = E().size();
    if (collapse_.is_object() || n == 0 || E().last_pair().contacts <= Index(kCollapseContacts) * n) return;
    const double z = double(E().last_pair().contacts) / double(n);
    const double h = E().last_pair().max_overlap_ratio;
    collapse_ = {{"time_s", E().time()}, {"step", E().steps()}, {"contacts_per_particle", z},
                 {"max_overlap_ratio", h}, {"resumed", resume_}};
    log_->warn("warning: at t = {:.6g} s (step {}) the particles touch {:.3g} others on average, more than the {} "
               "equal spheres can touch without overlapping, and overlaps reach {:.3g} of the smaller radius: the "
               "packing is collapsing, outside the small overlaps Hertz's law describes, and its S and delta phi "
               "are no packing's (docs/model.md section 11: a stiffer material.youngs_modulus or another "
               "bridge.pairs rule holds it)",
               E().time(), E().steps(), z, kCollapseContacts, h);
  }

  void warn_fixed_dt() {
    if (fixed_warned_ || !(E().fixed_dt_ratio() > 1)) return;
    fixed_warned_ = true;
    log_->warn("warning: time.dt = {:.4g} s is {:.3g} times the adaptive step at step {} (set by the {} bound, "
               "time.safety = {:g}): coarser than the step docs/accuracy.md recommends{}",
               cfg_.time.dt, E().fixed_dt_ratio(), E().fixed_dt_ratio_step(), dt_bound_name(E().fixed_dt_ratio_bound()),
               cfg_.time.safety,
               E().fixed_dt_ratio_bound() == DtBound::Contact && E().fixed_dt_ratio() * cfg_.time.safety > 1 / kPi
                   ? ", and above a contact period / pi, where explicit integration of a contact is unstable"
                   : "");
  }

  // MODEL.md section 5: motion has stopped (run.stop_speed held for run.stop_hold), after the
  // front reached the plate.
  bool stopped_moving() {
    if (!(cfg_.run.stop_speed > 0)) return false;
    const bool front_done = !cfg_.drying.enabled || E().front_z() <= 0;
    if (front_done && E().last_kick().v_max < cfg_.run.stop_speed) {
      if (ls_.quiet_since < 0) ls_.quiet_since = E().time();
      return E().time() - ls_.quiet_since >= cfg_.run.stop_hold;
    }
    ls_.quiet_since = -1;
    return false;
  }

  // After a step: the series sample and the frame when due (simulated time), the checkpoint
  // and the progress lines when due (wall time).
  void timed_events() {
    const bool series_due = cfg_.output.series_interval > 0 ? E().time() >= ls_.next_sample : E().steps() % 100 == 0;
    if (series_due) {
      out_->sample(row());
      ls_.last_sample = E().time();
      if (cfg_.output.series_interval > 0)
        ls_.next_sample += cfg_.output.series_interval * std::floor((E().time() - ls_.next_sample) / cfg_.output.series_interval + 1);
    }
    if (ls_.next_frame >= 0 && E().time() >= ls_.next_frame) {
      write_frame();
      ls_.next_frame += cfg_.output.frame_interval * std::floor((E().time() - ls_.next_frame) / cfg_.output.frame_interval + 1);
    }
    const auto now = Clock::now();
    if (cfg_.run.checkpoint_interval > 0 && now - last_ckpt_ > std::chrono::duration<double>(cfg_.run.checkpoint_interval))
      checkpoint();
    if (tty_ && now - last_progress_ > std::chrono::milliseconds(500)) {
      std::fprintf(stderr, "\rdrydem: %s   ", progress_text(now).c_str());
      last_progress_ = now;
    }
    if (now - last_log_ > std::chrono::seconds(10)) {
      log_->sinks()[1]->log(spdlog::details::log_msg(
          "drydem", spdlog::level::info, "progress: " + progress_text(now)));
      log_->sinks()[1]->flush();   // the sink alone: the logger's flush_on does not see this line
      last_log_ = now;
      shift_marks(now);
    }
  }

  // How the loop ended: interrupted (a checkpoint), converged, not converged or completed; the
  // last frame and sample.
  void end_loop() {
    if (interrupted_) {
      checkpoint();
      status_ = "interrupted";
      message_ = std::string("stopped by ") + (g_signal == SIGINT ? "SIGINT" : "SIGTERM") +
                 "; the state is in checkpoint.bin: drydem run --resume " + out_dir_ + " goes on";
      code_ = kExitInterrupted;
      log_->warn("{} at t = {:.6g} s, step {}", message_, E().time(), E().steps());
      return;
    }
    if (ls_.end == 2) converged_ = true;   // resumed after the loop had ended
    ls_.end = converged_ ? 2 : 1;
    if (converged_) status_ = "converged";
    if (cfg_.run.stop_speed > 0 && !converged_) {
      status_ = "not_converged";
      message_ = "the fastest particle did not stay below run.stop_speed for run.stop_hold by the end (" +
                 std::string(E().time() >= cfg_.run.max_time ? "run.max_time" : "run.max_steps") + ")";
      code_ = kExitNotConverged;
    }
    if (E().time() > ls_.last_frame) write_frame();
    if (E().time() > ls_.last_sample) out_->sample(row());
  }

  // summary.json (docs/output.md), the files closed, the checkpoint of a finished run removed.
  int write_summary() {
    Engine& e = E();
    const long long n = e.size();
    const double wall = ls_.wall_before + std::chrono::duration<double>(Clock::now() - last_ckpt_).count();
    nlohmann::json s;
    s["drydem_version"] = DRYDEM_VERSION;
    s["backend"] = DRYDEM_BACKEND_NAME;
    s["precision"] = sizeof(Real) == 8 ? "double" : "float";
    s["threads"] = omp_get_max_threads();
    s["status"] = status_;
    if (!message_.empty()) s["message"] = message_;
    s["particles"] = n;
    s["bodies"] = e.body_count();
    s["steps"] = e.steps();
    s["converged"] = cfg_.run.stop_speed > 0 ? nlohmann::json(converged_) : nlohmann::json(nullptr);
    s["sim_time_s"] = e.time();
    s["wall_time_s"] = wall;
    s["particle_steps_per_s"] = wall > 0 ? double(n) * double(e.steps()) / wall : 0.0;
    s["checkpoints_written"] = checkpoints_;
    s["resumed"] = resume_;
    s["neighbor_rebuilds"] = e.rebuilds();
    s["steps_per_rebuild"] =
        e.rebuilds() > 0 ? nlohmann::json(double(e.steps()) / double(e.rebuilds())) : nlohmann::json(nullptr);
    s["neighbor_cell_searches"] = e.cell_searches();
    s["stage_seconds"] = stage_json(e, wall);
    s["max_neighbors"] = e.max_neighbors();
    nlohmann::json bounds;
    for (int b = 0; b < static_cast<int>(DtBound::Count); ++b)
      bounds[dt_bound_name(static_cast<DtBound>(b))] = e.bound_counts()[b];
    s["dt_bound_steps"] = bounds;
    if (cfg_.time.dt > 0)
      s["fixed_dt"] = {{"dt_s", cfg_.time.dt}, {"max_ratio_to_adaptive", e.fixed_dt_ratio()},
                       {"bound", dt_bound_name(e.fixed_dt_ratio_bound())}, {"step", e.fixed_dt_ratio_step()}};
    s["features"] = {{"friction", e.features().friction}, {"rolling", e.features().rolling},
                     {"bridges", e.features().bridges},   {"wall", e.features().wall},
                     {"gravity", e.features().gravity},   {"drag", e.features().drag},
                     {"bodies", e.features().bodies},     {"binder", e.features().binder}};
    s["final"] = {{"kinetic_energy_J", e.last_kick().kinetic},
                  {"max_speed_m_per_s", e.last_kick().v_max},
                  {"max_overlap_ratio", e.last_pair().max_overlap_ratio},
                  {"contacts_per_particle", n ? double(e.last_pair().contacts) / n : 0.0},
                  {"dt_s", e.dt()}};
    if (e.features().binder) {
      s["final"]["bonds"] = e.bonds();
      s["final"]["bonds_broken"] = e.bonds_broken();
    }
    s["collapse"] = collapse_;   // null, or when the packing was first seen collapsing (warn_collapse)
    s["frames"] = out_->frames();
    try {
      s["diagnostics"] = diag_->summary(e);
    } catch (const std::exception&) {
    }
    if (code_ == kExitNonFinite) s["last_good_frame_time_s"] = ls_.last_frame;
    if (interrupted_) s["resume"] = "drydem run --resume " + out_dir_;
    const bool complete = code_ == kExitOk || code_ == kExitNotConverged;
    s["files"] = {{"h5", complete ? "run.h5" : "run.h5.partial"}, {"xdmf", complete ? "run.xdmf" : ""},
                  {"platelets_xdmf", complete && e.body_count() > 0 ? "run_platelets.xdmf" : ""},
                  {"config", "config.toml"}, {"log", "run.log"}};
    try {
      out_->finish(complete);
      write_atomic(out_dir_ + "/summary.json", s.dump(2) + "\n");
      if (complete) {   // a finished run needs no checkpoint
        std::error_code ec;
        std::filesystem::remove(ckpt_path_, ec);
      }
    } catch (const std::exception& ex) {
      log_->error("{}", ex.what());
      return kExitIo;
    }
    log_->info("{}: {} steps, t = {:.4g} s, {:.1f} s wall, {:.3g} particle-steps/s; results in {}", status_,
               e.steps(), e.time(), wall, s["particle_steps_per_s"].get<double>(), out_dir_);
    // The fractions summary.json holds, in stage order (a bodies stage only with bodies).
    const nlohmann::json& frac = s["stage_seconds"]["fraction"];
    std::string parts;
    for (int k = 0; k < static_cast<int>(Stage::Count); ++k) {
      if (k == static_cast<int>(Stage::Bodies) && e.body_count() == 0) continue;
      const char* name = stage_name(static_cast<Stage>(k));
      parts += fmt::format("{}{} {:.0f} %", parts.empty() ? "" : ", ", name, 100 * frac[name].get<double>());
    }
    parts += fmt::format(", output and other {:.0f} %", 100 * frac["output_and_other"].get<double>());
    log_->info("wall time by stage: {}; a neighbour rebuild every {:.1f} steps, {} of {} searching the cells", parts,
               e.rebuilds() > 0 ? double(e.steps()) / double(e.rebuilds()) : 0.0, e.cell_searches(), e.rebuilds());
    return code_;
  }

  const Config& cfg_;
  const std::string& resolved_;
  const std::string out_dir_;
  const bool resume_;
  const std::string ckpt_path_;
  // Declared in this order so that they are released in the reverse one: the output is closed
  // under the folder's lock, the engine last.
  std::unique_ptr<BlobReader> ck_;
  std::unique_ptr<Engine> eng_;
  std::unique_ptr<DryingDiagnostics> diag_;
  LoopState ls_;
  std::unique_ptr<FolderLock> lock_;
  std::unique_ptr<RunOutput> out_;
  std::shared_ptr<spdlog::logger> log_;
  bool tty_ = false, fixed_warned_ = false, converged_ = false, interrupted_ = false;
  static constexpr int kCollapseContacts = 12;   // the kissing number of equal spheres
  nlohmann::json collapse_;   // null until warn_collapse() has spoken
  Clock::time_point t0_, last_progress_, last_log_, last_ckpt_;
  long long checkpoints_ = 0;
  struct Mark { Clock::time_point at; long long steps; double time; };
  Mark mark_[2];
  std::string status_ = "completed", message_;
  int code_ = kExitOk;
};

int simulate(const Config& cfg, const std::string& resolved, const std::string& out_dir, bool resume) {
  return RunSession(cfg, resolved, out_dir, resume).run();
}

}  // namespace

// Parses `NAME CONFIG.toml [--out DIR] [--section.key V ...]`; returns -1 when the command
// should go on, else its exit code (help printed, or an error reported: on stderr, or into
// *error when given).
int parse_config_command(const char* name, const char* what, int argc, char** argv, Config& cfg,
                         std::string& out_dir, std::string& resolved, std::string* error) {
  CLI::App app{std::string(name) + ": " + what + "; every key is also --section.key", name};
  app.set_config("--config", "", "TOML configuration file (may be given as the first argument)", true);
  app.add_option("--out", out_dir, "output folder")->capture_default_str();
  app.set_version_flag("-V,--version", kVersion, "print the version and exit");
  app.add_flag("-q,--quiet", cfg.quiet,
               "print only warnings and errors on the terminal: no progress, no info lines (run.log keeps them)");
  if (std::string(name) == "drydem run")
    app.add_flag("--overwrite", cfg.overwrite,
                 "start afresh in an --out folder that holds an interrupted run (deletes its checkpoint.bin)");
  add_config_options(app, cfg);
  const auto args = with_config_flag(argc, argv);
  std::vector<const char*> av{name};
  for (const auto& a : args) av.push_back(a.c_str());
  auto refuse = [&](const std::string& m) {
    if (error) *error = m;
    else std::fprintf(stderr, "%s: error: %s\n", name, m.c_str());
    return kExitConfig;
  };
  try {
    app.parse(static_cast<int>(av.size()), av.data());
  } catch (const CLI::CallForHelp&) {
    std::printf("%s", app.help().c_str());
    return kExitOk;
  } catch (const CLI::CallForVersion& v) {
    std::printf("%s\n", v.what());
    return kExitOk;
  } catch (const CLI::ExtrasError&) {
    std::string extra;
    for (const auto& a : app.remaining()) extra += " " + a;
    return refuse("unknown option or argument:" + extra + unexpected_hint(app) + " (" + name + " --help lists the keys)");
  } catch (const CLI::ParseError& e) {
    std::string cfgname;
    for (std::size_t i = 0; i + 1 < args.size(); ++i)
      if (args[i] == "--config") cfgname = args[i + 1];
    if (cfgname.empty())
      return refuse(std::string("a configuration file is needed: ") + name +
                    " CONFIG.toml [--out DIR] [--section.key V ...]");
    return refuse(explain(e, cfgname, app));
  }
  cfg.config_file = app.get_config_ptr()->as<std::string>();
  if (cfg.quiet) cfg.run.progress = false;   // after the resolved keys: config.toml keeps run.progress
  resolved = resolved_toml(app);
  return -1;
}

int parse_plain_command(CLI::App& app, int argc, char** argv, const char* name) {
  auto unused = [&](const char* a, const char* b) { return !app.get_option_no_throw(a) && !app.get_option_no_throw(b); };
  if (unused("-V", "--version")) app.set_version_flag("-V,--version", kVersion, "print the version and exit");
  // Every command but info (whose output is its answer) can be quiet: what it prints on stdout
  // is progress and info; warnings and errors go to stderr.
  bool quiet = false;
  if (std::string(name) != "drydem info" && unused("-q", "--quiet"))
    app.add_flag("-q,--quiet", quiet, "print only warnings and errors (on stderr): no progress, no info lines");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::printf("%s", app.help().c_str());
    return kExitOk;
  } catch (const CLI::CallForVersion& v) {
    std::printf("%s\n", v.what());
    return kExitOk;
  } catch (const CLI::ExtrasError& e) {
    std::fprintf(stderr, "%s: error: %s%s\n", name, e.what(), unexpected_hint(app).c_str());
    return kExitConfig;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return kExitConfig;
  }
  if (quiet && !std::freopen("/dev/null", "w", stdout)) {
    std::fprintf(stderr, "%s: error: --quiet: cannot open /dev/null\n", name);
    return kExitIo;
  }
  return -1;
}

int run_main(int argc, char** argv) {
  // drydem run --resume DIR [--run.max_time T] [--run.checkpoint_interval S] [--run.progress B] [--run.threads N]:
  // the configuration saved in DIR/config.toml, the state in DIR/checkpoint.bin.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a != "--resume" && a.rfind("--resume=", 0) != 0) continue;
    std::string dir = a == "--resume" ? (i + 1 < argc ? argv[i + 1] : "") : a.substr(9);
    if (dir.empty()) {
      std::fprintf(stderr, "drydem run: error: --resume needs the folder of the interrupted run\n");
      return kExitConfig;
    }
    std::vector<std::string> args{"drydem run", dir + "/config.toml", "--out", dir};
    for (int k = 1; k < argc; ++k) {
      if (k == i || (a == "--resume" && k == i + 1)) continue;
      const std::string o = argv[k];
      // run.threads too: a run moved to a machine with other cores goes on (with the warning
      // that the half list's sums then round differently).
      const bool allowed = o.rfind("--run.max_time", 0) == 0 || o.rfind("--run.checkpoint_interval", 0) == 0 ||
                           o.rfind("--run.progress", 0) == 0 || o.rfind("--run.threads", 0) == 0 || o == "--quiet" ||
                           o == "-q";
      if (!allowed && !(k > 1 && std::string(argv[k - 1]).rfind("--run.", 0) == 0 &&
                        std::string(argv[k - 1]).find('=') == std::string::npos)) {
        std::fprintf(stderr, "drydem run: error: --resume goes on with the configuration saved in %s/config.toml; "
                             "only --run.max_time, --run.checkpoint_interval, --run.progress, --run.threads and --quiet may "
                             "change (got %s)\n",
                     dir.c_str(), o.c_str());
        return kExitConfig;
      }
      args.push_back(o);
    }
    const bool has_cfg = std::filesystem::exists(dir + "/config.toml");
    const bool has_ckpt = std::filesystem::exists(dir + "/checkpoint.bin");
    if (!has_cfg || !has_ckpt) {
      const bool done = std::filesystem::exists(dir + "/summary.json") && std::filesystem::exists(dir + "/run.h5");
      std::fprintf(stderr, "drydem run: error: --resume %s: %s there%s\n", dir.c_str(),
                   std::filesystem::exists(dir) && !std::filesystem::is_directory(dir) ? "not a folder (a file)"
                   : !std::filesystem::is_directory(dir) ? "no such folder"
                   : !has_cfg && !has_ckpt         ? "no config.toml and no checkpoint.bin"
                   : !has_cfg                      ? "no config.toml (the checkpoint.bin needs it)"
                                                   : "no checkpoint.bin",
                   done ? " (the run there has completed: nothing to resume)"
                        : " (a run stopped by a signal, or one with run.checkpoint_interval, leaves both)");
      return kExitConfig;
    }
    std::vector<char*> av;
    for (auto& x : args) av.push_back(x.data());
    Config cfg;
    std::string out_dir, resolved;
    const int code = parse_config_command("drydem run", "simulate the scene of a TOML config", int(av.size()),
                                          av.data(), cfg, out_dir, resolved);
    if (code >= 0) return code;
    return simulate(cfg, resolved, dir, true);
  }
  Config cfg;
  std::string out_dir = "drydem-out", resolved;
  const int code = parse_config_command("drydem run", "simulate the scene of a TOML config", argc, argv, cfg, out_dir,
                                        resolved);
  if (code >= 0) return code;
  return simulate(cfg, resolved, out_dir, false);
}

}  // namespace drydem
