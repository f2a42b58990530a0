// suhmo generate: head motion from one reference pose with a trained model. The result is
// written to disk as it is generated, so its size is bounded by the disk, not by memory; what
// it needs of both is checked before any work.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <utility>
#include <vector>

#include "apps/animation_output.hpp"
#include "apps/cli_files.hpp"
#include "apps/run_dir.hpp"
#include "data/npy.hpp"
#include "data/preprocess.hpp"
#include "io/atomic_file.hpp"
#include "io/memory.hpp"
#include "io/paths.hpp"
#include "media/image_io.hpp"
#include "media/render.hpp"
#include "models/animator.hpp"

namespace suhmo::cli {
namespace {

namespace fs = std::filesystem;

/// Frames are gathered in blocks of about this many bytes before they are written.
constexpr std::uint64_t kStreamBlockBytes = std::uint64_t{16} << 20;
/// The spread between samples is measured on at most this many (its cost grows with their square).
constexpr int kSpreadSamples = 64;

struct GenerateSize {
  std::uint64_t memory = 0;  ///< bytes the run holds at once
  std::uint64_t file = 0;    ///< bytes of the .npy
};

/// What `generate` needs, from the sizes alone. The generator's state per sequence is an upper
/// estimate (an LSTM step's gates and states, a Transformer's cached keys and values over its
/// attention window, or a variational baseline's caches or decoded window), doubled for the
/// tape of one step; a --gif holds every frame in double precision plus the renderer's copy.
GenerateSize generate_size(const models::ModelConfig& m, int samples, int frames, bool gif) {
  const std::uint64_t S = static_cast<std::uint64_t>(samples), T = static_cast<std::uint64_t>(frames) + 1;
  const std::uint64_t row = 136 * sizeof(float);
  std::uint64_t state_floats = 16 * static_cast<std::uint64_t>(m.hidden) + 8 * 136;
  const std::uint64_t context = m.attention_window == 0 ? T + 2 : std::min<std::uint64_t>(m.attention_window, T + 2);
  const std::uint64_t embed = static_cast<std::uint64_t>(m.embed), layers = static_cast<std::uint64_t>(m.vae_layers);
  if (m.variant == models::Variant::Transformer) state_floats += 8 * context * embed + 16 * embed;
  // HiT-DVAE caches keys and values in each trunk layer; ACTOR holds one decoded window of
  // pred_len frames and the activations of its decoder pass.
  if (m.variant == models::Variant::HitDvae) state_floats += layers * (8 * context * embed + 16 * embed);
  if (m.variant == models::Variant::Actor) {
    const std::uint64_t window = static_cast<std::uint64_t>(m.pred_len) + 3;
    state_floats += layers * (8 * window * embed + 16 * embed) + window * 136;
  }
  GenerateSize g;
  g.memory = 2 * (2 * S) * state_floats * sizeof(float) + std::min(kStreamBlockBytes, S * T * row) + S * row * 4;
  if (gif) g.memory += 2 * S * T * 136 * sizeof(double);
  g.file = data::encode_npy_header_f32({static_cast<std::size_t>(S), static_cast<std::size_t>(T), 68, 2}).size() + S * T * row;
  return g;
}

/// The summary printed at the end, gathered frame by frame: does the face keep its size, does it
/// move, do the samples differ?
class MotionSummary {
 public:
  MotionSummary(const Eigen::RowVectorXd& reference, int spread_samples)
      : iod0_(data::inter_ocular_distance(reference)), spread_samples_(spread_samples) {}

  void add(const TrackMatrix& frame) {  // samples x 136
    for (Eigen::Index s = 0; s < frame.rows(); ++s) {
      const double r = data::inter_ocular_distance(frame.row(s)) / iod0_;
      iod_min = std::min(iod_min, r), iod_max = std::max(iod_max, r);
    }
    if (frames_ > 0) {
      TrackMatrix step(2, 136);
      for (Eigen::Index s = 0; s < frame.rows(); ++s) {
        step.row(0) = previous_.row(s), step.row(1) = frame.row(s);
        speed_sum_ += data::landmark_speed(step)[0];
      }
    }
    const int n = std::min<int>(spread_samples_, static_cast<int>(frame.rows()));
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) spread_sum_ += (frame.row(i) - frame.row(j)).norm();
    previous_ = frame;
    samples_ = static_cast<int>(frame.rows());
    ++frames_;
  }

  double mean_speed() const { return frames_ > 1 ? speed_sum_ / (static_cast<double>(frames_ - 1) * samples_) / iod0_ : 0; }
  int pairs() const {
    const int n = std::min(spread_samples_, samples_);
    return n * (n - 1) / 2;
  }
  double mean_spread() const { return pairs() > 0 ? spread_sum_ / frames_ / std::sqrt(68.0) / iod0_ / pairs() : 0; }

  double iod_min = 1e300, iod_max = 0;

 private:
  double iod0_;
  int spread_samples_, samples_ = 0;
  std::int64_t frames_ = 0;
  double speed_sum_ = 0, spread_sum_ = 0;
  TrackMatrix previous_;
};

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

  const std::string reference_path = a["reference"].as<std::string>();
  const std::string partner_path = a.count("partner") ? a["partner"].as<std::string>() : "";
  // Every output and input path before any work: a bad --gif or --video must not cost the --out.
  std::vector<FlagPath> outputs{{"--out", out}};
  for (const auto& [flag, file] : drawings) outputs.push_back({flag, file});
  require_files(outputs, {{"--reference", reference_path}, {"--partner", partner_path}});
  Eigen::RowVectorXd reference = read_pose(reference_path, a["frame"].as<long long>(), "--reference");
  Eigen::RowVectorXd partner;
  if (!partner_path.empty()) partner = read_pose(partner_path, 0, "--partner");
  const ResolvedCheckpoint chosen =
      resolve_checkpoint(a["model"].as<std::string>(), a.count("checkpoint") ? a["checkpoint"].as<std::string>() : "");
  models::LoadedGenerator g = models::load_generator(chosen.file);

