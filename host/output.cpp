#include "output.hpp"
#include "checkpoint.hpp"
#include "diagnostics.hpp"
#include <hdf5.h>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace drydem {
namespace {

void check(herr_t e, const std::string& what) {
  if (e < 0) throw OutputError("HDF5: " + what + " failed");
}

void write_1d(hid_t loc, const std::string& name, const double* data, std::size_t n) {
  hsize_t dims[1] = {static_cast<hsize_t>(n)};
  hid_t space = H5Screate_simple(1, dims, nullptr);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) { H5Sclose(space); throw OutputError("HDF5: cannot create dataset " + name); }
  if (n) check(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write " + name);
  H5Dclose(ds);
  H5Sclose(space);
}

void write_1d_i64(hid_t loc, const std::string& name, const std::vector<std::int64_t>& v) {
  hsize_t dims[1] = {static_cast<hsize_t>(v.size())};
  hid_t space = H5Screate_simple(1, dims, nullptr);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) { H5Sclose(space); throw OutputError("HDF5: cannot create dataset " + name); }
  if (!v.empty()) check(H5Dwrite(ds, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "write " + name);
  H5Dclose(ds);
  H5Sclose(space);
}

void attr_double(hid_t loc, const char* name, double v) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(loc, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
  H5Sclose(space);
}

}  // namespace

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
  file_ = H5Fcreate(part.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file_ < 0) throw OutputError("cannot create '" + part + "' (is the folder writable?)");
  // A stale complete file from an earlier run in this folder would look like this run's.
  fs::remove(dir + "/" + name + ".h5", ec);
  fs::remove(dir + "/" + name + ".xdmf", ec);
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
  const std::string part = dir + "/run.h5.partial";
  file_ = H5Fopen(part.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file_ < 0) throw OutputError("cannot reopen '" + part + "' to resume (missing, or the folder is not writable)");
  // Frames written after the checkpoint are written again by the resumed run.
  for (std::size_t k = frame_times_.size();; ++k) {
    const std::string g = "/frames/" + std::to_string(k);
    if (H5Lexists(file_, g.c_str(), H5P_DEFAULT) <= 0) break;
    check(H5Ldelete(file_, g.c_str(), H5P_DEFAULT), "drop " + g);
  }
  for (std::size_t k = 0; k < frame_times_.size(); ++k)
    if (H5Lexists(file_, ("/frames/" + std::to_string(k)).c_str(), H5P_DEFAULT) <= 0)
      throw OutputError("'" + part + "' lacks frame " + std::to_string(k) + " that the checkpoint counts");
  if (H5Lexists(file_, "/failure", H5P_DEFAULT) > 0) H5Ldelete(file_, "/failure", H5P_DEFAULT);
  // The interrupted run wrote its series so far and complete = 0: both are written anew.
  if (H5Lexists(file_, "/series", H5P_DEFAULT) > 0) check(H5Ldelete(file_, "/series", H5P_DEFAULT), "drop /series");
  hid_t g = H5Gcreate2(file_, "/series", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw OutputError("HDF5: cannot create /series");
  H5Gclose(g);
  if (H5Aexists(file_, "complete") > 0) H5Adelete(file_, "complete");
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
}

RunOutput::~RunOutput() {
  if (!finished_) {
    try { finish(false); } catch (...) {}
  }
}

void RunOutput::frame(const Snapshot& s) {
  const std::string name = "/frames/" + std::to_string(frame_times_.size());
  hid_t g = H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw OutputError("HDF5: cannot create group " + name);
  attr_double(g, "time", s.time);
  write_fields(g, s);
  H5Gclose(g);
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
  frame_times_.push_back(s.time);
  frame_sizes_.push_back(s.x.size());
}

