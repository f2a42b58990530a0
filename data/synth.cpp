// The procedural talking-head generator behind `suhmo synth` (see synth.hpp).
//
// Units: the face template is in millimetres, in a head frame with x towards the image right
// (the subject's left), y down, z towards the camera, origin near the nose bridge. Angles are in
// degrees, time in frames at 25 fps.
#include "data/synth.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <stdexcept>

#include "data/manifest.hpp"
#include "data/npy.hpp"
#include "data/preprocess.hpp"
#include "data/random.hpp"

namespace suhmo::data {

namespace fs = std::filesystem;

namespace {

using Vec3 = Eigen::Vector3d;
using Face3 = std::array<Vec3, kNumLandmarks>;
using Signal = std::vector<double>;  // one value per frame

constexpr double kTemplateIod = 63.0;       // mm between eye centres, an adult average
constexpr double kCameraDistance = 650.0;   // mm: a webcam / interview framing, mild perspective
constexpr double kJitterPx = 0.3;           // per-coordinate tracker noise

// Independent streams per identity and per clip, so one clip's content does not depend on how
// many clips come before it (splitmix64 finaliser as the seed mixer).
Rng stream(std::uint64_t seed, std::uint64_t kind, std::uint64_t index) {
  std::uint64_t z = seed ^ (kind * 0x9E3779B97F4A7C15ull) ^ (index * 0xD1B54A32D192ED03ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return Rng(z ^ (z >> 31));
}

// ---------------------------------------------------------------------------------------------
// Face template and per-identity shape
// ---------------------------------------------------------------------------------------------

// The subject's right half and the midline of an approximate iBUG 68 face; the left half is its
// mirror image through mirror_permutation(), which keeps the template exactly symmetric.
Face3 base_template() {
  Face3 f;
  f.fill(Vec3::Zero());  // Eigen leaves a default-constructed vector uninitialised
  for (int i = 0; i <= 8; ++i) {  // jaw: from the right ear (0) round to the chin (8)
    const double phi = std::numbers::pi / 2 * (1 - i / 8.0);  // pi/2 at the ear, 0 at the chin
    f[i] = Vec3(-68 * std::pow(std::sin(phi), 0.7), -22 + 88 * std::pow(std::cos(phi), 1.2), -62 + 70 * std::cos(phi));
  }
  for (int k = 0; k <= 4; ++k)  // right brow, outer (17) to inner (21), arched
    f[17 + k] = Vec3(-56 + 11.5 * k, -46 - 7 * std::sin(std::numbers::pi * (k + 0.8) / 5.6), -14 + 4 * k);
  f[27] = {0, -32, 6}, f[28] = {0, -21, 14}, f[29] = {0, -10, 22}, f[30] = {0, 0, 31};  // bridge to tip
  f[31] = {-16, 10, 10}, f[32] = {-8, 13, 16}, f[33] = {0, 14, 20};                     // nostrils
  f[36] = {-46, -30, -8}, f[37] = {-37, -34.5, -3}, f[38] = {-26, -34.5, -2};           // right eye
  f[39] = {-17, -30, -4}, f[40] = {-26, -26.5, -2}, f[41] = {-37, -26.5, -3};
  f[48] = {-25, 33, 4}, f[49] = {-15, 27, 12}, f[50] = {-6, 25, 16}, f[51] = {0, 26, 17};  // outer lip
  f[57] = {0, 43, 15}, f[58] = {-8, 42, 13}, f[59] = {-16, 39, 10};
  f[60] = {-21, 33, 6}, f[61] = {-8, 31.3, 13}, f[62] = {0, 31.3, 14};  // inner lip, closed mouth
  f[66] = {0, 31.7, 14}, f[67] = {-8, 31.7, 13};
  const auto& perm = mirror_permutation();
  for (int i = 0; i < kNumLandmarks; ++i)
    if (f[i].x() < 0) f[perm[i]] = Vec3(-f[i].x(), f[i].y(), f[i].z());
  return f;
}

bool in(int i, int first, int last) { return i >= first && i <= last; }

struct Identity {
  Face3 neutral;
  double temperament;  // head-motion amplitude factor: ~0.5 calm ... ~1.6 animated
  double talkativeness;  // share of time spent speaking
  double iod_px;         // camera framing: target inter-ocular distance
};

Identity make_identity(Rng& rng, double max_iod_px) {
  Face3 f = base_template();
  const double width = uniform(rng, 0.9, 1.1), length = uniform(rng, 0.92, 1.08);
  const double jaw = uniform(rng, 0.88, 1.1), chin = uniform(rng, -5, 6);
  const double eye_gap = uniform(rng, -3, 3), eye_size = uniform(rng, 0.85, 1.15);
  const double mouth = uniform(rng, 0.85, 1.15), nose = uniform(rng, 0.85, 1.2), brow = uniform(rng, -3, 3);
  for (int i = 0; i < kNumLandmarks; ++i) {
    Vec3& p = f[i];
    const double side = p.x() < 0 ? -1 : 1;
    if (in(i, 0, 16)) p.x() *= jaw, p.y() += chin * std::max(0.0, p.y() / 66);
    if (in(i, 36, 47)) {
      const double cx = side * kTemplateIod / 2;
      p.x() = cx + (p.x() - cx) * eye_size + side * eye_gap;
      p.y() = -30 + (p.y() + 30) * eye_size;
    }
    if (in(i, 17, 26)) p.x() += side * eye_gap, p.y() += brow;
    if (in(i, 48, 67)) p.x() *= mouth;
    if (in(i, 27, 35)) p.z() = 6 + (p.z() - 6) * nose;
    p.x() *= width;
    p.y() *= length;
    // Mild natural asymmetry. (Named draws: the order of evaluation of function arguments is
    // unspecified, and the output must not depend on the compiler.)
    const double nx = normal(rng), ny = normal(rng), nz = normal(rng);
    p += 0.6 * Vec3(nx, ny, nz);
  }
  const double lo = std::min(60.0, 0.8 * max_iod_px);
  return {f, uniform(rng, 0.5, 1.6), uniform(rng, 0.4, 0.85), uniform(rng, lo, max_iod_px)};
}

// ---------------------------------------------------------------------------------------------
// Control signals
// ---------------------------------------------------------------------------------------------

// A smooth random process with time constant tau (frames) and stationary std sigma: white noise
// through two cascaded first-order low-passes (a critically damped second-order system). Unlike
// a plain Ornstein-Uhlenbeck process, whose paths are rough at the frame scale (per-frame steps
// of sigma*sqrt(2/tau)), its velocity is continuous, like a head's.
Signal smooth_process(int T, double tau, double sigma, Rng& rng) {
  const double a = std::exp(-1.0 / tau);
  // Stationary variance of the cascade for unit input noise: (1 + a^2) / (1 - a^2)^3.
  const double gain = sigma / std::sqrt((1 + a * a) / std::pow(1 - a * a, 3));
  const int burn_in = static_cast<int>(6 * tau);  // forget the zero start
  Signal s(T);
  double x = 0, y = 0;
  for (int k = -burn_in; k < T; ++k) {
    x = a * x + gain * normal(rng);
    y = a * y + x;
    if (k >= 0) s[k] = y;
  }
  return s;
}

// Raised-cosine bump: 0 -> 1 -> 0 over u in [0, 1], smooth at both ends.
double bump(double u) { return u <= 0 || u >= 1 ? 0 : 0.5 - 0.5 * std::cos(2 * std::numbers::pi * u); }

// Adds events at exponential intervals (mean 1/rate frames): bumps of random length and
// amplitude. A nod or a turn of the head, a brow raise.
void add_events(Signal& s, double rate, double min_len, double max_len, double min_amp, double max_amp, bool random_sign,
                Rng& rng) {
  for (double t = -std::log(1 - uniform01(rng)) / rate; t < s.size(); t += -std::log(1 - uniform01(rng)) / rate) {
    const double len = uniform(rng, min_len, max_len);
    const double magnitude = uniform(rng, min_amp, max_amp);
    const double amp = random_sign && bernoulli(rng, 0.5) ? -magnitude : magnitude;
    for (int k = static_cast<int>(t); k < std::min<double>(s.size(), t + len); ++k) s[k] += amp * bump((k - t) / len);
  }
}

// Eyelid closure 0..1: blinks of 4-8 frames every 2-6 s, closing faster than opening.
Signal blinks(int T, Rng& rng) {
  Signal s(T, 0.0);
  for (double t = uniform(rng, 5, 100); t < T; t += uniform(rng, 50, 150)) {
    const double len = uniform(rng, 4, 8), close = 0.35 * len;
    for (int k = static_cast<int>(t); k < std::min<double>(T, t + len + 1); ++k) {
      const double d = k - t;
      s[k] = d < close ? std::sin(std::numbers::pi / 2 * d / close) : std::cos(std::numbers::pi / 2 * (d - close) / (len - close));
      s[k] = std::max(0.0, s[k]);
    }
  }
  return s;
}

struct Speech {
  Signal jaw, spread;  // jaw opening 0..1, lip spread -1 (rounded) .. 1 (spread)
};

// Speech bursts of 1.5-5 s made of syllables at 3-6 Hz, separated by pauses; each syllable opens
// the jaw once by a random amount. A first-order low-pass (40 ms) stands in for articulator inertia.
Speech speech(int T, double talkativeness, Rng& rng) {
  Speech sp{Signal(T, 0.0), Signal(T, 0.0)};
  double t = bernoulli(rng, talkativeness) ? 0 : uniform(rng, 10, 50);
  while (t < T) {
    const double burst_end = t + uniform(rng, 38, 125);
    const double rate_hz = uniform(rng, 3, 6);
    while (t < std::min<double>(burst_end, T)) {
      const double len = kFps / rate_hz * uniform(rng, 0.7, 1.3);
      const double amp = uniform(rng, 0.15, 0.9), spread = uniform(rng, -0.8, 0.8);
      for (int k = static_cast<int>(std::ceil(t)); k < std::min<double>(T, t + len); ++k) {
        const double u = (k - t) / len;
        sp.jaw[k] = amp * std::sin(std::numbers::pi * u);
        sp.spread[k] = spread * std::sin(std::numbers::pi * u);
      }
      t += len;
    }
    t += uniform(rng, 12, 62) * (1.4 - talkativeness);  // pause
  }
  const double a = std::exp(-1.0 / (0.04 * kFps));
  for (Signal* s : {&sp.jaw, &sp.spread})
    for (int k = 1; k < T; ++k) (*s)[k] = a * (*s)[k - 1] + (1 - a) * (*s)[k];
  return sp;
}

struct Motion {
  Signal yaw, pitch, roll;  // degrees
  Signal tx, ty, tz;        // mm
  Signal blink, brow;
  Speech speech;
};

Motion make_motion(int T, const Identity& id, Rng& rng) {
  const double a = id.temperament;
  Motion m;
  const auto sway = [&](double slow_deg, double fast_deg) {
    Signal s = smooth_process(T, 1.0 * kFps, slow_deg * a, rng);
    const Signal fast = smooth_process(T, 0.15 * kFps, fast_deg * a, rng);
    for (int k = 0; k < T; ++k) s[k] += fast[k];
    return s;
  };
  m.yaw = sway(7, 1.2);
  m.pitch = sway(4, 1.0);
  m.roll = sway(3, 0.6);
  add_events(m.pitch, 0.12 * a / kFps, 10, 20, 3 * a, 8 * a, false, rng);     // nods (chin down)
  add_events(m.yaw, 0.08 * a / kFps, 25, 50, 8 * a, 18 * a, true, rng);       // turns away and back
  m.tx = smooth_process(T, 1.5 * kFps, 8 * a, rng);
  m.ty = smooth_process(T, 1.5 * kFps, 5 * a, rng);
  m.tz = smooth_process(T, 2.0 * kFps, 15 * a, rng);
  m.blink = blinks(T, rng);
  m.brow = Signal(T, 0.0);
  add_events(m.brow, 0.1 / kFps, 12, 38, 0.4, 1.0, false, rng);
  m.speech = speech(T, id.talkativeness, rng);
  for (int k = 0; k < T; ++k) m.pitch[k] += 1.5 * m.speech.jaw[k];  // speakers bob slightly with syllables
  return m;
}

// ---------------------------------------------------------------------------------------------
// Deformation, pose and projection
// ---------------------------------------------------------------------------------------------

Face3 deform(const Face3& neutral, double jaw, double spread, double blink, double brow) {
  Face3 f = neutral;
  for (int i = 0; i < kNumLandmarks; ++i) {
    Vec3& p = f[i];
    // The jaw hinges open: the chin drops most, the contour less towards the ears.
    if (in(i, 3, 13)) p.y() += 12 * jaw * std::max(0.0, 1 - std::abs(i - 8) / 5.5);
    if (in(i, 55, 59) || in(i, 65, 67)) p.y() += 14 * jaw;
    if (in(i, 61, 63)) p.y() -= 1.0 * jaw;
    if (i == 48 || i == 54 || i == 60 || i == 64) {
      p.y() += 4 * jaw;
      p.x() *= 1 + 0.12 * spread - 0.06 * jaw;
    }
    if (in(i, 17, 26)) p.y() -= 6 * brow;
  }
  // Upper lids close onto the lower ones; the lower lids rise a little.
  for (const auto& [upper, lower] : {std::pair{37, 41}, std::pair{38, 40}, std::pair{43, 47}, std::pair{44, 46}}) {
    const double gap = f[lower].y() - f[upper].y();
    f[upper].y() += (0.85 * blink - 0.15 * brow) * gap;
    f[lower].y() -= 0.1 * blink * gap;
  }
  return f;
}

Eigen::Matrix3d rotation(double yaw_deg, double pitch_deg, double roll_deg) {
  const double d = std::numbers::pi / 180;
  return (Eigen::AngleAxisd(roll_deg * d, Vec3::UnitZ()) * Eigen::AngleAxisd(yaw_deg * d, Vec3::UnitY()) *
          Eigen::AngleAxisd(-pitch_deg * d, Vec3::UnitX()))
      .toRotationMatrix();
}

struct Camera {
  double focal;   // pixels
  double cx, cy;  // where the template origin (nose bridge) projects at rest
};

TrackMatrix render(const Identity& id, const Motion& m, const Camera& cam, int T, Rng& rng) {
  // The head turns about the top of the neck, behind and below the face, not about the nose.
  const Vec3 pivot(0, 45, -95);
  TrackMatrix out(T, kFrameDim);
  for (int t = 0; t < T; ++t) {
    const Face3 f = deform(id.neutral, m.speech.jaw[t], m.speech.spread[t], m.blink[t], m.brow[t]);
    const Eigen::Matrix3d R = rotation(m.yaw[t], m.pitch[t], m.roll[t]);
    const Vec3 shift(m.tx[t], m.ty[t], m.tz[t]);
    for (int i = 0; i < kNumLandmarks; ++i) {
      const Vec3 p = pivot + R * (f[i] - pivot) + shift;
      const double depth = kCameraDistance - p.z();
      out(t, 2 * i) = cam.cx + cam.focal * p.x() / depth + kJitterPx * normal(rng);
      out(t, 2 * i + 1) = cam.cy + cam.focal * p.y() / depth + kJitterPx * normal(rng);
    }
  }
  return out;
}

Track make_clip(const Identity& id, const SynthOptions& o, Rng& rng) {
  const Motion m = make_motion(o.frames, id, rng);
  const Camera cam{id.iod_px * kCameraDistance / kTemplateIod, o.width * uniform(rng, 0.42, 0.58),
                   o.height * uniform(rng, 0.42, 0.55)};
  Track t;
  t.frames = render(id, m, cam, o.frames, rng);
  t.width = o.width;
  t.height = o.height;
  return t;
}

// Clips per identity: two, so most identities have more than one take, as in the real data.
constexpr int kClipsPerIdentity = 2;

std::string identity_name(int index) { return "synth" + std::string(index < 10 ? "0" : "") + std::to_string(index); }

}  // namespace

int resolved_test_clips(const SynthOptions& o) {
  return o.test_clips >= 0 ? o.test_clips : std::max(1, static_cast<int>(std::lround(0.2 * o.clips)));
}

void validate(const SynthOptions& o) {
  if (o.clips < 2) throw std::invalid_argument("--clips must be at least 2 (one train and one test clip), got " + std::to_string(o.clips));
  if (o.clips > 100000) throw std::invalid_argument("--clips must be at most 100000");
  if (o.frames < 50) throw std::invalid_argument("--frames must be at least 50 (2 s), got " + std::to_string(o.frames));
  if (o.frames > 1000000) throw std::invalid_argument("--frames must be at most 1000000");
  if (!(o.width >= 128 && o.width <= 8192) || !(o.height >= 128 && o.height <= 8192))
    throw std::invalid_argument("--width and --height must be between 128 and 8192 pixels");
  const int k = resolved_test_clips(o);
  if (k < 1 || k >= o.clips)
    throw std::invalid_argument("--test-clips must be between 1 and clips - 1 = " + std::to_string(o.clips - 1) + ", got " +
                                std::to_string(k));
}

std::vector<Track> synthesise(const SynthOptions& o) {
  validate(o);
  // Faces must fit the frame even when turned and shifted: IOD at most a quarter of the short side.
  const double max_iod = std::min(120.0, 0.25 * std::min(o.width, o.height));
  const int test = resolved_test_clips(o);
  std::vector<Track> tracks;
  int identity = 0;
  for (const auto& [split, count] : {std::pair{"train", o.clips - test}, std::pair{"test", test}}) {
    for (int c = 0; c < count; c += kClipsPerIdentity, ++identity) {
      Rng id_rng = stream(o.seed, 1, identity);
      const Identity id = make_identity(id_rng, max_iod);
      for (int k = 0; k < std::min(kClipsPerIdentity, count - c); ++k) {
        Rng clip_rng = stream(o.seed, 2, tracks.size());
        Track t = make_clip(id, o, clip_rng);
        t.identity = identity_name(identity);
        t.split = split;
        t.file = std::string(split) + "/" + t.identity + "_" + std::to_string(k) + ".npy";
        tracks.push_back(std::move(t));
      }
    }
  }
  return tracks;
}

SynthSummary summarise(const std::vector<Track>& tracks) {
  SynthSummary s;
  std::vector<std::string> train_ids, test_ids;
  double iod_sum = 0, speed_sum = 0;
  long n_iod = 0, n_speed = 0;
  for (const Track& t : tracks) {
    ++(t.split == "test" ? s.test_clips : s.train_clips);
    auto& ids = t.split == "test" ? test_ids : train_ids;
    if (std::find(ids.begin(), ids.end(), t.identity) == ids.end()) ids.push_back(t.identity);
    const Eigen::VectorXd speed = landmark_speed(t.frames);
    for (Eigen::Index f = 0; f < t.frames.rows(); ++f) {
      const double iod = inter_ocular_distance(t.frames.row(f));
      iod_sum += iod, ++n_iod;
      if (f > 0) speed_sum += speed[f - 1] / iod, ++n_speed;
    }
  }
  s.clips = static_cast<int>(tracks.size());
  s.frames = tracks.empty() ? 0 : static_cast<int>(tracks[0].frames.rows());
  s.train_identities = static_cast<int>(train_ids.size());
  s.test_identities = static_cast<int>(test_ids.size());
  s.mean_iod = n_iod ? iod_sum / n_iod : 0;
  s.mean_speed_per_iod = n_speed ? speed_sum / n_speed : 0;
  return s;
}

SynthSummary write_synthetic_dataset(const std::string& dir, const SynthOptions& o, bool force) {
  validate(o);
  if (fs::exists(dir) && !fs::is_directory(dir)) throw std::runtime_error("output '" + dir + "' exists and is not a folder");
  if (fs::is_directory(dir) && !fs::is_empty(dir) && !force)
    throw std::runtime_error("output folder '" + dir + "' is not empty (use --force to write into it)");
  const std::vector<Track> tracks = synthesise(o);
  std::vector<ManifestRow> rows;
  for (const Track& t : tracks) {
    const fs::path path = fs::path(dir) / t.file;
    fs::create_directories(path.parent_path());
    const std::vector<float> data(t.frames.data(), t.frames.data() + t.frames.size());
    write_npy(path.string(), {static_cast<std::size_t>(t.frames.rows()), kNumLandmarks, 2}, data.data());
    ManifestRow row;
    row.file = t.file;
    row.identity = t.identity;
    row.split = t.split;
    row.fps = t.fps;
    row.width = t.width;
    row.height = t.height;
    row.extra = {{"frames", std::to_string(t.frames.rows())}, {"source", "suhmo synth --seed " + std::to_string(o.seed)}};
    rows.push_back(std::move(row));
  }
  write_manifest((fs::path(dir) / "manifest.csv").string(), rows);
  return summarise(tracks);
}

}  // namespace suhmo::data
