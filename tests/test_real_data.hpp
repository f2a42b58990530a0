// Where tests find the real landmark dataset (train and test splits with a manifest): one
// function, so moving the data is a one-line change.
#pragma once

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "data/dataset.hpp"

namespace suhmo::testing {

/// The dataset bundled in the tree (datasets/landmarks); SUHMO_LANDMARKS_DIR overrides it.
inline std::string real_landmarks_dir() {
  if (const char* dir = std::getenv("SUHMO_LANDMARKS_DIR"); dir != nullptr && *dir != '\0') return dir;
  return SUHMO_LANDMARKS;
}

inline bool have_real_landmarks() { return std::filesystem::exists(real_landmarks_dir() + "/manifest.csv"); }

/// Inside a test case: true (after a warning and a pass) when the data is missing, so the caller
/// returns; nothing can be measured without it.
inline bool skip_without_real_landmarks() {
  if (have_real_landmarks()) return false;
  WARN("real landmark data not found at " << real_landmarks_dir() << "; skipping");
  SUCCEED();
  return true;
}

/// The media fixtures (a photo, a video and their landmarks) of the shared data folder next to the
/// source tree; SUHMO_SHARED_MEDIA overrides it. A fresh clone has none: tests using it skip.
inline std::string shared_media_dir() {
  if (const char* dir = std::getenv("SUHMO_SHARED_MEDIA"); dir != nullptr && *dir != '\0') return dir;
  return std::string(SUHMO_SHARED_DATA) + "/media";
}

/// The frames of every track of one split.
inline std::vector<TrackMatrix> real_split(const std::string& name) {
  std::vector<TrackMatrix> out;
  for (const Track& t : data::load_dataset(real_landmarks_dir(), name)) out.push_back(t.frames);
  return out;
}

}  // namespace suhmo::testing