void RunOutput::failure_state(const Snapshot& s, long long step, std::int64_t particle) {
  hid_t g = H5Gcreate2(file_, "/failure", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw OutputError("HDF5: cannot create group /failure");
  attr_double(g, "time", s.time);
  attr_double(g, "step", double(step));
  attr_double(g, "particle", double(particle));
  write_fields(g, s);
  H5Gclose(g);
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
}

void RunOutput::write_fields(long long group, const Snapshot& s) {
  const hid_t g = group;
  const std::pair<const char*, const std::vector<double>*> fields[] = {
      {"x", &s.x}, {"y", &s.y}, {"z", &s.z}, {"vx", &s.vx}, {"vy", &s.vy}, {"vz", &s.vz},
      {"wx", &s.wx}, {"wy", &s.wy}, {"wz", &s.wz}, {"fx", &s.fx}, {"fy", &s.fy}, {"fz", &s.fz},
      {"radius", &s.radius}};
  for (const auto& f : fields) write_1d(g, f.first, f.second->data(), f.second->size());
  write_1d_i64(g, "id", s.id);
  std::vector<std::int64_t> body(s.body.begin(), s.body.end());
  write_1d_i64(g, "body", body);
  if (!s.bx.empty()) {
    // Rigid bodies: pose, velocities and the orientation vector p = R(q) e_x.
    hid_t b = H5Gcreate2(g, "bodies", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const std::size_t nb = s.bx.size();
    std::vector<double> px(nb), py(nb), pz(nb);
    for (std::size_t k = 0; k < nb; ++k) {
      const Eigen::Vector3d p = orientation_vector(s.bqw[k], s.bqx[k], s.bqy[k], s.bqz[k]);
      px[k] = p.x(); py[k] = p.y(); pz[k] = p.z();
    }
    const std::pair<const char*, const std::vector<double>*> bf[] = {
        {"x", &s.bx},   {"y", &s.by},   {"z", &s.bz},   {"qw", &s.bqw}, {"qx", &s.bqx}, {"qy", &s.bqy},
        {"qz", &s.bqz}, {"vx", &s.bvx}, {"vy", &s.bvy}, {"vz", &s.bvz}, {"wx", &s.bwx}, {"wy", &s.bwy},
        {"wz", &s.bwz}, {"px", &px},    {"py", &py},    {"pz", &pz}};
    for (const auto& f : bf) write_1d(b, f.first, f.second->data(), f.second->size());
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
  for (std::size_t k = 0; k < series_.size(); ++k) write_1d(g, series_names_[k], series_[k].data(), series_[k].size());
  H5Gclose(g);
  attr_double(file_, "complete", success ? 1.0 : 0.0);
  if (H5Fclose(file_) < 0) throw OutputError("HDF5: closing " + name_ + ".h5 failed (disk full?)");
  file_ = -1;
  if (success) {
    write_xdmf(dir_ + "/" + name_ + ".xdmf", name_ + ".h5", frame_times_, frame_sizes_);
    std::error_code ec;
    fs::rename(dir_ + "/" + name_ + ".h5.partial", dir_ + "/" + name_ + ".h5", ec);
    if (ec) throw OutputError("cannot rename " + name_ + ".h5.partial: " + ec.message());
  }
}

void write_xdmf(const std::string& path, const std::string& h5, const std::vector<double>& times,
                const std::vector<std::size_t>& sizes) {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"3.0\">\n <Domain>\n"
    << "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  auto item = [&](std::size_t k, std::size_t n, const char* f, const char* type, int prec) {
    std::ostringstream s;
    s << "<DataItem Dimensions=\"" << n << "\" NumberType=\"" << type << "\" Precision=\"" << prec
      << "\" Format=\"HDF\">" << h5 << ":/frames/" << k << "/" << f << "</DataItem>";
    return s.str();
  };
  for (std::size_t k = 0; k < times.size(); ++k) {
    const std::size_t n = sizes[k];
    x << "   <Grid Name=\"frame_" << k << "\" GridType=\"Uniform\">\n"
      << "    <Time Value=\"" << times[k] << "\"/>\n"
      << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
      << "    <Geometry GeometryType=\"X_Y_Z\">\n     " << item(k, n, "x", "Float", 8) << "\n     "
      << item(k, n, "y", "Float", 8) << "\n     " << item(k, n, "z", "Float", 8) << "\n    </Geometry>\n";
    for (const char* f : {"radius", "vx", "vy", "vz", "wx", "wy", "wz"})
      x << "    <Attribute Name=\"" << f << "\" AttributeType=\"Scalar\" Center=\"Node\">\n     "
        << item(k, n, f, "Float", 8) << "\n    </Attribute>\n";
    for (const char* f : {"id", "body"})
      x << "    <Attribute Name=\"" << f << "\" AttributeType=\"Scalar\" Center=\"Node\">\n     "
        << item(k, n, f, "Int", 8) << "\n    </Attribute>\n";
    x << "   </Grid>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_atomic(path, x.str());
}

}  // namespace drydem
