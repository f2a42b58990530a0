// Extraction pipeline and dataset hand-off (see extract.hpp).
#include "media/extract/extract.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "data/manifest.hpp"
#include "data/npy.hpp"
#include "media/resample.hpp"

namespace suhmo::media {

namespace fs = std::filesystem;

namespace {
// A one-line progress bar redrawn in place with '\r'; only drawn every ~100 ms.
class ProgressBar {
 public:
  ProgressBar(bool enabled, long total) : enabled_(enabled), total_(total) {}
  ~ProgressBar() { finish(); }
  void update(long done, std::size_t missing) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(100) && done != total_) return;
    last_ = now;
    const int width = 30;
    const int filled = total_ > 0 ? static_cast<int>(std::min<long>(width, width * done / total_)) : 0;
    std::fprintf(stderr, "\r[%s%s] %ld/%s frames, %zu without face", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total_ > 0 ? std::to_string(total_).c_str() : "?",
                 missing);
    drawn_ = true;
  }
  void finish() {
    if (drawn_) std::fputc('\n', stderr);
    drawn_ = false;
  }

 private:
  bool enabled_;
  long total_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_{};
};

void store_frame(Extraction& ex, long row, const std::optional<FaceLandmarks>& face) {
  if (face) {
    for (int j = 0; j < kFrameDim; ++j) ex.native(row, j) = face->points[j];
    ex.boxes.push_back(face->box);
    if (face->box.upsample_level > 0) ++ex.report.upsampled;
  } else {
    ex.native.row(row).setConstant(std::numeric_limits<double>::quiet_NaN());
    ex.boxes.push_back({});
    ex.report.missing.push_back(row);
  }
}

// Shared by video and image: decode all (or max_frames) frames and landmark each.
// Some containers repeat or lack timestamps; resampling needs strictly increasing ones, so a
// non-increasing stamp is replaced by the previous one plus a nominal frame period.
double monotonic_time(const std::vector<double>& previous, double t, double fps) {
  if (previous.empty() || t > previous.back()) return t;
  return previous.back() + (fps > 0 ? 1.0 / fps : 1.0 / kFps);
}

// `shared` may be null: then the model of `opt` is loaded (after opening the input, so a bad
// input is reported before the slow ~100 MB model load).
Extraction run(const std::string& path, const ExtractOptions& opt, long frame_limit, FaceLandmarker* shared) {
  if (std::isnan(opt.fps)) throw std::invalid_argument("extract: fps is NaN");
  VideoDecoder decoder(path);
  std::optional<FaceLandmarker> own;
  if (shared == nullptr) own.emplace(opt.model_path.empty() ? default_model_path() : opt.model_path);
  FaceLandmarker& landmarker = shared != nullptr ? *shared : *own;

  Extraction ex;
  ex.report.input = path;
  ex.report.width = decoder.width();
  ex.report.height = decoder.height();
  ex.report.native_fps = decoder.fps();
  long total = decoder.estimated_frames();
  if (frame_limit > 0 && (total == 0 || total > frame_limit)) total = frame_limit;
  ProgressBar bar(opt.progress, total);

  GrayFrame frame;
  ex.native.resize(std::max<long>(total, 16), kFrameDim);
  long n = 0;
  while ((frame_limit <= 0 || n < frame_limit) && decoder.next(frame)) {
    if (n >= ex.native.rows()) ex.native.conservativeResize(2 * ex.native.rows(), Eigen::NoChange);
    store_frame(ex, n, landmarker.detect(frame));
    ex.times.push_back(monotonic_time(ex.times, frame.time, decoder.fps()));
    ++n;
    bar.update(n, ex.report.missing.size());
  }
  bar.finish();
  ex.native.conservativeResize(n, Eigen::NoChange);
  ex.report.native_frames = static_cast<std::size_t>(n);
  if (n == 0) throw std::runtime_error("cannot decode " + path + ": it contains no decodable frame");
  if (ex.report.missing.size() == static_cast<std::size_t>(n))
    throw std::runtime_error("no face found in " + path + (n == 1 ? "" : " (in any of its " + std::to_string(n) + " frames)"));
  return ex;
}

