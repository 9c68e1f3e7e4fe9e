// drydem host: the output contract of docs/output.md: run.h5 (series and frames), run.xdmf
// for ParaView, summary.json. Files appear under their final names only when complete.
#pragma once
#include <map>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include "engine.hpp"

namespace drydem {

// A folder that cannot be created or written: exit code 1 with this message.
struct OutputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class RunOutput {
 public:
  // Creates dir if needed and opens dir/<name>.h5.partial (name: run, or scene for build-scene).
  explicit RunOutput(const std::string& dir, const std::string& name = "run");
  // Reopens dir/run.h5.partial of an interrupted run at the state a checkpoint saved: frames
  // written after it are dropped, the series so far restored.
  RunOutput(const std::string& dir, class BlobReader& r);
  void save(class Blob& b) const;
  ~RunOutput();
  RunOutput(const RunOutput&) = delete;
  RunOutput& operator=(const RunOutput&) = delete;

  void frame(const Snapshot& s);
  // The state at which a run failed, as /failure with the same fields as a frame.
  void failure_state(const Snapshot& s, long long step, std::int64_t particle);
  // One sample of every series; names must be the same at each call.
  void sample(const std::vector<std::pair<std::string, double>>& values);
  // Writes the series and the XDMF; on success renames run.h5.partial to run.h5.
  void finish(bool success);
  std::size_t frames() const { return frame_times_.size(); }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_, name_;
  long long file_ = -1;   // hid_t
  std::vector<double> frame_times_;
  std::vector<std::size_t> frame_sizes_;
  std::vector<std::string> series_names_;
  std::vector<std::vector<double>> series_;
  bool finished_ = false;
  void write_fields(long long group, const Snapshot& s);
};

// Writes text to dir/name through a temporary file and a rename.
void write_atomic(const std::string& path, const std::string& text);
void write_xdmf(const std::string& path, const std::string& h5name,
                const std::vector<double>& times, const std::vector<std::size_t>& sizes);

}  // namespace drydem
