// Dataset loading: file selection (manifest or folder listing), shape checks, NaN repair.
#include "data/dataset.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "data/manifest.hpp"

namespace suhmo::data {

namespace fs = std::filesystem;

namespace {

bool frame_is_nan(const TrackMatrix& m, Eigen::Index t) { return m.row(t).array().isNaN().any(); }

void check_no_inf(const TrackMatrix& m, const std::string& name) {
  for (Eigen::Index t = 0; t < m.rows(); ++t)
    if (m.row(t).array().isInf().any())
      throw std::runtime_error("track '" + name + "': infinite coordinate in frame " + std::to_string(t));
}

// Replaces frames (first, last) exclusive by the straight line between frames first and last.
void interpolate_gap(TrackMatrix& m, Eigen::Index first, Eigen::Index last) {
  for (Eigen::Index t = first + 1; t < last; ++t) {
    const double w = static_cast<double>(t - first) / static_cast<double>(last - first);
    m.row(t) = (1 - w) * m.row(first) + w * m.row(last);
  }
}

bool is_all_split(const std::string& split) { return split.empty() || split == "all"; }

// `expected_frames` < 0: unknown. Otherwise the manifest's `frames` value, which must agree with
// the file: a mismatch means the manifest and the data come from different preparation runs.
std::vector<Track> load_file(const std::string& path, const Track& metadata, const NanPolicy& policy,
                             long long expected_frames = -1) {
  const TrackMatrix raw = to_track_matrix(read_npy(path), path);
  if (expected_frames >= 0 && expected_frames != raw.rows())
    throw std::runtime_error("track '" + path + "': has " + std::to_string(raw.rows()) +
                             " frames but the manifest says " + std::to_string(expected_frames));
  std::vector<Track> tracks;
  for (TrackPiece& p : repair_nan_gaps(raw, policy, path)) {
    Track t = metadata;
    t.frames = std::move(p.frames);
    t.start_frame = p.start_frame;
    t.piece = static_cast<int>(tracks.size());
    tracks.push_back(std::move(t));
  }
  return tracks;
}

long long declared_frames(const ManifestRow& row, const std::string& manifest) {
  const std::string& text = row.get("frames");
  if (text.empty()) return -1;
  long long v = -1;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || v < 0)
    throw std::runtime_error("manifest '" + manifest + "' line " + std::to_string(row.line) + ": column 'frames': '" +
                             text + "' is not a frame count");
  return v;
}

std::vector<Track> load_from_manifest(const std::string& dir, const std::string& split, const NanPolicy& policy) {
  const Manifest manifest = read_manifest((fs::path(dir) / "manifest.csv").string());
  std::vector<Track> tracks;
  std::set<std::string> splits;
  for (const ManifestRow& row : manifest.rows) {
    splits.insert(row.split);
    if (!is_all_split(split) && row.split != split) continue;
    // Every model step is one frame at kFps: a track at another rate would train (and be
    // scored) as if it were at kFps, its motion sped up or slowed down without a sign.
    if (std::abs(row.fps - kFps) > 1e-9) {
      char fps[32];
      std::snprintf(fps, sizeof fps, "%g", row.fps);
      throw std::runtime_error("manifest '" + manifest.path + "' line " + std::to_string(row.line) + ": '" + row.file + "' is at " +
                               fps + " fps; suhmo works at 25 fps only (resample the track to 25 fps first)");
    }
    Track meta;
    meta.file = row.file;
    meta.identity = row.identity;
    meta.split = row.split;
    meta.fps = row.fps;
    meta.width = row.width;
    meta.height = row.height;
    const std::string path = (fs::path(dir) / row.file).string();
    std::vector<Track> pieces = load_file(path, meta, policy, declared_frames(row, manifest.path));
    std::move(pieces.begin(), pieces.end(), std::back_inserter(tracks));
  }
  if (manifest.rows.empty()) throw std::runtime_error("manifest '" + manifest.path + "' lists no files");
  if (tracks.empty()) {
    std::string list;
    for (const std::string& s : splits) list += (list.empty() ? "'" : ", '") + s + "'";
    throw std::runtime_error("manifest '" + manifest.path + "' has no row with split '" + split +
                             "' (splits present: " + list + ")");
  }
  return tracks;
}

std::vector<Track> load_from_listing(const std::string& dir, const std::string& split, const NanPolicy& policy) {
  if (!is_all_split(split))
    throw std::runtime_error("dataset folder '" + dir + "' has no manifest.csv, so it has no splits; cannot select split '" +
                             split + "'");
  std::vector<std::string> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".npy") files.push_back(e.path().filename().string());
  if (files.empty()) throw std::runtime_error("dataset folder '" + dir + "' holds no .npy files and no manifest.csv");
  std::sort(files.begin(), files.end());
  std::vector<Track> tracks;
  for (const std::string& f : files) {
    Track meta;
    meta.file = f;
    std::vector<Track> pieces = load_file((fs::path(dir) / f).string(), meta, policy);
    std::move(pieces.begin(), pieces.end(), std::back_inserter(tracks));
  }
  return tracks;
}

}  // namespace

