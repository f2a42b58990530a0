// suhmo generate: head motion from one reference pose with a trained model.
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include "apps/animation_output.hpp"
#include "apps/run_dir.hpp"
#include "data/npy.hpp"
#include "data/preprocess.hpp"
#include "media/image_io.hpp"
#include "media/render.hpp"
#include "models/animator.hpp"

namespace suhmo::cli {
namespace {

/// One pose (1 x 136) from a .npy holding [68,2], [136], [T,68,2] or [T,136] (frame `frame`).
Eigen::RowVectorXd read_pose(const std::string& path, long long frame, const char* flag) {
  data::NpyArray a = data::read_npy(path);
  const auto& s = a.shape;
  long long frames = 0;
  if ((s.size() == 2 && s[0] == 68 && s[1] == 2) || (s.size() == 1 && s[0] == 136))
    frames = 1;
  else if ((s.size() == 3 && s[1] == 68 && s[2] == 2) || (s.size() == 2 && s[1] == 136))
    frames = static_cast<long long>(s[0]);
  else
    throw std::runtime_error(path + " (" + flag + "): expected a pose [68,2] or a track [T,68,2] / [T,136]");
  if (frame < 0 || frame >= frames)
    throw UsageError(std::string("--frame ") + std::to_string(frame) + " is outside " + path + " (" + std::to_string(frames) + " frames)");
  Eigen::RowVectorXd pose(136);
  for (int i = 0; i < 136; ++i) pose[i] = a.data[static_cast<std::size_t>(frame) * 136 + static_cast<std::size_t>(i)];
  if (!pose.allFinite()) throw std::runtime_error(path + " (" + flag + "): frame " + std::to_string(frame) + " has NaN or Inf points");
  return pose;
}

int run_generate(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Generate head motion from a single reference pose.");
  // clang-format off
  opts.add_options()
    ("model", "run directory (or checkpoint file) of a trained model", cxxopts::value<std::string>())
    ("checkpoint", kCheckpointHelp, cxxopts::value<std::string>())
    ("reference", ".npy pose [68,2] or track [T,68,2]/[T,136], pixel coordinates", cxxopts::value<std::string>())
    ("frame", "frame of a reference track to start from", cxxopts::value<long long>()->default_value("0"))
    ("partner", "the second member of the pair (default: a flipped/rescaled/translated copy of the reference)", cxxopts::value<std::string>())
    ("frames", "frames to generate after the reference", cxxopts::value<int>()->default_value("400"))
    ("samples", "independent sequences", cxxopts::value<int>()->default_value("4"))
    ("seed", "random seed (partner transforms)", cxxopts::value<unsigned long long>()->default_value("1"))
    ("random-velocity", "start with the authors' random initial drift instead of zero velocity")
    ("threads", "OpenMP threads (0 = default)", cxxopts::value<int>()->default_value("0"))
    ("out", "output .npy, float32 [samples, frames+1, 68, 2]", cxxopts::value<std::string>())
    ("gif", "also draw the samples side by side into this animated .gif (25 fps)", cxxopts::value<std::string>())
    ("video", "also draw them into this .mp4 (H.264) or .webm (VP9) video (25 fps)", cxxopts::value<std::string>())
    ("gif-size", "panel size in pixels of --gif and --video", cxxopts::value<int>()->default_value("192"))
    ("h,help", "show this help");
  // clang-format on
  auto a = parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  for (const char* f : {"model", "reference", "out"})
    if (!a.count(f)) throw UsageError(std::string("--") + f + " is required");
  const int frames = a["frames"].as<int>(), samples = a["samples"].as<int>();
  require_range("frames", frames, 1, 1000000);
  require_range("samples", samples, 1, 4096);
  set_threads(a["threads"].as<int>());
  const std::string out = a["out"].as<std::string>();
  if (out.size() < 4 || out.substr(out.size() - 4) != ".npy") throw UsageError("--out must end in .npy, got '" + out + "'");
  // Drawings of the motion, checked before generating, so a bad flag costs no time.
  std::vector<std::pair<std::string, std::string>> drawings;  // flag, file
  for (const char* flag : {"gif", "video"})
    if (a.count(flag)) drawings.emplace_back(std::string("--") + flag, a[flag].as<std::string>());
  const int gif_size = a["gif-size"].as<int>();
  for (const auto& [flag, file] : drawings) {
    const std::string ext = media::lower_extension(file);
    if (flag == "--gif" ? ext != ".gif" : !(ext == ".mp4" || ext == ".webm"))
      throw UsageError(flag + (flag == "--gif" ? " must end in .gif" : " must end in .mp4 or .webm") + ", got '" + file + "'");
    require_range("gif-size", gif_size, 16, 2048);
    try {
      check_animation_output(flag, file, static_cast<long long>(gif_size) * samples, gif_size, frames + 1);
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
  }

  Eigen::RowVectorXd reference = read_pose(a["reference"].as<std::string>(), a["frame"].as<long long>(), "--reference");
  Eigen::RowVectorXd partner;
  if (a.count("partner")) partner = read_pose(a["partner"].as<std::string>(), 0, "--partner");
  const ResolvedCheckpoint chosen =
      resolve_checkpoint(a["model"].as<std::string>(), a.count("checkpoint") ? a["checkpoint"].as<std::string>() : "");
  models::LoadedGenerator g = models::load_generator(chosen.file);

  models::AnimatorOptions o;
  o.samples = samples;
  o.seed = a["seed"].as<unsigned long long>();
  o.random_initial_velocity = a.count("random-velocity") > 0;
  std::vector<TrackMatrix> seqs = models::animate(*g.generator, reference, frames, o, a.count("partner") ? &partner : nullptr);

  std::vector<float> buffer;
  buffer.reserve(static_cast<std::size_t>(samples) * static_cast<std::size_t>(frames + 1) * 136);
  for (const TrackMatrix& s : seqs)
    for (Eigen::Index t = 0; t < s.rows(); ++t)
      for (int i = 0; i < 136; ++i) buffer.push_back(static_cast<float>(s(t, i)));
  for (float v : buffer)
    if (!std::isfinite(v)) throw std::runtime_error("the model produced non-finite coordinates; nothing was written");
  data::write_npy(out, {static_cast<std::size_t>(samples), static_cast<std::size_t>(frames + 1), 68, 2}, buffer.data());
  std::vector<std::string> drawn;
  for (const auto& [flag, file] : drawings) {  // the same drawing as `suhmo render --input OUT --out FILE --size N`
    media::RenderOptions ro;
    ro.panel_width = ro.panel_height = gif_size;
    ro.style.line_width = std::max(1.0, gif_size / 160.0);
    const media::Renderer r(seqs, ro);
    AnimationOutput w(file, r.panel(0, 0).width() * r.samples(), r.panel(0, 0).height(), 25);
    for (int t = 0; t < r.frames(); ++t) w.add_frame(r.frame(t));
    w.close();
    drawn.push_back(file + " (" + w.description() + ")");
  }

  // A short summary: does the face keep its size, does it move, do the samples differ?
  const double iod0 = data::inter_ocular_distance(reference);
  double iod_min = 1e300, iod_max = 0, speed = 0;
  for (const TrackMatrix& s : seqs) {
    for (Eigen::Index t = 0; t < s.rows(); ++t) {
      double r = data::inter_ocular_distance(s.row(t)) / iod0;
      iod_min = std::min(iod_min, r), iod_max = std::max(iod_max, r);
    }
    speed += data::landmark_speed(s).mean() / iod0 / samples;
  }
  double spread = 0;
  int pairs = 0;
  for (int i = 0; i < samples; ++i)
    for (int j = i + 1; j < samples; ++j, ++pairs)
      spread += (seqs[i] - seqs[j]).rowwise().norm().mean() / std::sqrt(68.0) / iod0;
  std::printf("wrote %s: %d samples x %d frames (%s model, checkpoint %s: %s)\n", out.c_str(), samples, frames + 1,
              models::to_string(g.config.variant), chosen.description.c_str(), chosen.file.c_str());
  for (const std::string& d : drawn) std::printf("wrote %s\n", d.c_str());
  std::printf("  inter-ocular distance / reference: %.2f .. %.2f\n", iod_min, iod_max);
  std::printf("  mean landmark speed: %.4f IOD per frame\n", speed);
  if (pairs > 0) std::printf("  mean distance between samples: %.3f IOD\n", spread / pairs);
  return 0;
}

}  // namespace

SUHMO_COMMAND("generate", "generate head motion from one reference pose with a trained model", run_generate);

}  // namespace suhmo::cli
