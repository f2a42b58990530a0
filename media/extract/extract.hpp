// Landmark extraction pipeline: decode -> per-frame face landmarks -> resample to a target fps,
// and the dataset hand-off (write [T, 68, 2] float32 .npy; add it to a dataset's manifest.csv).
//
// Frames without a face become NaN rows and are reported; nothing is smoothed, matching the
// raw extractor output the dataset's fixtures were made with.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "media/extract/face_landmarks.hpp"

namespace suhmo::media {

struct ExtractOptions {
  std::string model_path;  // empty: default_model_path()
  double fps = kFps;       // output frame rate (<= 0: keep native frames, no resampling)
  long max_frames = 0;     // > 0: stop after this many native frames
  bool progress = false;   // progress bar on stderr
};

struct ExtractReport {
  std::string input;
  int width = 0, height = 0;
  double native_fps = 0;
  std::size_t native_frames = 0;
  std::vector<long> missing;  // native frame indices without a face
  std::size_t upsampled = 0;  // frames whose face was only found after upsampling
  std::size_t output_frames = 0;
  double output_fps = 0;

  /// Human-readable multi-line summary (printed at the end of `suhmo extract`).
  std::string summary() const;
};

struct Extraction {
  TrackMatrix native;          // native frames x 136, NaN rows where no face
  std::vector<double> times;   // native timestamps (s)
  std::vector<FaceBox> boxes;  // per native frame (zeroed where no face)
  TrackMatrix track;           // resampled to options.fps (== native when fps <= 0)
  ExtractReport report;
};

/// Extracts a video. Throws std::runtime_error naming the file when it cannot be read, is not a
/// video, has no decodable frame, or contains no face in any frame; and naming --model when the
/// model is missing. `landmarker`: an already loaded model to reuse (loading takes ~1 s);
/// null loads opt.model_path.
Extraction extract_video(const std::string& path, const ExtractOptions& opt, FaceLandmarker* landmarker = nullptr);
/// Extracts a still image (PNG/JPEG/...; decoded with FFmpeg like the video frames): a 1-frame track.
Extraction extract_image(const std::string& path, const ExtractOptions& opt, FaceLandmarker* landmarker = nullptr);

/// Writes T x 136 as a [T, 68, 2] float32 .npy (atomic).
void write_track_npy(const std::string& path, const TrackMatrix& track);

struct DatasetEntry {
  std::string identity, split;  // split: train | test (| holdout)
  std::string source_path;      // the input file, recorded in the manifest
  double fps = kFps, native_fps = 0;
  int width = 0, height = 0;
  std::size_t missing_frames = 0;
};

/// Copies the track into DATASET_DIR/<split>/<name>.npy and appends its row to
/// DATASET_DIR/manifest.csv (created if absent). Refuses NaN rows, an existing file of that
/// name, or a manifest already listing it. Returns the path written.
std::string append_to_dataset(const std::string& dataset_dir, const std::string& name, const TrackMatrix& track,
                              const DatasetEntry& entry);

}  // namespace suhmo::media
