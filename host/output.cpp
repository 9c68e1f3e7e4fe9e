#include "drydem_commit.hpp"   // DRYDEM_COMMIT, generated at build time (cmake/commit.cmake)
#include "output.hpp"
#include "checkpoint.hpp"
#include "diagnostics.hpp"
#include <hdf5.h>
#include <sys/statvfs.h>
#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace {
// HDF5 closes files left open at exit; after a failed H5Fclose (a full disk) that crashes in
// HDF5 1.10 (H5F__close_cb). drydem closes what it opens, so HDF5's exit handler is not needed.
// Before any other HDF5 call: a static initialiser of the file that makes every HDF5 call.
[[maybe_unused]] const int g_hdf5_no_atexit = (H5dont_atexit(), 0);
}  // namespace

namespace drydem {
namespace {

void check(herr_t e, const std::string& what) {
  if (e < 0) throw OutputError("HDF5: " + what + " failed");
}

// A variable-length UTF-8 string attribute (h5py reads it as str).
void attr_string(hid_t loc, const char* name, const std::string& v) {
  if (H5Aexists(loc, name) > 0) H5Adelete(loc, name);
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(loc, name, t, space, H5P_DEFAULT, H5P_DEFAULT);
  const char* c = v.c_str();
  const herr_t e = a < 0 ? -1 : H5Awrite(a, t, &c);
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  H5Tclose(t);
  check(e, std::string("write attribute ") + name);
}

void attr_double(hid_t loc, const char* name, double v) {
  if (H5Aexists(loc, name) > 0) H5Adelete(loc, name);
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(loc, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t e = a < 0 ? -1 : H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  check(e, std::string("write attribute ") + name);
}

template <class T>
void attr_array(hid_t loc, const char* name, hid_t type, const T* v, std::size_t n) {
  if (H5Aexists(loc, name) > 0) H5Adelete(loc, name);
  hsize_t dims[1] = {static_cast<hsize_t>(n)};
  hid_t space = H5Screate_simple(1, dims, nullptr);
  hid_t a = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t e = a < 0 ? -1 : H5Awrite(a, type, v);
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  check(e, std::string("write attribute ") + name);
}

// A dataset of rows x cols (cols 0: 1-D) with a `units` attribute, chunked and compressed
// (shuffle + gzip at `level`) when level > 0 and it has rows.
void write_dataset(hid_t loc, const std::string& name, hid_t type, const void* data, std::size_t rows,
                   std::size_t cols, const char* units, int level) {
  const int rank = cols ? 2 : 1;
  hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  hid_t space = H5Screate_simple(rank, dims, nullptr);
  hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  if (level > 0 && rows > 0) {
    // About 256 KiB a chunk: small enough to read one block of particles, large enough to compress.
    const std::size_t row_bytes = H5Tget_size(type) * (cols ? cols : 1);
    hsize_t chunk[2] = {static_cast<hsize_t>(std::max<std::size_t>(1, std::min(rows, (256u << 10) / row_bytes))),
                        static_cast<hsize_t>(cols)};
    H5Pset_chunk(dcpl, rank, chunk);
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, static_cast<unsigned>(level));
    H5Pset_fletcher32(dcpl);   // a checksum per chunk: a damaged file fails to read, never reads wrong
  }
  hid_t ds = H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  H5Pclose(dcpl);
  if (ds < 0) { H5Sclose(space); throw OutputError("HDF5: cannot create dataset " + name); }
  herr_t e = rows ? H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) : 0;
  H5Dclose(ds);
  H5Sclose(space);
  check(e, "write " + name);
  if (units) {
    hid_t d = H5Dopen2(loc, name.c_str(), H5P_DEFAULT);
    try {
      attr_string(d, "units", units);
    } catch (...) {
      H5Dclose(d);
      throw;
    }
    H5Dclose(d);
  }
}

void write_1d(hid_t loc, const std::string& name, const std::vector<double>& v, const char* units, int level) {
  write_dataset(loc, name, H5T_NATIVE_DOUBLE, v.data(), v.size(), 0, units, level);
}

void write_1d_i64(hid_t loc, const std::string& name, const std::vector<std::int64_t>& v, const char* units, int level) {
  write_dataset(loc, name, H5T_NATIVE_INT64, v.data(), v.size(), 0, units, level);
}

// Rows of (a[i], b[i], c[i], ...): the (N, 3) vectors that ParaView reads as one attribute.
void write_rows(hid_t loc, const std::string& name, std::initializer_list<const std::vector<double>*> cols,
                const char* units, int level) {
  const std::size_t n = (*cols.begin())->size(), m = cols.size();
  std::vector<double> rows(n * m);
  std::size_t c = 0;
  for (const auto* v : cols) {
    for (std::size_t i = 0; i < n; ++i) rows[i * m + c] = (*v)[i];
    ++c;
  }
  write_dataset(loc, name, H5T_NATIVE_DOUBLE, rows.data(), n, m, units, level);
}

// Column `col` of the (rows, cols) dataset `vec` in the same group, as a 1-D virtual dataset
// `name`: the components keep their own names (x, vx, ...) for readers of earlier files and
// scripts, without being stored twice.
void write_component(hid_t loc, const std::string& name, const std::string& vec, std::size_t col, std::size_t rows,
                     std::size_t cols, const char* units) {
  if (rows == 0) {
    write_dataset(loc, name, H5T_NATIVE_DOUBLE, nullptr, 0, 0, units, 0);
    return;
  }
  char path[1024] = {0};
  if (H5Iget_name(loc, path, sizeof path) <= 0) throw OutputError("HDF5: cannot name the group of " + name);
  hsize_t vdims[1] = {static_cast<hsize_t>(rows)}, sdims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  hsize_t start[2] = {0, static_cast<hsize_t>(col)}, count[2] = {static_cast<hsize_t>(rows), 1};
  hid_t vspace = H5Screate_simple(1, vdims, nullptr), sspace = H5Screate_simple(2, sdims, nullptr);
  H5Sselect_hyperslab(sspace, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  herr_t e = H5Pset_virtual(dcpl, vspace, ".", (std::string(path) + "/" + vec).c_str(), sspace);
  hid_t ds = e < 0 ? -1 : H5Dcreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, vspace, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  H5Pclose(dcpl);
  H5Sclose(vspace);
  H5Sclose(sspace);
  if (ds < 0) throw OutputError("HDF5: cannot create the virtual dataset " + name);
  try {
    attr_string(ds, "units", units);
  } catch (...) {
    H5Dclose(ds);
    throw;
  }
  H5Dclose(ds);
}

// The vector (rows of the columns) and its components as virtual datasets.
void write_vector(hid_t loc, const std::string& vec, std::initializer_list<const char*> names,
                  std::initializer_list<const std::vector<double>*> cols, const char* units, int level) {
  write_rows(loc, vec, cols, units, level);
  std::size_t c = 0;
  for (const char* n : names) write_component(loc, n, vec, c++, (*cols.begin())->size(), cols.size(), units);
}

}  // namespace

std::size_t frame_bytes(const Snapshot& s) {
  return s.x.size() * (17 * sizeof(double) + 2 * sizeof(std::int64_t)) + s.bx.size() * 17 * sizeof(double) +
         (s.bonds.size() + s.bonds_broken.size()) * sizeof(std::int64_t);
}

void require_space(const std::string& dir, std::size_t bytes, const std::string& what) {
  struct statvfs v {};
  if (::statvfs(dir.c_str(), &v) != 0) return;   // cannot tell: the write itself will say
  const unsigned long long avail = static_cast<unsigned long long>(v.f_bavail) * v.f_frsize;
  if (avail < bytes)
    throw OutputError("the disk of '" + dir + "' is nearly full: " + std::to_string(avail) + " bytes free, " + what +
                      " needs about " + std::to_string(bytes) + "; stopped before writing it");
}

// The unit of a series (docs/output.md), "1" where it has none.
const char* series_unit(const std::string& name) {
  static const std::map<std::string, const char*> units = {
      {"time", "s"},       {"dt", "s"},     {"kinetic_energy", "J"}, {"a_max", "m/s^2"}, {"v_max", "m/s"},
      {"front_z", "m"},    {"height", "m"}, {"bottom", "m"}};
  const auto it = units.find(name);
  if (it != units.end()) return it->second;
  if (name.rfind("theta_bin", 0) == 0) return "deg";
  return "1";
}

void write_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw OutputError("cannot write '" + tmp + "': " + std::strerror(errno));
    out << text;
    out.flush();
    if (!out) throw OutputError("writing '" + tmp + "' failed (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw OutputError("cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
}

RunOutput::RunOutput(const std::string& dir, const std::string& name) : dir_(dir), name_(name) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw OutputError("cannot create output folder '" + dir + "': " + ec.message());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);   // errors are reported by our messages
  const std::string part = dir + "/" + name + ".h5.partial";
  // The oldest format each object allows, up to 1.10's: the virtual datasets (the components of
  // the vectors) need 1.10 (Debian bookworm has 1.10.8), the rest stays in the old superblock,
  // which has no "open for writing" flag: a run killed with SIGKILL leaves a file that its
  // resume can open, check and go on with.
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_libver_bounds(fapl, H5F_LIBVER_EARLIEST, H5F_LIBVER_V110);
  file_ = H5Fcreate(part.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  if (file_ < 0) throw OutputError("cannot create '" + part + "' (is the folder writable?)");
  // A stale complete file from an earlier run in this folder would look like this run's.
  fs::remove(dir + "/" + name + ".h5", ec);
  fs::remove(dir + "/" + name + ".xdmf", ec);
  fs::remove(platelets_xdmf_path(dir + "/" + name + ".xdmf"), ec);
  if (name == "run") fs::remove(dir + "/summary.json", ec);
  hid_t g = H5Gcreate2(file_, "/frames", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
  g = H5Gcreate2(file_, "/series", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
}

void RunOutput::save(Blob& b) const {
  b.put(frame_times_);
  b.put(std::vector<std::uint64_t>(frame_sizes_.begin(), frame_sizes_.end()));
  b.put(static_cast<std::uint64_t>(series_names_.size()));
  for (const auto& n : series_names_) b.put(n);
  b.put(static_cast<std::uint64_t>(series_.size()));
  for (const auto& v : series_) b.put(v);
}

RunOutput::RunOutput(const std::string& dir, BlobReader& r) : dir_(dir), name_("run") {
  r.get(frame_times_);
  std::vector<std::uint64_t> sizes;
  r.get(sizes);
  frame_sizes_.assign(sizes.begin(), sizes.end());
  std::uint64_t n = 0;
  r.get(n);
  series_names_.resize(static_cast<std::size_t>(n));
  for (auto& s : series_names_) r.get(s);
  r.get(n);
  series_.resize(static_cast<std::size_t>(n));
  for (auto& v : series_) r.get(v);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  // The frames the checkpoint counts are read back whole from the interrupted run's file and
  // copied into a new one, which replaces it: whatever a killed run left after its checkpoint
  // (a frame half written, its series) is left behind, and damage before it is found.
  const std::string part = dir + "/run.h5.partial", fresh = part + ".new";
  hid_t src = H5Fopen(part.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (src < 0) {
    if (!fs::exists(part)) throw DamagedOutput("'" + part + "' is missing: the frames so far are gone, so the run cannot be resumed");
    throw DamagedOutput("'" + part + "' is damaged (HDF5 cannot open it): the run cannot be resumed");
  }
  // The copy needs about the file's size again: a short disk is an I/O error (exit 1), not damage.
  std::error_code size_ec;
  const auto part_size = fs::file_size(part, size_ec);
  try {
    require_space(dir, (size_ec ? 0 : static_cast<std::size_t>(part_size)) + (1u << 20),
                  "copying the frames kept from the checkpoint");
  } catch (...) {
    H5Fclose(src);
    throw;
  }
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_libver_bounds(fapl, H5F_LIBVER_EARLIEST, H5F_LIBVER_V110);
  file_ = H5Fcreate(fresh.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  try {
    if (file_ < 0) throw OutputError("cannot create '" + fresh + "' to resume (is the folder writable?)");
    hid_t g = H5Gcreate2(file_, "/frames", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) throw OutputError("HDF5: cannot create /frames in " + fresh);
    H5Gclose(g);
    for (std::size_t k = 0; k < frame_times_.size(); ++k) {
      const std::string fr = "/frames/" + std::to_string(k);
      if (H5Lexists(src, fr.c_str(), H5P_DEFAULT) <= 0)
        throw DamagedOutput("'" + part + "' is damaged: it lacks frame " + std::to_string(k) + " that the checkpoint counts");
      verify_frame(src, fr, frame_sizes_[k]);
      // The bodies of each frame, for the platelets' XDMF: read back from the frame itself.
      std::size_t nb = 0;
      const std::string bx = fr + "/bodies/x";
      if (H5Lexists(src, (fr + "/bodies").c_str(), H5P_DEFAULT) > 0 && H5Lexists(src, bx.c_str(), H5P_DEFAULT) > 0) {
        hid_t d = H5Dopen2(src, bx.c_str(), H5P_DEFAULT);
        hid_t sp = d < 0 ? -1 : H5Dget_space(d);
        hsize_t dims[1] = {0};
        if (sp >= 0 && H5Sget_simple_extent_ndims(sp) == 1) H5Sget_simple_extent_dims(sp, dims, nullptr);
        if (sp >= 0) H5Sclose(sp);
        if (d >= 0) H5Dclose(d);
        nb = static_cast<std::size_t>(dims[0]);
      }
      frame_bodies_.push_back(nb);
      if (H5Ocopy(src, fr.c_str(), file_, fr.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0) {
        // Room was checked before the copy: a disk that is full now is an I/O error (exit 1),
        // anything else is damage the read-back did not see (metadata, attributes).
        struct statvfs v {};
        const bool full = ::statvfs(dir.c_str(), &v) == 0 &&
                          static_cast<unsigned long long>(v.f_bavail) * v.f_frsize < (1u << 20);
        if (full) throw OutputError("HDF5: copying " + fr + " of '" + part + "' to '" + fresh + "' failed: the disk is full");
        throw DamagedOutput("'" + part + "' is damaged: " + fr + " cannot be copied (its metadata do not read back)");
      }
    }
    g = H5Gcreate2(file_, "/series", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) throw OutputError("HDF5: cannot create /series in " + fresh);
    H5Gclose(g);
    flush("the frames kept from the checkpoint");
  } catch (...) {
    H5Fclose(src);
    if (file_ >= 0) H5Fclose(file_);
    file_ = -1;
    std::error_code ec;
    fs::remove(fresh, ec);
    throw;
  }
  H5Fclose(src);
  std::error_code ec;
  fs::rename(fresh, part, ec);   // the open file follows its new name
  if (ec) throw OutputError("cannot rename '" + fresh + "' to '" + part + "': " + ec.message());
}

RunOutput::~RunOutput() {
  if (!finished_) {
    try { finish(false); } catch (...) {}
  }
}

// Reads every dataset of a kept frame back (their chunks carry Fletcher-32 checksums): a
// damaged run.h5.partial is refused on resume rather than completed into a corrupt run.h5.
void RunOutput::verify_frame(long long file, const std::string& g, std::size_t n) {
  const std::string part = dir_ + "/" + name_ + ".h5.partial";
  std::vector<std::string> names;
  hid_t grp = H5Gopen2(file, g.c_str(), H5P_DEFAULT);
  if (grp < 0) throw DamagedOutput(part + " is damaged: " + g + " cannot be opened");
  H5Literate(grp, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr,
             [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
               static_cast<std::vector<std::string>*>(data)->push_back(name);
               return 0;
             },
             &names);
  H5Gclose(grp);
  for (const auto& name : names) {
    const std::string path = g + "/" + name;
    hid_t o = H5Oopen(file, path.c_str(), H5P_DEFAULT);
    if (o < 0) throw DamagedOutput(part + " is damaged: " + path + " cannot be read");
    const H5I_type_t type = H5Iget_type(o);
    H5Oclose(o);
    if (type == H5I_GROUP) {
      if (name == "bodies") verify_frame(file, path, 0);
      continue;
    }
    hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
    hid_t sp = d < 0 ? -1 : H5Dget_space(d);
    const hssize_t count = sp < 0 ? -1 : H5Sget_simple_extent_npoints(sp);
    bool ok = d >= 0 && sp >= 0 && count >= 0 && (n == 0 || g.find("/bodies") != std::string::npos ||
                                                  static_cast<std::size_t>(count) % n == 0);
    if (ok && count > 0) {
      std::vector<double> buf(static_cast<std::size_t>(count));
      ok = H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) >= 0;
    }
    if (sp >= 0) H5Sclose(sp);
    if (d >= 0) H5Dclose(d);
    if (!ok) throw DamagedOutput(part + " is damaged: " + path + " cannot be read back (checksum or size)");
  }
}

void RunOutput::flush(const std::string& what) {
  if (H5Fflush(file_, H5F_SCOPE_GLOBAL) < 0)
    throw OutputError("HDF5: writing " + what + " to " + dir_ + "/" + name_ + ".h5.partial failed (disk full?)");
}

void RunOutput::frame(const Snapshot& s) {
  // Stop cleanly before a full disk: a frame that HDF5 cannot finish can leave the file
  // unreadable, and with it the frames so far.
  std::size_t series_bytes = 0;   // the checkpoint carries the series too
  for (const auto& v : series_) series_bytes += v.size() * sizeof(double);
  require_space(dir_, 2 * frame_bytes(s) + reserve_ + series_bytes + (1u << 20),
                "frame " + std::to_string(frame_times_.size()) + (reserve_ ? " (with room kept for a checkpoint)" : ""));
  const std::string name = "/frames/" + std::to_string(frame_times_.size());
  hid_t g = H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw OutputError("HDF5: cannot create group " + name);
  try {
    attr_double(g, "time", s.time);
    write_fields(g, s);
  } catch (...) {
    H5Gclose(g);
    throw;
  }
  H5Gclose(g);
  flush("frame " + std::to_string(frame_times_.size()));
  frame_times_.push_back(s.time);
  frame_sizes_.push_back(s.x.size());
  frame_bodies_.push_back(s.bx.size());
}

void RunOutput::failure_state(const Snapshot& s, long long step, std::int64_t particle) {
  hid_t g = H5Gcreate2(file_, "/failure", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw OutputError("HDF5: cannot create group /failure");
  try {
    attr_double(g, "time", s.time);
    attr_double(g, "step", double(step));
    attr_double(g, "particle", double(particle));
    write_fields(g, s);
  } catch (...) {
    H5Gclose(g);
    throw;
  }
  H5Gclose(g);
  flush("/failure");
}

void RunOutput::set_meta(const Config& cfg, const std::string& config_text) {
  level_ = cfg.output.compression;
  bonds_ = features(cfg).binder;
  attr_string(file_, "drydem_version", DRYDEM_VERSION);
  attr_string(file_, "commit", DRYDEM_COMMIT);
  attr_string(file_, "backend", DRYDEM_BACKEND_NAME);
  attr_string(file_, "precision", sizeof(Real) == 8 ? "double" : "float");
  attr_string(file_, "config", config_text);
  attr_string(file_, "units", "SI: m, s, kg, N, rad/s; each dataset's own `units` attribute says which");
  // A tiled file scene's box is tile_x by tile_y of box.lx, box.ly.
  const double lo[3] = {0, 0, 0}, hi[3] = {cfg.box.lx * cfg.scene.tile_x, cfg.box.ly * cfg.scene.tile_y, 0};
  const std::int64_t periodic[3] = {cfg.box.periodic, cfg.box.periodic, 0};
  attr_array(file_, "box_lo", H5T_NATIVE_DOUBLE, lo, 3);
  attr_array(file_, "box_hi", H5T_NATIVE_DOUBLE, hi, 3);
  attr_array(file_, "periodic", H5T_NATIVE_INT64, periodic, 3);
  attr_double(file_, "compression", double(level_));
  flush("the root attributes");
}

void RunOutput::write_fields(long long group, const Snapshot& s) {
  const hid_t g = group;
  const int L = level_;
  // The vectors as (N, 3) datasets, which ParaView's XDMF readers take as one attribute each,
  // and their components (x, y, z, vx, ...) as views of them, as earlier files had them.
  write_vector(g, "position", {"x", "y", "z"}, {&s.x, &s.y, &s.z}, "m", L);
  write_vector(g, "velocity", {"vx", "vy", "vz"}, {&s.vx, &s.vy, &s.vz}, "m/s", L);
  write_vector(g, "angular_velocity", {"wx", "wy", "wz"}, {&s.wx, &s.wy, &s.wz}, "rad/s", L);
  write_vector(g, "force", {"fx", "fy", "fz"}, {&s.fx, &s.fy, &s.fz}, "N", L);
  write_1d(g, "radius", s.radius, "m", L);
  write_1d_i64(g, "id", s.id, "1", L);
  std::vector<std::int64_t> body(s.body.begin(), s.body.end());
  write_1d_i64(g, "body", body, "1", L);
  if (!s.bonds.empty()) {
    write_1d_i64(g, "bonds", s.bonds, "1", L);
    write_1d_i64(g, "bonds_broken", s.bonds_broken, "1", L);
  }
  const std::size_t n = s.x.size(), nb = s.bx.size();
  std::vector<double> px(nb), py(nb), pz(nb);
  for (std::size_t k = 0; k < nb; ++k) {
    const Eigen::Vector3d p = orientation_vector(s.bqw[k], s.bqx[k], s.bqy[k], s.bqz[k]);
    px[k] = p.x(); py[k] = p.y(); pz[k] = p.z();
  }
  // The orientation vector of each constituent's body; zero for a free sphere.
  std::vector<double> cpx(n, 0.0), cpy(n, 0.0), cpz(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const int b = s.body[i];
    if (b >= 0 && static_cast<std::size_t>(b) < nb) { cpx[i] = px[b]; cpy[i] = py[b]; cpz[i] = pz[b]; }
  }
  write_rows(g, "p", {&cpx, &cpy, &cpz}, "1", L);
  if (nb) {
    // Rigid bodies: pose, velocities and the orientation vector p = R(q) e_x.
    hid_t b = H5Gcreate2(g, "bodies", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (b < 0) throw OutputError("HDF5: cannot create group bodies");
    try {
      write_vector(b, "position", {"x", "y", "z"}, {&s.bx, &s.by, &s.bz}, "m", L);
      write_vector(b, "quaternion", {"qw", "qx", "qy", "qz"}, {&s.bqw, &s.bqx, &s.bqy, &s.bqz}, "1", L);
      write_vector(b, "velocity", {"vx", "vy", "vz"}, {&s.bvx, &s.bvy, &s.bvz}, "m/s", L);
      write_vector(b, "angular_velocity", {"wx", "wy", "wz"}, {&s.bwx, &s.bwy, &s.bwz}, "rad/s", L);
      write_vector(b, "p", {"px", "py", "pz"}, {&px, &py, &pz}, "1", L);
      std::vector<std::int64_t> index(nb);
      for (std::size_t k = 0; k < nb; ++k) index[k] = static_cast<std::int64_t>(k);
      write_1d_i64(b, "index", index, "1", L);
    } catch (...) {
      H5Gclose(b);
      throw;
    }
    H5Gclose(b);
  }
}

void RunOutput::sample(const std::vector<std::pair<std::string, double>>& values) {
  if (series_names_.empty()) {
    for (const auto& v : values) series_names_.push_back(v.first);
    series_.resize(values.size());
  }
  for (std::size_t k = 0; k < values.size() && k < series_.size(); ++k) series_[k].push_back(values[k].second);
}

void RunOutput::finish(bool success) {
  if (finished_) return;
  finished_ = true;
  hid_t g = H5Gopen2(file_, "/series", H5P_DEFAULT);
  try {
    if (g < 0) throw OutputError("HDF5: cannot open /series");
    for (std::size_t k = 0; k < series_.size(); ++k)
      write_1d(g, series_names_[k], series_[k], series_unit(series_names_[k]), level_);
    H5Gclose(g);
    g = -1;
    attr_double(file_, "complete", success ? 1.0 : 0.0);
  } catch (...) {
    if (g >= 0) H5Gclose(g);
    H5Fclose(file_);   // what could be written is; the file is closed either way
    file_ = -1;
    throw;
  }
  if (H5Fclose(file_) < 0) throw OutputError("HDF5: closing " + name_ + ".h5 failed (disk full?)");
  file_ = -1;
  if (success) {
    write_xdmf(dir_ + "/" + name_ + ".xdmf", name_ + ".h5", frame_times_, frame_sizes_, frame_bodies_, bonds_);
    std::error_code ec;
    fs::rename(dir_ + "/" + name_ + ".h5.partial", dir_ + "/" + name_ + ".h5", ec);
    if (ec) throw OutputError("cannot rename " + name_ + ".h5.partial: " + ec.message());
  }
}

namespace {

// One temporal collection of Polyvertex grids, one per frame. Geometry and vectors are (N, 3)
// datasets (GeometryType XYZ): Xdmf2 and Xdmf3 readers both take them, which X_Y_Z of three
// 1-D arrays is not (Xdmf3 gives no points).
struct XdmfAttr {
  const char* name;
  const char* kind;   // Scalar, Vector, Matrix
  std::size_t cols;   // 0: 1-D
  const char* type;   // Float, Int
};

std::string xdmf_collection(const std::string& h5, const char* grid, const char* sub,
                            const std::vector<double>& times, const std::vector<std::size_t>& sizes,
                            const std::vector<XdmfAttr>& attrs) {
  std::ostringstream x;
  x.precision(17);
  auto item = [&](const std::string& at, std::size_t n, std::size_t cols, const char* type) {
    std::ostringstream s;
    s << "<DataItem Dimensions=\"" << n;
    if (cols) s << " " << cols;
    s << "\" NumberType=\"" << type << "\" Precision=\"8\" Format=\"HDF\">" << h5 << ":" << at << "</DataItem>";
    return s.str();
  };
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"3.0\">\n <Domain>\n"
    << "  <Grid Name=\"" << grid << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < times.size(); ++k) {
    const std::size_t n = sizes[k];
    const std::string base = "/frames/" + std::to_string(k) + "/" + sub;
    x << "   <Grid Name=\"" << grid << "_" << k << "\" GridType=\"Uniform\">\n"
      << "    <Time Value=\"" << times[k] << "\"/>\n"
      << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
      << "    <Geometry GeometryType=\"XYZ\">\n     " << item(base + "position", n, 3, "Float")
      << "\n    </Geometry>\n";
    for (const auto& a : attrs)
      x << "    <Attribute Name=\"" << a.name << "\" AttributeType=\"" << a.kind << "\" Center=\"Node\">\n     "
        << item(base + a.name, n, a.cols, a.type) << "\n    </Attribute>\n";
    x << "   </Grid>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  return x.str();
}

}  // namespace

std::string platelets_xdmf_path(const std::string& xdmf_path) {
  const std::string ext = ".xdmf";
  const std::string stem = xdmf_path.size() > ext.size() && xdmf_path.compare(xdmf_path.size() - ext.size(), ext.size(), ext) == 0
                               ? xdmf_path.substr(0, xdmf_path.size() - ext.size())
                               : xdmf_path;
  return stem + "_platelets.xdmf";
}

void write_xdmf(const std::string& path, const std::string& h5, const std::vector<double>& times,
                const std::vector<std::size_t>& sizes, const std::vector<std::size_t>& bodies, bool bonds) {
  // Every DEM particle, platelet constituents included, in NAME.xdmf; the rigid bodies, one
  // point each, in NAME_platelets.xdmf when there are any. Two files rather than two blocks
  // of one: a Glyph scaled by radius then applies to the particles alone.
  std::vector<XdmfAttr> attrs = {{"radius", "Scalar", 0, "Float"},
                                      {"id", "Scalar", 0, "Int"},
                                      {"body", "Scalar", 0, "Int"},
                                      {"velocity", "Vector", 3, "Float"},
                                      {"angular_velocity", "Vector", 3, "Float"},
                                      {"force", "Vector", 3, "Float"},
                                      {"p", "Vector", 3, "Float"}};
  if (bonds) {
    attrs.push_back({"bonds", "Scalar", 0, "Int"});
    attrs.push_back({"bonds_broken", "Scalar", 0, "Int"});
  }
  write_atomic(path, xdmf_collection(h5, "particles", "", times, sizes, attrs));
  if (std::any_of(bodies.begin(), bodies.end(), [](std::size_t b) { return b > 0; }))
    write_atomic(platelets_xdmf_path(path), xdmf_collection(h5, "platelets", "bodies/", times, bodies,
                                                            {{"index", "Scalar", 0, "Int"},
                                                             {"quaternion", "Matrix", 4, "Float"},
                                                             {"p", "Vector", 3, "Float"},
                                                             {"velocity", "Vector", 3, "Float"},
                                                             {"angular_velocity", "Vector", 3, "Float"}}));
}

}  // namespace drydem
