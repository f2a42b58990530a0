// suhmo extract: 68-point facial landmarks from a video or a photo, in the dataset format.
//
//   suhmo extract --video CLIP.mp4 --out track.npy [--fps 25] [--model PATH] [--max-frames N]
//                 [--progress] [--append-to DATASET_DIR --identity ID --split train|test]
//   suhmo extract --image PHOTO.png --out face.npy [--model PATH]
//
// The extraction itself is media/extract (FFmpeg + dlib); it exists only when suhmo was built
// with media support (target suhmo_extract, which defines SUHMO_HAVE_EXTRACT). Without it the
// command is still listed and says so, instead of vanishing from `suhmo --help`.
#include <cxxopts.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "apps/command.hpp"
#include "apps/cli_files.hpp"
#include "apps/run_dir.hpp"

#ifdef SUHMO_HAVE_EXTRACT
#include <unistd.h>

#include "media/image_io.hpp"
#include "media/extract/extract.hpp"
#include "media/resample.hpp"
#endif

namespace {

using suhmo::cli::UsageError;

#ifdef SUHMO_HAVE_EXTRACT

cxxopts::Options make_options() {
  cxxopts::Options o("suhmo extract", "Extract 68-point facial landmarks (dlib) from a video or an image");
  o.add_options()                                                                                         //
      ("video", "input video (anything FFmpeg decodes)", cxxopts::value<std::string>())                  //
      ("image", "input still image (PNG, JPEG, ...)", cxxopts::value<std::string>())                      //
      ("out", "output .npy, [T, 68, 2] float32 in source-frame pixels", cxxopts::value<std::string>())   //
      ("fps", "output frame rate (linear interpolation in time)", cxxopts::value<double>()->default_value("25"))  //
      ("model", "dlib shape_predictor_68_face_landmarks.dat (default: $SUHMO_DLIB_MODEL or libdlib-data's)",
       cxxopts::value<std::string>())                                                                     //
      ("max-frames", "stop after N native frames", cxxopts::value<long>())                               //
      ("progress", "progress bar on stderr (default: only when stderr is a terminal)")                   //
      ("append-to", "also add the track to this dataset folder (and its manifest.csv)", cxxopts::value<std::string>())  //
      ("identity", "person id for --append-to", cxxopts::value<std::string>())                           //
      ("split", "train | test | holdout, for --append-to", cxxopts::value<std::string>())                //
      ("h,help", "show this help");
  return o;
}

struct Args {
  std::string input, out, model, dataset, identity, split;
  bool is_image = false, progress = false;
  double fps = 25;
  long max_frames = 0;
};

void require(bool ok, const std::string& message) {
  if (!ok) throw UsageError(message);
}

Args parse(const cxxopts::ParseResult& r) {
  Args a;
  require(r.count("video") + r.count("image") == 1, "give exactly one of --video FILE or --image FILE");
  require(r.count("out") == 1, "--out FILE.npy is required");
  a.is_image = r.count("image") > 0;
  a.input = r[a.is_image ? "image" : "video"].as<std::string>();
  a.out = r["out"].as<std::string>();
  require(suhmo::media::lower_extension(a.out) == ".npy", "--out must name a .npy file, got '" + a.out + "'");
  a.fps = r["fps"].as<double>();
  require(std::isfinite(a.fps) && a.fps > 0 && a.fps <= 1000, "--fps must be a positive number");
  if (r.count("max-frames")) {
    a.max_frames = r["max-frames"].as<long>();
    require(a.max_frames >= 1, "--max-frames must be at least 1");
  }
  require(!a.is_image || (r.count("fps") == 0 && r.count("max-frames") == 0), "--fps and --max-frames are for --video");
  if (r.count("model")) a.model = r["model"].as<std::string>();
  a.progress = r.count("progress") > 0 || ::isatty(2);
  if (r.count("append-to")) {
    a.dataset = r["append-to"].as<std::string>();
    require(r.count("identity") == 1 && !r["identity"].as<std::string>().empty(), "--append-to needs --identity ID");
    require(r.count("split") == 1, "--append-to needs --split train|test|holdout");
    a.identity = r["identity"].as<std::string>();
    a.split = r["split"].as<std::string>();
    require(a.split == "train" || a.split == "test" || a.split == "holdout",
            "--split must be train, test or holdout, got '" + a.split + "'");
  } else {
    require(r.count("identity") + r.count("split") == 0, "--identity and --split only go with --append-to");
  }
  return a;
}

void append(const Args& a, const suhmo::media::Extraction& ex) {
  suhmo::TrackMatrix track = ex.track;
  const int filled = suhmo::media::fill_short_gaps(track, 3);  // the dataset's rule for short gaps
  if (filled > 0) std::fprintf(stderr, "  %d frames without a face interpolated for the dataset (gaps <= 3 frames)\n", filled);
  suhmo::media::DatasetEntry e;
  e.identity = a.identity;
  e.split = a.split;
  e.source_path = a.input;
  e.fps = ex.report.output_fps;
  e.native_fps = ex.report.native_fps;
  e.width = ex.report.width;
  e.height = ex.report.height;
  e.missing_frames = ex.report.missing.size();
  const std::string name = std::filesystem::path(a.out).stem().string();
  const std::string written = suhmo::media::append_to_dataset(a.dataset, name, track, e);
  std::fprintf(stderr, "  added %s to %s/manifest.csv\n", written.c_str(), a.dataset.c_str());
}

int run_extract(int argc, char** argv) {
  cxxopts::Options options = make_options();
  options.allow_unrecognised_options();
  const cxxopts::ParseResult r = suhmo::cli::parse_strict(options, argc, argv);
  if (r.count("help")) {
    std::printf("%s\n", options.help().c_str());
    return 0;
  }
  const Args a = parse(r);
  suhmo::cli::require_files({{"--out", a.out}}, {{a.is_image ? "--image" : "--video", a.input}, {"--model", a.model}});
  if (!a.dataset.empty()) {
    // The dataset gets its own copy of the track (SPLIT/NAME.npy, listed in its manifest): an
    // --out inside it would be a second, unlisted file there.
    std::error_code ec;
    std::filesystem::path dataset = std::filesystem::weakly_canonical(std::filesystem::absolute(a.dataset), ec);
    if (dataset.filename().empty()) dataset = dataset.parent_path();  // "data/" -> "data"
    const std::filesystem::path out = std::filesystem::weakly_canonical(std::filesystem::absolute(a.out), ec);
    const auto [end, rest] = std::mismatch(dataset.begin(), dataset.end(), out.begin(), out.end());
    if (!dataset.empty() && end == dataset.end())
      throw UsageError("--out " + a.out + " is inside the --append-to dataset " + a.dataset +
                       ", which gets its own listed copy of the track; put --out outside it");
  }
  suhmo::media::ExtractOptions opt;
  opt.model_path = a.model;
  opt.fps = a.fps;
  opt.max_frames = a.max_frames;
  opt.progress = a.progress;
  const suhmo::media::Extraction ex =
      a.is_image ? suhmo::media::extract_image(a.input, opt) : suhmo::media::extract_video(a.input, opt);
  suhmo::media::write_track_npy(a.out, ex.track);
  std::fprintf(stderr, "%s  wrote %s\n", ex.report.summary().c_str(), a.out.c_str());
  if (!a.dataset.empty()) append(a, ex);
  return 0;
}

#else  // built without media support

int run_extract(int, char**) {
  throw std::runtime_error("suhmo was built without media support (dlib + FFmpeg): reconfigure with "
                           "-DSUHMO_WITH_MEDIA=ON after scripts/setup.sh");
}

#endif

}  // namespace

SUHMO_COMMAND("extract", "facial landmarks from a video or image (dlib) into a .npy track", run_extract);
