// suhmo render: draw landmark sequences (.npy) as PNG frames, a PNG contact sheet, an animated
// GIF, or motion maps.
//
//   suhmo render --input FILE.npy --out OUT [--size 256] [--fps 25] [--motion-map]
//                [--motion-map-weighting ema|linear] [--background IMAGE] [--samples K] [--frames A:B]
//
// The input is [T, 68, 2], [T, 136], [S, T, 68, 2] (S samples, as `suhmo generate` writes) or
// [68, 2]. OUT decides the output: a folder (one PNG per frame, or per sample with
// --motion-map), a .png (contact sheet: samples as rows, every k-th frame as columns; with
// --motion-map the maps side by side) or an animation: .gif, .mp4 or .webm (samples side by side,
// 1-based frame counter; apps/animation_output.hpp).
// With --background the landmarks are pixels of that photo; otherwise one viewport is fitted
// over all the selected samples and frames.
#include <cxxopts.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "apps/animation_output.hpp"
#include "apps/command.hpp"
#include "apps/cli_files.hpp"
#include "apps/run_dir.hpp"
#include "data/npy.hpp"
#include "media/image_io.hpp"
#include "media/render.hpp"

namespace {

namespace fs = std::filesystem;
namespace media = suhmo::media;
using suhmo::cli::UsageError;

enum class OutKind { kFolder, kSheet, kAnimation };

struct Args {
  std::string input, out, background;
  OutKind kind = OutKind::kFolder;
  std::optional<int> size;
  double fps = 25;
  bool motion_map = false;
  media::MotionWeighting weighting = media::MotionWeighting::kEma;
  int samples = 0;            // 0: all
  long first = 0, last = -1;  // frame range [first, last), last < 0: to the end
};

cxxopts::Options make_options() {
  cxxopts::Options o("suhmo render", "Draw landmark sequences as PNG frames, a contact sheet, a GIF or motion maps");
  o.add_options()                                                                                           //
      ("input", "landmarks .npy: [T,68,2], [T,136], [S,T,68,2] or [68,2]", cxxopts::value<std::string>())   //
      ("out", "output folder (PNG per frame), .png (contact sheet), or .gif / .mp4 / .webm (animation)", cxxopts::value<std::string>())  //
      ("size", "panel size in pixels (default 256; with --background: the photo's size)", cxxopts::value<int>())  //
      ("fps", "animation frame rate", cxxopts::value<double>()->default_value("25"))                                //
      ("motion-map", "draw motion maps (one per sample) instead of frames")                                  //
      ("motion-map-weighting", "ema (paper) or linear (authors' code)", cxxopts::value<std::string>()->default_value("ema"))  //
      ("background", "photo (PNG/JPEG) to draw on; coordinates are its pixels", cxxopts::value<std::string>())  //
      ("samples", "render only the first K samples", cxxopts::value<int>())                                  //
      ("frames", "frame range A:B (0-based, B exclusive; A: or :B allowed)", cxxopts::value<std::string>())  //
      ("h,help", "show this help");
  return o;
}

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

OutKind output_kind(const std::string& out) {
  const std::string ext = media::lower_extension(out);
  if (ext == ".png") return OutKind::kSheet;
  if (suhmo::cli::is_animation_path(out)) return OutKind::kAnimation;
  std::error_code ec;
  if (ext.empty() || out.back() == '/' || fs::is_directory(out, ec)) return OutKind::kFolder;
  throw UsageError("--out '" + out + "': unknown extension '" + ext + "' (use a folder, .png, .gif, .mp4 or .webm)");
}

long parse_index(const std::string& text, const std::string& whole) {
  size_t used = 0;
  long v = -1;
  try {
    v = std::stol(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  require(used == text.size() && v >= 0, "--frames '" + whole + "': expected A:B with non-negative integers");
  return v;
}

void parse_frames(const std::string& spec, Args& a) {
  const size_t colon = spec.find(':');
  require(colon != std::string::npos, "--frames '" + spec + "': expected A:B");
  const std::string lo = spec.substr(0, colon), hi = spec.substr(colon + 1);
  a.first = lo.empty() ? 0 : parse_index(lo, spec);
  a.last = hi.empty() ? -1 : parse_index(hi, spec);
  require(a.last < 0 || a.last > a.first, "--frames '" + spec + "': empty range");
}

Args parse(const cxxopts::ParseResult& r) {
  Args a;
  require(r.count("input") == 1, "--input FILE.npy is required");
  require(r.count("out") == 1, "--out OUT is required (a folder, .png, .gif, .mp4 or .webm)");
  a.input = r["input"].as<std::string>();
  a.out = r["out"].as<std::string>();
  require(!a.out.empty(), "--out is empty");
  a.kind = output_kind(a.out);
  if (r.count("size")) {
    a.size = r["size"].as<int>();
    require(*a.size >= 16 && *a.size <= 4096, "--size must be between 16 and 4096");
  }
  a.fps = r["fps"].as<double>();
  require(std::isfinite(a.fps) && a.fps > 0 && a.fps <= 100, "--fps must be in (0, 100]");
  a.motion_map = r.count("motion-map") > 0;
  const std::string w = r["motion-map-weighting"].as<std::string>();
  require(w == "ema" || w == "linear", "--motion-map-weighting must be ema or linear, got '" + w + "'");
  a.weighting = w == "ema" ? media::MotionWeighting::kEma : media::MotionWeighting::kLinear;
  require(a.motion_map || r.count("motion-map-weighting") == 0, "--motion-map-weighting needs --motion-map");
  require(!(a.motion_map && a.kind == OutKind::kAnimation), "--motion-map gives still images: use a .png or a folder");
  if (a.kind == OutKind::kAnimation) check_output(a.out, 0, 0, 0);  // extension and encoder, before reading anything
  if (r.count("background")) a.background = r["background"].as<std::string>();
  require(!(a.motion_map && !a.background.empty()), "--background is not used with --motion-map (maps are drawn on black)");
  if (r.count("samples")) {
    a.samples = r["samples"].as<int>();
    require(a.samples >= 1, "--samples must be at least 1");
  }
  if (r.count("frames")) parse_frames(r["frames"].as<std::string>(), a);
  return a;
}

// Applies --samples and --frames, with errors that say what the file holds.
std::vector<suhmo::TrackMatrix> select(std::vector<suhmo::TrackMatrix> all, const Args& a) {
  if (a.samples > 0) {
    require(a.samples <= static_cast<int>(all.size()),
            "--samples " + std::to_string(a.samples) + ": " + a.input + " holds " + std::to_string(all.size()));
    all.resize(a.samples);
  }
  const long frames = all.front().rows();
  const long last = a.last < 0 ? frames : a.last;
  require(a.first < frames && last <= frames, "--frames " + std::to_string(a.first) + ":" + std::to_string(last) +
                                                  " is outside the " + std::to_string(frames) + " frames of " + a.input);
  for (auto& s : all) s = suhmo::TrackMatrix(s.middleRows(a.first, last - a.first));
  return all;
}

media::RenderOptions render_options(const Args& a) {
  media::RenderOptions o;
  const int size = a.size.value_or(256);
  o.panel_width = o.panel_height = size;
  o.style.line_width = std::max(1.0, size / 160.0);
  if (!a.background.empty()) {
    media::Image photo = media::read_image(a.background);
    // --size, when given, is the photo's longer side; landmarks scale with it.
    const double scale = a.size ? static_cast<double>(*a.size) / std::max(photo.width(), photo.height()) : 1.0;
    const int w = std::max(1, static_cast<int>(std::lround(photo.width() * scale)));
    const int h = std::max(1, static_cast<int>(std::lround(photo.height() * scale)));
    o.photo = scale == 1.0 ? photo : media::resize_bilinear(photo, w, h);
    o.photo_scale = static_cast<double>(w) / photo.width();
    o.panel_width = w;
    o.panel_height = h;
    o.style.line_width = std::max(1.0, std::max(w, h) / 160.0);
  }
  return o;
}

void make_folder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw std::runtime_error("cannot create output folder " + dir);
}

std::string numbered(const std::string& dir, const char* stem, int i, int width) {
  std::string digits = std::to_string(i);
  digits.insert(0, static_cast<size_t>(std::max(0, width - static_cast<int>(digits.size()))), '0');
  return (fs::path(dir) / (std::string(stem) + "_" + digits + ".png")).string();
}

// Frame by frame into the GIF or video; returns what was written.
std::string write_animation(const media::Renderer& r, const Args& a) {
  const int w = r.panel(0, 0).width() * r.samples(), h = r.panel(0, 0).height();
  check_output(a.out, w, h, r.frames());
  suhmo::cli::AnimationOutput out(a.out, w, h, a.fps);
  for (int t = 0; t < r.frames(); ++t) out.add_frame(r.frame(t));
  out.close();
  return out.description();
}

int run_render(int argc, char** argv) {
  cxxopts::Options options = make_options();
  options.allow_unrecognised_options();
  const cxxopts::ParseResult parsed = suhmo::cli::parse_strict(options, argc, argv);
  if (parsed.count("help")) {
    std::printf("%s\n", options.help().c_str());
    return 0;
  }
  const Args a = parse(parsed);
  const std::vector<suhmo::cli::FlagPath> inputs{{"--input", a.input}, {"--background", a.background}};
  // A frame folder is made (or refilled) by make_folder; a single file is checked here.
  suhmo::cli::require_files(a.kind == OutKind::kFolder ? std::vector<suhmo::cli::FlagPath>{} : std::vector<suhmo::cli::FlagPath>{{"--out", a.out}},
                            inputs);
  std::vector<suhmo::TrackMatrix> samples = select(media::samples_from_array(suhmo::data::read_npy(a.input), a.input), a);
  const media::Renderer r(std::move(samples), render_options(a));
  media::MotionMapOptions mm;
  mm.weighting = a.weighting;

  int written = 0;
  std::string what;
  if (a.kind == OutKind::kAnimation) {
    what = ", " + write_animation(r, a);
    written = 1;
  } else if (a.kind == OutKind::kSheet) {
    media::write_png(a.out, a.motion_map ? r.motion_maps(mm) : r.contact_sheet());
    written = 1;
  } else {
    make_folder(a.out);
    const int n = a.motion_map ? r.samples() : r.frames();
    const int width = std::max(5, static_cast<int>(std::to_string(n).size()));
    for (int i = 0; i < n; ++i, ++written)
      media::write_png(numbered(a.out, a.motion_map ? "motion_map" : "frame", i, width),
                       a.motion_map ? r.motion_map_panel(i, mm) : r.frame(i));
  }
  std::fprintf(stderr, "suhmo render: %d sample(s) x %d frame(s) -> %s (%d file%s%s)\n", r.samples(), r.frames(),
               a.out.c_str(), written, written == 1 ? "" : "s", what.c_str());
  return 0;
}

}  // namespace

SUHMO_COMMAND("render", "draw landmark .npy files as PNG frames, a contact sheet, a GIF or video, or motion maps", run_render);
