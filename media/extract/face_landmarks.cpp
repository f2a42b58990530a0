// dlib face detection + float-evaluated shape predictor (see face_landmarks.hpp).
#include "media/extract/face_landmarks.hpp"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "io/atomic_file.hpp"

namespace suhmo::media {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Model location
// ---------------------------------------------------------------------------------------------
namespace {
#ifndef SUHMO_DEFAULT_DLIB_MODEL
#define SUHMO_DEFAULT_DLIB_MODEL "/usr/share/dlib/shape_predictor_68_face_landmarks.dat"
#endif

std::string cache_dir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != '\0') return std::string(x) + "/suhmo";
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0') return std::string(h) + "/.cache/suhmo";
  return (fs::temp_directory_path() / "suhmo-cache").string();
}

// Some distributions ship the model only bz2-compressed; decompress it once into the cache.
std::string decompress_into_cache(const std::string& bz2) {
  const fs::path dir = cache_dir();
  const fs::path target = dir / fs::path(bz2).stem();
  std::error_code ec;
  if (fs::is_regular_file(target, ec)) return target.string();
  fs::create_directories(dir, ec);
  // bzip2 writes into the AtomicFile's unique temporary file: two first runs at once each
  // decompress into their own and the second rename replaces the first with identical bytes.
  io::AtomicFile file(target.string());
  const std::string cmd = "bzip2 -dc '" + bz2 + "' > '" + file.temp_path() + "'";
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error("cannot decompress the dlib model " + bz2 + " into " + dir.string() +
                             " (is bzip2 installed?); decompress it by hand and pass --model");
  file.commit();
  return target.string();
}
}  // namespace

std::string default_model_path() {
  if (const char* env = std::getenv("SUHMO_DLIB_MODEL"); env != nullptr && *env != '\0') return env;
  const std::string path = SUHMO_DEFAULT_DLIB_MODEL;
  std::error_code ec;
  if (!fs::exists(path, ec) && fs::exists(path + ".bz2", ec)) return decompress_into_cache(path + ".bz2");
  return path;
}

// ---------------------------------------------------------------------------------------------
// The predictor, deserialised member by member in dlib's own order (shape_predictor.h,
// version 1) so the cascade can be evaluated without the final integer rounding.
// ---------------------------------------------------------------------------------------------
namespace {
struct FloatShapePredictor {
  dlib::matrix<float, 0, 1> initial_shape;
  std::vector<std::vector<dlib::impl::regression_tree>> forests;
  std::vector<std::vector<unsigned long>> anchor_idx;
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;

  void load(std::istream& in) {
    int version = 0;
    dlib::deserialize(version, in);
    if (version != 1) throw dlib::serialization_error("unexpected shape_predictor version");
    dlib::deserialize(initial_shape, in);
    dlib::deserialize(forests, in);
    dlib::deserialize(anchor_idx, in);
    dlib::deserialize(deltas, in);
    if (initial_shape.size() != 136) throw dlib::serialization_error("not a 68-point predictor");
  }

  // Mirrors dlib::shape_predictor::operator()(img, rect), returning the unrounded points.
  template <typename Img>
  std::array<double, 136> operator()(const Img& img, const dlib::rectangle& rect) const {
    dlib::matrix<float, 0, 1> shape = initial_shape;
    std::vector<float> features;
    for (size_t iter = 0; iter < forests.size(); ++iter) {
      dlib::impl::extract_feature_pixel_values(img, rect, shape, initial_shape, anchor_idx[iter], deltas[iter], features);
      unsigned long leaf = 0;
      for (const auto& tree : forests[iter]) shape += tree(features, leaf);
    }
    const dlib::point_transform_affine to_img = dlib::impl::unnormalizing_tform(rect);
    std::array<double, 136> out{};
    for (long i = 0; i < 68; ++i) {
      const dlib::vector<double, 2> p = to_img(dlib::impl::location(shape, i));
      out[2 * i] = p.x();
      out[2 * i + 1] = p.y();
    }
    return out;
  }
};

dlib::rectangle largest(const std::vector<dlib::rect_detection>& dets, double* score) {
  const auto it = std::max_element(dets.begin(), dets.end(), [](const auto& a, const auto& b) {
    return a.rect.area() < b.rect.area();
  });
  *score = it->detection_confidence;
  return it->rect;
}
}  // namespace

struct FaceLandmarker::Impl {
  dlib::frontal_face_detector detector;  // filled after the predictor loaded
  FloatShapePredictor float_predictor;
};

FaceLandmarker::FaceLandmarker(const std::string& model_path) {
  // Checked before building the detector (which itself takes most of a second to deserialise).
  std::error_code ec;
  if (!fs::is_regular_file(model_path, ec))
    throw std::runtime_error("dlib landmark model not found: " + model_path +
                             " (install Debian libdlib-data, or pass --model PATH to shape_predictor_68_face_landmarks.dat)");
  auto impl = std::make_unique<Impl>();
  try {
    std::ifstream in(model_path, std::ios::binary);
    impl->float_predictor.load(in);
  } catch (const dlib::serialization_error& e) {
    throw std::runtime_error("--model " + model_path + " is not a dlib 68-point shape predictor: " + e.what());
  }
  impl->detector = dlib::get_frontal_face_detector();
  impl_ = std::move(impl);
}

FaceLandmarker::~FaceLandmarker() = default;
FaceLandmarker::FaceLandmarker(FaceLandmarker&&) noexcept = default;
FaceLandmarker& FaceLandmarker::operator=(FaceLandmarker&&) noexcept = default;

std::optional<FaceLandmarks> FaceLandmarker::detect(const GrayFrame& frame) {
  dlib::array2d<unsigned char> img(frame.height, frame.width);
  std::copy(frame.pixels.begin(), frame.pixels.end(), &img[0][0]);
  const int max_level = std::min(frame.width, frame.height) <= 400 ? 2 : 1;

  dlib::frontal_face_detector& detector = impl_->detector;
  std::vector<dlib::rect_detection> dets;
  detector(img, dets);
  int level = 0;
  dlib::array2d<unsigned char> up;
  dlib::pyramid_down<2> pyr;
  while (dets.empty() && level < max_level) {
    ++level;
    if (level == 1)
      dlib::pyramid_up(img, up, pyr);
    else
      dlib::pyramid_up(up);
    detector(up, dets);
  }
  if (dets.empty()) return std::nullopt;

  FaceLandmarks out;
  double score = 0;
  dlib::rectangle rect = largest(dets, &score);
  if (level > 0) rect = pyr.rect_down(rect, level);
  out.box = {rect.left(), rect.top(), rect.right(), rect.bottom(), score, level, static_cast<int>(dets.size())};
  out.points = impl_->float_predictor(img, rect);
  // dlib's operator() converts each vector<double,2> to a point (vector<long,2>); the same
  // conversion here gives exactly full_object_detection::part(i) without a second cascade run.
  for (int i = 0; i < 68; ++i) {
    const dlib::point p = dlib::vector<double, 2>(out.points[2 * i], out.points[2 * i + 1]);
    out.integer_points[2 * i] = p.x();
    out.integer_points[2 * i + 1] = p.y();
  }
  return out;
}

}  // namespace suhmo::media
