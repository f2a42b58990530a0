// 68-point face landmarks on gray frames: dlib's HOG frontal face detector + the dlib shape
// predictor (shape_predictor_68_face_landmarks.dat), as the dataset was made:
//  * the detector runs on the frame at native resolution with the default threshold; only when
//    it finds nothing it retries on a 2x (then 4x) upsampled frame, up to 4x when the short side
//    is <= 400 px and 2x otherwise;
//  * the largest detection (by area) of that frame, mapped back to native pixels, goes to the
//    predictor, which always runs on the native frame;
//  * the predictor cascade is evaluated exactly like dlib's shape_predictor::operator(), but the
//    final points are kept as floats instead of being rounded to integer pixels (rounded, they
//    equal dlib's full_object_detection::part(i)).
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>

#include "media/extract/video_decoder.hpp"

namespace suhmo::media {

/// The model path used when none is given: $SUHMO_DLIB_MODEL, else the build's default (Debian
/// libdlib-data). If only a ".bz2" of it exists, it is decompressed once into
/// $XDG_CACHE_HOME/suhmo (default ~/.cache/suhmo) with the bzip2 program.
std::string default_model_path();

struct FaceBox {
  long left = 0, top = 0, right = 0, bottom = 0;  // dlib rectangle, inclusive, native pixels
  double score = 0;
  int upsample_level = 0;  // 0 native, 1 = 2x, 2 = 4x
  int detections = 0;      // number of faces found at that level
};

struct FaceLandmarks {
  FaceBox box;
  std::array<double, 136> points{};  // x0, y0, ..., x67, y67 in native pixels (float cascade)
  std::array<long, 136> integer_points{};  // rounded as dlib's part(i) (its integer API)
};

class FaceLandmarker {
 public:
  /// Loads the predictor; throws std::runtime_error naming the file (and the --model flag)
  /// when it is missing or not a dlib shape predictor.
  explicit FaceLandmarker(const std::string& model_path);
  ~FaceLandmarker();
  FaceLandmarker(FaceLandmarker&&) noexcept;
  FaceLandmarker& operator=(FaceLandmarker&&) noexcept;

  /// Landmarks of the largest face, or nullopt when no face is found at any allowed level.
  /// Not const: dlib's detector keeps scratch buffers between calls.
  std::optional<FaceLandmarks> detect(const GrayFrame& frame);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace suhmo::media
