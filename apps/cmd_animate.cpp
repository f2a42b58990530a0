// suhmo animate: animate a still photo with generated head motion.
//
//   suhmo animate --image PHOTO --model RUNDIR --frames N [--samples S] [--seed K] [--fps 25]
//                 --out OUT.gif|OUT.mp4|OUT.webm|STRIP.png [--compare] [--draw-landmarks] [--json STATS.json]
//                 [--landmarks-out TRACK.npy] [--predictor PATH] [--size 512]
//
// The photo's 68 landmarks (dlib; the photo must show exactly one face) are the single reference
// pose; SUHMo generates N frames of motion from it (S independent samples, side by side), and the
// photo is warped to follow each frame (media/animate.hpp: piecewise-affine warp over a fixed
// Delaunay mesh of the landmarks plus border points, bilinear sampling, folds prevented). The
// frames are encoded as they are made (apps/animation_output.hpp). The landmark track, in the
// photo's pixels, is [S, N+1, 68, 2] float32, frame 0 being the photo's own landmarks; --json
// reports the fold prevention per frame. All outputs are written to temp names and renamed when
// all are complete.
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
#include "apps/animation_output.hpp"
#include "apps/cli_files.hpp"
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

void check_output(const std::string& out, long long w, long long h, long long frames) {
  try {
    suhmo::cli::check_animation_output("--out", out, w, h, frames);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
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
    ("samples", "independent motions, side by side", cxxopts::value<int>()->default_value("1"))
    ("seed", "random seed (partner transforms)", cxxopts::value<unsigned long long>()->default_value("1"))
    ("random-velocity", "start with the authors' random initial drift instead of zero velocity")
    ("fps", "output frame rate (the model's motion is 25 fps; other rates play it faster or slower)", cxxopts::value<double>()->default_value("25"))
    ("size", "longer side of each panel at most this many pixels (0 = the photo's size)", cxxopts::value<int>()->default_value("512"))
    ("draw-landmarks", "overlay the driving landmarks on the warped photo (and the photo's own on the --compare panel)")
    ("compare", "put the still photo in a panel before the animated ones")
    ("allow-folds", "warp without fold prevention (to see what it prevents)")
    ("out", "output animation: .gif, .mp4 (H.264) or .webm (VP9); or .png: a strip of every k-th frame (samples as rows)", cxxopts::value<std::string>())
    ("json", "also write statistics (fold prevention per frame, encoder) to this .json", cxxopts::value<std::string>())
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
  const bool strip = media::lower_extension(out) == ".png";
  if (!strip) check_output(out, 0, 0, 0);  // the extension and the encoder, before anything slow
  std::string track_out, json_out;
  if (a.count("json")) {
    json_out = a["json"].as<std::string>();
    require(media::lower_extension(json_out) == ".json", "--json must name a .json file, got '" + json_out + "'");
  }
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
  suhmo::cli::require_files({{"--out", out}, {"--landmarks-out", track_out}, {"--json", json_out}}, {{"--image", image}});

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
  if (ex.boxes[0].detections > 1)
    throw std::runtime_error(image + ": " + std::to_string(ex.boxes[0].detections) +
                             " faces found; animate needs a photo of one face (crop it)");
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
  po.compare = a.count("compare") > 0;
  po.prevent_folds = a.count("allow-folds") == 0;
  const media::PhotoAnimation anim(photo, {reference.data(), static_cast<size_t>(reference.size())}, tracks, po);
  if (!strip) check_output(out, anim.width(), anim.height(), anim.frames());

  // The track and the statistics go to temp names first, so a failing animation leaves no output behind.
  std::unique_ptr<suhmo::io::AtomicFile> track_file, json_file;
  if (!json_out.empty()) json_file = std::make_unique<suhmo::io::AtomicFile>(json_out);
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
  std::unique_ptr<suhmo::cli::AnimationOutput> video;
  if (!strip) video = std::make_unique<suhmo::cli::AnimationOutput>(out, anim.width(), anim.height(), fps);
  std::vector<media::FoldReport> folds;
  std::string per_frame;
  int max_requested = 0, max_folds = 0, frames_clamped = 0;
  for (int t = 0; t < anim.frames(); ++t) {
    if (video)
      video->add_frame(anim.frame(t, &folds));
    else
      folds = anim.folds(t);
    bool clamped = false;
    std::string req, fin, moved, shift;
    for (size_t s = 0; s < folds.size(); ++s) {
      const media::FoldReport& f = folds[s];
      max_requested = std::max(max_requested, f.requested_folds);
      max_folds = std::max(max_folds, f.folds);
      clamped = clamped || f.moved_points > 0;
      const char* sep = s == 0 ? "" : ", ";
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.3f", f.max_shift);
      req += sep + std::to_string(f.requested_folds), fin += sep + std::to_string(f.folds);
      moved += sep + std::to_string(f.moved_points), shift += sep + std::string(buf);
    }
    frames_clamped += clamped;
    per_frame += std::string(t == 0 ? "" : ",\n") + "    {\"frame\": " + std::to_string(t) + ", \"requested_folds\": [" + req +
                 "], \"folds\": [" + fin + "], \"moved_points\": [" + moved + "], \"max_shift_px\": [" + shift + "]}";
  }
  const std::string format = strip ? "PNG strip" : video->description();  // the GIF's palette is known now
  if (json_file) {
    auto quoted = [](const std::string& v) {
      std::string q = "\"";
      for (char c : v) q += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
      return q + "\"";
    };
    json_file->write("{\n  \"image\": " + quoted(image) + ",\n  \"output\": " + quoted(out) + ",\n  \"format\": " +
                     quoted(format) + ",\n  \"frames\": " + std::to_string(anim.frames()) +
                     ",\n  \"width\": " + std::to_string(anim.width()) + ",\n  \"height\": " + std::to_string(anim.height()) +
                     ",\n  \"samples\": " + std::to_string(samples) + ",\n  \"fold_prevention\": " +
                     (po.prevent_folds ? "true" : "false") + ",\n  \"max_requested_folds\": " + std::to_string(max_requested) +
                     ",\n  \"max_folds\": " + std::to_string(max_folds) + ",\n  \"frames_with_moved_points\": " +
                     std::to_string(frames_clamped) + ",\n  \"per_frame\": [\n" + per_frame + "\n  ]\n}\n");
  }
  if (video)
    video->close();
  else
    media::write_png(out, anim.strip(8));
  if (track_file) track_file->commit();
  if (json_file) json_file->commit();

  std::printf("face in %s: box %ldx%ld px at (%ld, %ld)\n", image.c_str(), ex.boxes[0].right - ex.boxes[0].left + 1,
              ex.boxes[0].bottom - ex.boxes[0].top + 1, ex.boxes[0].left, ex.boxes[0].top);
  std::printf("wrote %s: %d frames, %dx%d, %s (%d sample%s, %s model)\n", out.c_str(), anim.frames(), anim.width(),
              anim.height(), format.c_str(), samples, samples == 1 ? "" : "s",
              suhmo::models::to_string(g.config.variant));
  if (!track_out.empty()) std::printf("wrote %s: [%d, %d, 68, 2] float32, photo pixels\n", track_out.c_str(), samples, frames + 1);
  if (!json_out.empty()) std::printf("wrote %s\n", json_out.c_str());
  if (max_requested > 0)
    std::printf("folds: the motion would flip up to %d warp triangles; %s (%d of %d frames corrected)\n", max_requested,
                po.prevent_folds ? "prevented by moving the offending points" : "left as they are (--allow-folds)",
                frames_clamped, anim.frames());
  return 0;
}

#else  // built without media support

int run_animate(int, char**) {
  throw std::runtime_error("suhmo was built without media support (dlib + FFmpeg): reconfigure with "
                           "-DSUHMO_WITH_MEDIA=ON after scripts/setup.sh");
}

#endif

}  // namespace

SUHMO_COMMAND("animate", "animate a still photo with generated head motion (face warp) into a GIF or a video", run_animate);
