// suhmo animate: animate a still photo with generated head motion.
//
//   suhmo animate --image PHOTO --model RUNDIR --frames N [--samples S] [--seed K] [--fps 25]
//                 --out OUT.gif [--landmarks-out TRACK.npy] [--predictor PATH] [--size 512]
//
// The photo's 68 landmarks (dlib, largest face) are the single reference pose; SUHMo generates
// N frames of motion from it (S independent samples, side by side in the GIF), and the photo is
// warped to follow each frame (media/animate.hpp: piecewise-affine warp over a fixed Delaunay
// mesh of the landmarks plus border points, bilinear sampling). The landmark track, in the
// photo's pixels, is [S, N+1, 68, 2] float32, frame 0 being the photo's own landmarks.
// Both outputs are written to temp names and renamed when complete.
//
// Needs the extraction support (target suhmo_extract, SUHMO_HAVE_EXTRACT); without it the
// command is still listed and says so.
#include <cxxopts.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "apps/command.hpp"

#ifdef SUHMO_HAVE_EXTRACT
#include "apps/run_dir.hpp"
#include "data/npy.hpp"
#include "io/atomic_file.hpp"
#include "media/animate.hpp"
#include "media/extract/extract.hpp"
#include "media/image_io.hpp"
#include "models/animator.hpp"
#endif

