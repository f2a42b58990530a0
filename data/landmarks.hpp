// The landmark representation shared by the data pipeline, metrics and rendering.
//
// A track is T frames of the 68-point iBUG layout, stored as a T x 136 row-major double matrix,
// each row x0,y0,x1,y1,...,x67,y67 (x = image column, y = image row, origin top-left, pixels or
// normalised units depending on the stage). Precision-independent: the models convert to Real.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

namespace suhmo {

constexpr int kNumLandmarks = 68;
constexpr int kFrameDim = 2 * kNumLandmarks;  // 136
constexpr double kFps = 25.0;

using TrackMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// One track with the manifest metadata it came with (empty/zero when there was no manifest).
struct Track {
  TrackMatrix frames;  // T x 136
  std::string file;    // path as given (relative to the dataset folder when from a manifest)
  std::string identity;
  std::string split;
  double fps = kFps;
  double width = 0, height = 0;  // frame size the coordinates refer to (0 = unknown)
  // A file whose NaN gaps were too long to interpolate is split into pieces (data/dataset.hpp):
  int piece = 0;        // index of this piece among the file's kept pieces
  int start_frame = 0;  // row of the file where this piece starts
};

/// Landmark index groups (0-based, iBUG 300-W / dlib layout).
struct LandmarkGroup {
  const char* name;
  int first, last;  // inclusive
  bool closed;      // drawn as a closed polygon
};
inline constexpr std::array<LandmarkGroup, 9> kLandmarkGroups{{
    {"jaw", 0, 16, false},
    {"right_brow", 17, 21, false},
    {"left_brow", 22, 26, false},
    {"nose_bridge", 27, 30, false},
    {"lower_nose", 31, 35, false},
    {"right_eye", 36, 41, true},
    {"left_eye", 42, 47, true},
    {"outer_lip", 48, 59, true},
    {"inner_lip", 60, 67, true},
}};

}  // namespace suhmo