void resample(Extraction& ex, double fps) {
  if (fps > 0 && ex.native.rows() > 1) {
    ex.track = resample_to_fps(ex.native, ex.times, fps);
    ex.report.output_fps = fps;
  } else {
    ex.track = ex.native;
    ex.report.output_fps = ex.report.native_fps;
  }
  ex.report.output_frames = static_cast<std::size_t>(ex.track.rows());
}
}  // namespace

std::string ExtractReport::summary() const {
  std::ostringstream s;
  s << input << ": " << width << "x" << height << ", " << native_frames << " frames";
  if (native_fps > 0) s << " at " << native_fps << " fps";
  s << " -> " << output_frames << " frames";
  if (output_fps > 0) s << " at " << output_fps << " fps";
  s << "\n  frames without a face: " << missing.size();
  if (!missing.empty()) {
    s << " (native frame";
    for (std::size_t i = 0; i < missing.size() && i < 20; ++i) s << (i == 0 ? " " : ", ") << missing[i];
    if (missing.size() > 20) s << ", ...";
    s << "; NaN rows in the output)";
  }
  s << "\n  frames needing upsampling to find the face: " << upsampled << "\n";
  return s.str();
}

Extraction extract_video(const std::string& path, const ExtractOptions& opt, FaceLandmarker* landmarker) {
  Extraction ex = run(path, opt, opt.max_frames, landmarker);
  resample(ex, opt.fps);
  return ex;
}

Extraction extract_image(const std::string& path, const ExtractOptions& opt, FaceLandmarker* landmarker) {
  Extraction ex = run(path, opt, 1, landmarker);
  resample(ex, 0);
  return ex;
}

void write_track_npy(const std::string& path, const TrackMatrix& track) {
  if (track.cols() != kFrameDim) throw std::invalid_argument("write_track_npy: track must be T x 136");
  std::vector<float> values(track.data(), track.data() + track.size());  // row-major: already [T, 68, 2] order
  data::write_npy(path, {static_cast<std::size_t>(track.rows()), kNumLandmarks, 2}, values.data());
}

std::string append_to_dataset(const std::string& dataset_dir, const std::string& name, const TrackMatrix& track,
                              const DatasetEntry& entry) {
  if (entry.identity.empty()) throw std::invalid_argument("append_to_dataset: an identity is needed");
  if (entry.split.empty() || entry.split.find_first_of("/\\,") != std::string::npos)
    throw std::invalid_argument("append_to_dataset: bad split '" + entry.split + "'");
  for (Eigen::Index r = 0; r < track.rows(); ++r)
    if (!row_finite(track, r))
      throw std::runtime_error("cannot add to the dataset: frame " + std::to_string(r) +
                               " has no face (NaN); datasets hold no NaN rows");
  std::error_code ec;
  if (!fs::is_directory(dataset_dir, ec)) throw std::runtime_error("dataset folder " + dataset_dir + " does not exist");
  const std::string relative = entry.split + "/" + name + ".npy";
  const fs::path target = fs::path(dataset_dir) / relative;
  const fs::path manifest_path = fs::path(dataset_dir) / "manifest.csv";
  if (fs::exists(target, ec)) throw std::runtime_error("cannot add to the dataset: " + target.string() + " already exists");
  std::vector<data::ManifestRow> rows;
  if (fs::exists(manifest_path, ec)) rows = data::read_manifest(manifest_path.string(), false).rows;
  for (const auto& r : rows)
    if (r.file == relative) throw std::runtime_error("cannot add to the dataset: " + manifest_path.string() + " already lists " + relative);

  data::ManifestRow row;
  row.file = relative;
  row.identity = entry.identity;
  row.split = entry.split;
  row.fps = entry.fps;
  row.width = entry.width;
  row.height = entry.height;
  row.extra = {{"frames", std::to_string(track.rows())},
               {"native_fps", std::to_string(entry.native_fps)},
               {"missing_frames", std::to_string(entry.missing_frames)},
               {"source_path", entry.source_path}};
  fs::create_directories(target.parent_path());
  write_track_npy(target.string(), track);  // the file first: a manifest never lists a missing file
  rows.push_back(row);
  data::write_manifest(manifest_path.string(), rows);
  return target.string();
}

}  // namespace suhmo::media