namespace {

using suhmo::cli::UsageError;

#ifdef SUHMO_HAVE_EXTRACT

namespace fs = std::filesystem;
namespace media = suhmo::media;

void require(bool ok, const std::string& message) {
  if (!ok) throw UsageError(message);
}

// The extraction library names its model flag --model; here that flag is the run directory.
std::string predictor_message(std::string m) {
  for (size_t at = m.find("--model"); at != std::string::npos; at = m.find("--model", at + 11)) m.replace(at, 7, "--predictor");
  return m;
}

int run_animate(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Animate a still photo: detect its face, generate head motion with SUHMo, warp the photo to follow it.");
  // clang-format off
  opts.add_options()
    ("image", "the photo (PNG, JPEG, ...)", cxxopts::value<std::string>())
    ("model", "run directory (or checkpoint file) of a trained model", cxxopts::value<std::string>())
    ("checkpoint", suhmo::cli::kCheckpointHelp, cxxopts::value<std::string>())
    ("frames", "frames to generate after the photo's own pose", cxxopts::value<int>()->default_value("100"))
    ("samples", "independent motions, side by side in the GIF", cxxopts::value<int>()->default_value("1"))
    ("seed", "random seed (partner transforms)", cxxopts::value<unsigned long long>()->default_value("1"))
    ("random-velocity", "start with the authors' random initial drift instead of zero velocity")
    ("fps", "GIF frame rate (the model's motion is 25 fps; other rates play it faster or slower)", cxxopts::value<double>()->default_value("25"))
    ("size", "longer side of each GIF panel at most this many pixels (0 = the photo's size)", cxxopts::value<int>()->default_value("512"))
    ("draw-landmarks", "overlay the driving landmarks on the warped photo")
    ("out", "output animated .gif", cxxopts::value<std::string>())
    ("landmarks-out", "also write the landmark track, .npy float32 [samples, frames+1, 68, 2] in photo pixels", cxxopts::value<std::string>())
    ("predictor", "dlib shape_predictor_68_face_landmarks.dat (default: $SUHMO_DLIB_MODEL or libdlib-data's)", cxxopts::value<std::string>())
    ("threads", "OpenMP threads (0 = default)", cxxopts::value<int>()->default_value("0"))
    ("h,help", "show this help");
  // clang-format on
  auto a = suhmo::cli::parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  for (const char* f : {"image", "model", "out"}) require(a.count(f) > 0, std::string("--") + f + " is required");
  const std::string image = a["image"].as<std::string>(), model = a["model"].as<std::string>();
  const std::string out = a["out"].as<std::string>();
  require(media::lower_extension(out) == ".gif", "--out must name a .gif file, got '" + out + "'");
  std::string track_out;
  if (a.count("landmarks-out")) {
    track_out = a["landmarks-out"].as<std::string>();
    require(media::lower_extension(track_out) == ".npy", "--landmarks-out must name a .npy file, got '" + track_out + "'");
  }
  const int frames = a["frames"].as<int>(), samples = a["samples"].as<int>(), size = a["size"].as<int>();
  suhmo::cli::require_range("frames", frames, 1, 100000);
  suhmo::cli::require_range("samples", samples, 1, 16);
  require(size == 0 || (size >= 16 && size <= 4096), "--size must be 0 or in [16, 4096], got " + std::to_string(size));
  const double fps = a["fps"].as<double>();
  require(std::isfinite(fps) && fps > 0 && fps <= 100, "--fps must be in (0, 100]");
  suhmo::cli::set_threads(a["threads"].as<int>());

  // Cheap checks first: the run directory, then the photo, before loading the dlib model (~1 s).
  const suhmo::cli::ResolvedCheckpoint chosen =
      suhmo::cli::resolve_checkpoint(model, a.count("checkpoint") ? a["checkpoint"].as<std::string>() : "");
  suhmo::models::LoadedGenerator g = suhmo::models::load_generator(chosen.file);
  const media::Image photo = media::read_image(image);

  media::ExtractOptions xo;
  if (a.count("predictor")) xo.model_path = a["predictor"].as<std::string>();
  media::Extraction ex;
  try {
    media::FaceLandmarker landmarker(xo.model_path.empty() ? media::default_model_path() : xo.model_path);
    ex = media::extract_image(image, xo, &landmarker);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(predictor_message(e.what()));
  }
  if (ex.track.rows() < 1 || !ex.track.row(0).allFinite()) throw std::runtime_error("no face found in " + image);
  if (ex.report.width != photo.width() || ex.report.height != photo.height())
    throw std::runtime_error(image + ": decoded as " + std::to_string(ex.report.width) + "x" + std::to_string(ex.report.height) +
                             " by FFmpeg but " + std::to_string(photo.width()) + "x" + std::to_string(photo.height()) +
                             " by the image reader; cannot align the landmarks");
  const Eigen::RowVectorXd reference = ex.track.row(0);

  suhmo::models::AnimatorOptions o;
  o.samples = samples;
  o.seed = a["seed"].as<unsigned long long>();
  o.random_initial_velocity = a.count("random-velocity") > 0;
  const std::vector<suhmo::TrackMatrix> tracks = suhmo::models::animate(*g.generator, reference, frames, o);
  for (const auto& t : tracks)
    if (!t.allFinite()) throw std::runtime_error("the model produced non-finite coordinates; nothing was written");

  media::PhotoAnimationOptions po;
  po.max_side = size;
  po.draw_landmarks = a.count("draw-landmarks") > 0;
  const media::PhotoAnimation anim(photo, {reference.data(), static_cast<size_t>(reference.size())}, tracks, po);

  // The track goes to its temp name first, so a failing GIF leaves neither output behind.
  std::unique_ptr<suhmo::io::AtomicFile> track_file;
  if (!track_out.empty()) {
    track_file = std::make_unique<suhmo::io::AtomicFile>(track_out);
    std::vector<float> buffer;
    buffer.reserve(static_cast<size_t>(samples) * (frames + 1) * 136);
    for (const auto& t : tracks)
      for (Eigen::Index r = 0; r < t.rows(); ++r)
        for (int i = 0; i < 136; ++i) buffer.push_back(static_cast<float>(t(r, i)));
    track_file->write(suhmo::data::encode_npy(
        {static_cast<size_t>(samples), static_cast<size_t>(frames + 1), 68, 2}, buffer.data()));
  }
  const media::PhotoAnimationReport rep = media::write_photo_animation_gif(out, anim, fps);
  if (track_file) track_file->commit();

  std::printf("face in %s: box %ldx%ld px at (%ld, %ld)\n", image.c_str(), ex.boxes[0].right - ex.boxes[0].left + 1,
              ex.boxes[0].bottom - ex.boxes[0].top + 1, ex.boxes[0].left, ex.boxes[0].top);
  std::printf("wrote %s: %d frames, %dx%d (%d sample%s, %s model)\n", out.c_str(), rep.frames, rep.width, rep.height, samples,
              samples == 1 ? "" : "s", suhmo::models::to_string(g.config.variant));
  if (!track_out.empty()) std::printf("wrote %s: [%d, %d, 68, 2] float32, photo pixels\n", track_out.c_str(), samples, frames + 1);
  if (rep.max_folded_triangles > 0)
    std::fprintf(stderr, "note: the warp folds (up to %d triangles flip) where the motion is large; see docs/media.md\n",
                 rep.max_folded_triangles);
  return 0;
}

#else  // built without media support

int run_animate(int, char**) {
  throw std::runtime_error("suhmo was built without media support (dlib + FFmpeg): reconfigure with "
                           "-DSUHMO_WITH_MEDIA=ON after scripts/setup.sh");
}

#endif

}  // namespace

SUHMO_COMMAND("animate", "animate a still photo with generated head motion (face warp) into a GIF", run_animate);