  const GenerateSize size = generate_size(g.config, samples, frames, !drawings.empty());
  io::require_memory(size.memory, "generate --samples " + std::to_string(samples) + " --frames " + std::to_string(frames) +
                                      (drawings.empty() ? "" : " " + drawings.front().first));
  const std::string target = io::output_target(out, "--out " + out);
  const std::uint64_t disk = io::available_disk(fs::path(target).parent_path().empty() ? "." : fs::path(target).parent_path().string());
  if (size.file > disk)
    throw std::runtime_error("--out " + out + " would be " + io::format_bytes(size.file) + " (" + std::to_string(size.file) +
                             " bytes), more than the " + io::format_bytes(disk) + " (" + std::to_string(disk) +
                             " bytes) free on its file system");

  models::AnimatorOptions o;
  o.samples = samples;
  o.seed = a["seed"].as<unsigned long long>();
  o.random_initial_velocity = a.count("random-velocity") > 0;
  models::FaceAnimator animator(*g.generator, o);
  animator.reset(reference, partner_path.empty() ? nullptr : &partner);

  // The array is [samples, frames + 1, 136] but frames come out for all samples at once: they
  // are gathered a block of frames at a time and written at each sample's offset, so memory
  // holds one block, not the whole result.
  io::AtomicFile file(out);
  const std::string header = data::encode_npy_header_f32({static_cast<std::size_t>(samples), static_cast<std::size_t>(frames + 1), 68, 2});
  file.reserve(size.file);
  file.write_at(0, header);
  const std::uint64_t row_bytes = 136 * sizeof(float), sample_bytes = static_cast<std::uint64_t>(frames + 1) * row_bytes;
  const int block = static_cast<int>(std::clamp<std::uint64_t>(kStreamBlockBytes / (row_bytes * samples), 1, frames + 1));
  std::vector<float> buffer(static_cast<std::size_t>(block) * samples * 136);  // [sample][frame in block][136]
  std::vector<TrackMatrix> kept(drawings.empty() ? 0 : static_cast<std::size_t>(samples), TrackMatrix(drawings.empty() ? 0 : frames + 1, 136));
  MotionSummary summary(reference, std::min(samples, kSpreadSamples));
  TrackMatrix current = reference.replicate(samples, 1);
  for (int first = 0; first <= frames; first += block) {
    const int n = std::min(block, frames + 1 - first);
    for (int k = 0; k < n; ++k) {
      if (first + k > 0) current = animator.next();
      if (!current.allFinite()) throw std::runtime_error("the model produced non-finite coordinates; nothing was written");
      summary.add(current);
      for (int s = 0; s < samples; ++s) {
        float* dst = &buffer[(static_cast<std::size_t>(s) * block + k) * 136];
        for (int i = 0; i < 136; ++i) dst[i] = static_cast<float>(current(s, i));
        if (!kept.empty()) kept[static_cast<std::size_t>(s)].row(first + k) = current.row(s);
      }
    }
    for (int s = 0; s < samples; ++s)
      file.write_at(header.size() + s * sample_bytes + static_cast<std::uint64_t>(first) * row_bytes,
                    {reinterpret_cast<const char*>(&buffer[static_cast<std::size_t>(s) * block * 136]), n * row_bytes});
  }
  // Every drawing is finished under its temporary name before any output replaces anything, so
  // a drawing that fails costs no --out and no other drawing: all outputs or none.
  std::vector<std::unique_ptr<AnimationOutput>> finished;
  std::vector<std::string> drawn;
  for (const auto& [flag, file_name] : drawings) {  // the same drawing as `suhmo render --input OUT --out FILE --size N`
    media::RenderOptions ro;
    ro.panel_width = ro.panel_height = gif_size;
    ro.style.line_width = std::max(1.0, gif_size / 160.0);
    const media::Renderer r(kept, ro);
    auto w = std::make_unique<AnimationOutput>(file_name, r.panel(0, 0).width() * r.samples(), r.panel(0, 0).height(), 25);
    for (int t = 0; t < r.frames(); ++t) w->add_frame(r.frame(t));
    w->finish();
    drawn.push_back(file_name + " (" + w->description() + ")");
    finished.push_back(std::move(w));
  }
  for (auto& w : finished) w->commit();
  file.commit();

  std::printf("wrote %s: %d samples x %d frames (%s model, checkpoint %s: %s)\n", out.c_str(), samples, frames + 1,
              models::to_string(g.config.variant), chosen.description.c_str(), chosen.file.c_str());
  for (const std::string& d : drawn) std::printf("wrote %s\n", d.c_str());
  std::printf("  inter-ocular distance / reference: %.2f .. %.2f\n", summary.iod_min, summary.iod_max);
  std::printf("  mean landmark speed: %.4f IOD per frame\n", summary.mean_speed());
  if (summary.pairs() > 0)
    std::printf("  mean distance between samples: %.3f IOD%s\n", summary.mean_spread(),
                samples > kSpreadSamples ? (" (the first " + std::to_string(kSpreadSamples) + ")").c_str() : "");
  return 0;
}

}  // namespace

SUHMO_COMMAND("generate", "generate head motion from one reference pose with a trained model", run_generate);

}  // namespace suhmo::cli