TrackMatrix to_track_matrix(const NpyArray& a, const std::string& name) {
  const auto& s = a.shape;
  const bool points = s.size() == 3 && s[1] == kNumLandmarks && s[2] == 2;
  const bool flat = s.size() == 2 && s[1] == kFrameDim;
  if (!points && !flat) {
    std::string shape;
    for (std::size_t d : s) shape += (shape.empty() ? "" : ", ") + std::to_string(d);
    throw std::runtime_error("track '" + name + "': shape (" + shape + ") is neither [T,68,2] nor [T,136]");
  }
  if (s[0] < 2) throw std::runtime_error("track '" + name + "': has " + std::to_string(s[0]) + " frame(s), needs at least 2");
  // Both layouts are the same bytes in C order: x0,y0,x1,y1,... per frame.
  return Eigen::Map<const TrackMatrix>(a.data.data(), static_cast<Eigen::Index>(s[0]), kFrameDim);
}

std::vector<TrackPiece> repair_nan_gaps(const TrackMatrix& raw, const NanPolicy& policy, const std::string& name) {
  check_no_inf(raw, name);
  TrackMatrix m = raw;
  std::vector<TrackPiece> pieces;
  Eigen::Index piece_start = -1, last_valid = -1;
  const auto close_piece = [&] {
    pieces.push_back({m.middleRows(piece_start, last_valid - piece_start + 1), static_cast<int>(piece_start)});
  };
  for (Eigen::Index t = 0; t < m.rows(); ++t) {
    if (frame_is_nan(m, t)) continue;
    if (piece_start < 0) piece_start = t;  // leading NaN frames are skipped: trimmed
    else if (t - last_valid - 1 > policy.max_interpolated_gap) {
      close_piece();
      piece_start = t;
    } else {
      interpolate_gap(m, last_valid, t);  // no-op when there is no gap
    }
    last_valid = t;
  }
  if (piece_start < 0) throw std::runtime_error("track '" + name + "': no frame without NaN");
  close_piece();  // trailing NaN frames are dropped: trimmed

  if (pieces.size() > 1)
    std::erase_if(pieces, [&](const TrackPiece& p) { return p.frames.rows() < policy.min_piece_frames; });
  std::erase_if(pieces, [](const TrackPiece& p) { return p.frames.rows() < 2; });
  if (pieces.empty())
    throw std::runtime_error("track '" + name + "': no NaN-free piece long enough (>= " +
                             std::to_string(policy.min_piece_frames) + " frames after splitting at NaN gaps, >= 2 otherwise)");
  return pieces;
}

std::vector<Track> load_dataset(const std::string& dir, const std::string& split, const NanPolicy& policy) {
  if (!fs::is_directory(dir)) throw std::runtime_error("dataset folder '" + dir + "' does not exist");
  if (fs::exists(fs::path(dir) / "manifest.csv")) return load_from_manifest(dir, split, policy);
  return load_from_listing(dir, split, policy);
}

}  // namespace suhmo::data
