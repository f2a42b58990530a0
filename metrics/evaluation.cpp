// The evaluation protocol of `suhmo eval` (see evaluation.hpp).
#include "metrics/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>

namespace suhmo::metrics {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

int max_horizon(const EvalOptions& o) { return *std::max_element(o.horizons.begin(), o.horizons.end()); }

// Frames F-39..F of each sequence.
std::vector<TrackMatrix> last_scored(const std::vector<TrackMatrix>& seqs, int frames) {
  std::vector<TrackMatrix> out;
  out.reserve(seqs.size());
  for (const TrackMatrix& s : seqs) out.emplace_back(s.middleRows(frames - kScoredFrames + 1, kScoredFrames));
  return out;
}

// Every `samples`-th of n x samples evenly spread windows: the anchor's KMD set is as large as the
// model's (all samples), its Fréchet set as large as the model's sample 0.
std::vector<TrackMatrix> pick(const std::vector<TrackMatrix>& all, std::size_t count) {
  std::vector<TrackMatrix> out;
  for (std::size_t i : spread_indices(all.size(), count)) out.push_back(all[i]);
  return out;
}

std::vector<ProtocolAnchor> protocol_anchors(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                                             const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& refs,
                                             const std::vector<TrackMatrix>& test, std::size_t kmd_count) {
  std::vector<ProtocolAnchor> out;
  const auto add = [&](const std::string& name, const std::vector<TrackMatrix>& all) {
    const auto fr = pick(all, real.size());
    const auto km = pick(all, kmd_count);
    if (fr.size() >= 2 && km.size() >= 2)
      out.push_back({name, suite.evaluate(real, fr, test, km), static_cast<long>(fr.size())});
  };
  add("real-train", cut_windows(train, kScoredFrames, 10));
  std::vector<TrackMatrix> still;
  for (const TrackMatrix& r : refs) still.push_back(static_anchor(r, kScoredFrames));
  out.push_back({"static-reference", suite.evaluate(real, still, test, still), static_cast<long>(still.size())});
  // A model that moves at half the real pace (the L2-only baseline's failure): slowed real motion.
  std::vector<TrackMatrix> slowed;
  for (const TrackMatrix& t : train) slowed.push_back(slowed_anchor(t, 0.5));
  add("slowed-train", cut_windows(slowed, kScoredFrames, 10));
  return out;
}

// ---- JSON ------------------------------------------------------------------------------------

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string str(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string frechet_json(const FrechetResult& f) {
  return "{\"distance\": " + num(f.distance) + ", \"mean_term\": " + num(f.mean_term) +
         ", \"trace_term\": " + num(f.trace_term) + ", \"ridge\": " + num(f.ridge_used) + "}";
}

// The scores of one report, flat: "FLD", "FMD_10".., "t-FMD_40" (distances) and the motion stats.
std::string report_json(const MetricReport& r, const std::string& indent, const std::string& extra = "") {
  std::ostringstream o;
  o << "{\n" << indent << "  \"FLD\": " << num(r.fld.distance) << ",\n";
  for (const FmdScore& f : r.fmd) o << indent << "  \"FMD_" << f.tau << "\": " << num(f.result.distance) << ",\n";
  for (const KmdScore& k : r.kmd)
    o << indent << "  \"KMD_" << k.tau << "\": " << num(k.result.value) << ", \"KMD_" << k.tau << "_se\": " << num(k.result.se)
      << ",\n";
  o << indent << "  \"t-FMD_40\": " << (r.tfmd_windows > 0 ? num(r.tfmd.distance) : "null") << ",\n";
  o << indent << "  \"implausible_share\": " << num(r.implausible_share) << ",\n";
  o << indent << "  \"speed_ratio\": " << num(r.speed_ratio) << ",\n";
  o << indent << "  \"static_share\": " << num(r.static_share) << ",\n";
  o << indent << "  \"real_static_share\": " << num(r.real_static_share) << ",\n";
  o << indent << "  \"static_threshold\": " << num(r.static_threshold) << ",\n";
  o << indent << "  \"detail\": {\n" << indent << "    \"FLD\": " << frechet_json(r.fld);
  for (const FmdScore& f : r.fmd)
    o << ",\n" << indent << "    \"FMD_" << f.tau << "\": " << frechet_json(f.result).insert(1, "\"windows\": " + std::to_string(f.windows) + ", ");
  for (const KmdScore& k : r.kmd)
    o << ",\n" << indent << "    \"KMD_" << k.tau << "\": {\"value\": " << num(k.result.value) << ", \"se\": " << num(k.result.se)
      << ", \"generated_windows\": " << k.result.n << ", \"real_windows\": " << k.result.m
      << ", \"subset_size\": " << k.result.subset_size << "}";
  o << ",\n" << indent << "    \"implausible_share\": {\"share\": " << num(r.implausible_share)
    << ", \"frames\": " << r.plausibility_frames << "}";
  o << ",\n" << indent << "    \"t-FMD_40\": "
    << frechet_json(r.tfmd).insert(1, "\"windows\": " + std::to_string(r.tfmd_windows) + ", ") << "\n";
  o << indent << "  }" << (extra.empty() ? "" : ",\n" + indent + "  " + extra) << "\n" << indent << "}";
  return o.str();
}

std::string list_json(const std::vector<double>& d) {
  std::string out = "[";
  for (std::size_t i = 0; i < d.size(); ++i) out += (i ? ", " : "") + num(d[i]);
  return out + "]";
}

/// Where a window of the scored split starts: its file and the file's row when the files are
/// known (what `suhmo generate --reference FILE --frame ROW` takes), else the track index and row.
FileRow window_place(const std::vector<FileRow>& tracks, const WindowOrigin& w) {
  if (w.sequence < tracks.size()) return {tracks[w.sequence].file, tracks[w.sequence].row + static_cast<long>(w.start)};
  return {"track " + std::to_string(w.sequence), static_cast<long>(w.start)};
}

std::string by_reference_json(const std::vector<DriftReference>& refs, const std::vector<FileRow>& tracks) {
  std::string out = "[";
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const FileRow place = window_place(tracks, refs[i].origin);
    out += std::string(i ? "," : "") + "\n    {\"file\": " + str(place.file) + ", \"frame\": " + std::to_string(place.row) +
           ", \"implausible_share\": " + list_json(refs[i].implausible_share) + "}";
  }
  return out + (refs.empty() ? "]" : "\n  ]");
}

std::string drift_json(const std::vector<FrechetResult>& d) {
  std::string out = "[";
  for (std::size_t i = 0; i < d.size(); ++i) out += (i ? ", " : "") + num(d[i].distance);
  return out + "]";
}

double fmd_of(const MetricReport& r, int tau) {
  for (const FmdScore& f : r.fmd)
    if (f.tau == tau) return f.result.distance;
  return std::nan("");
}

void table_row(std::string& out, const std::string& label, const MetricReport& r, const std::vector<int>& taus) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-22s %7.2f", label.c_str(), r.fld.distance);
  out += buf;
  for (int tau : taus) {
    std::snprintf(buf, sizeof buf, "  %7.2f", fmd_of(r, tau));
    out += buf;
  }
  double kmd = std::nan(""), se = std::nan("");
  for (const KmdScore& k : r.kmd)
    if (k.tau == kScoredFrames) kmd = k.result.value, se = k.result.se;
  std::snprintf(buf, sizeof buf, "  %7.2f±%-5.2f  %8.2f  %5.2f  %6.2f  %7.3f", kmd, se, r.tfmd.distance, r.speed_ratio,
                r.static_share, r.implausible_share);
  out += buf;
}

}  // namespace

void validate(const EvalOptions& o) {
  auto fail = [](const std::string& m) { throw std::invalid_argument(m); };
  if (o.horizons.empty()) fail("frames: at least one horizon is needed");
  std::set<int> seen;
  for (int f : o.horizons) {
    if (f < kScoredFrames || f > 100000)
      fail("frames: every horizon must be in [40, 100000] (metrics use the last 40 generated frames), got " + std::to_string(f));
    if (!seen.insert(f).second) fail("frames: horizon " + std::to_string(f) + " is listed twice");
  }
  if (o.stride < 1 || o.stride > 100000) fail("stride must be in [1, 100000], got " + std::to_string(o.stride));
  if (o.samples < 1 || o.samples > 256) fail("samples must be in [1, 256], got " + std::to_string(o.samples));
  if (o.max_references < 0) fail("max-references must be >= 0, got " + std::to_string(o.max_references));
  if (o.drift_references < 0 || o.drift_references > 100000)
    fail("drift-references must be in [0, 100000], got " + std::to_string(o.drift_references));
  if (o.drift_block < 1) fail("drift block must be positive");
  if (o.drift_frames < o.drift_block || o.drift_frames > 100000)
    fail("drift-frames must be in [" + std::to_string(o.drift_block) + ", 100000], got " + std::to_string(o.drift_frames));
}

std::vector<std::size_t> spread_indices(std::size_t n, std::size_t count) {
  std::vector<std::size_t> out;
  if (count >= n) {
    for (std::size_t i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  for (std::size_t k = 0; k < count; ++k) out.push_back(k * n / count);  // strictly increasing as count < n
  return out;
}

std::vector<WindowOrigin> reference_origins(const std::vector<TrackMatrix>& tracks, int length, int stride, int max_count) {
  auto all = window_origins(tracks, length, stride);
  if (all.size() < 2)
    throw std::runtime_error("the test split yields " + std::to_string(all.size()) + " window(s) of " + std::to_string(length) +
                             " frames at stride " + std::to_string(stride) + "; at least 2 are needed (shorter --frames or --stride)");
  if (max_count <= 0 || static_cast<std::size_t>(max_count) >= all.size()) return all;
  std::vector<WindowOrigin> out;
  for (std::size_t i : spread_indices(all.size(), static_cast<std::size_t>(max_count))) out.push_back(all[i]);
  return out;
}

std::vector<TrackMatrix> reference_windows(const std::vector<TrackMatrix>& tracks, int length, int stride, int max_count) {
  std::vector<TrackMatrix> out;
  for (const WindowOrigin& w : reference_origins(tracks, length, stride, max_count))
    out.emplace_back(tracks[w.sequence].middleRows(w.start, length));
  return out;
}

EvalResult evaluate_generator(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                              const std::vector<TrackMatrix>& test, const EvalOptions& o, const GenerateFn& generate) {
  validate(o);
  if (o.max_references == 1) throw std::invalid_argument("max-references must be 0 (all) or at least 2");
  const int F_max = max_horizon(o);
  EvalResult res;
  res.test_windows = static_cast<long>(window_origins(test, F_max + 1, o.stride).size());
  const auto origins = reference_origins(test, F_max + 1, o.stride, o.max_references);
  std::vector<TrackMatrix> refs;
  for (const WindowOrigin& w : origins) refs.emplace_back(test[w.sequence].middleRows(w.start, F_max + 1));
  res.references = static_cast<long>(refs.size());
  const auto drift_idx = spread_indices(refs.size(), static_cast<std::size_t>(o.drift_references));
  std::vector<bool> is_drift(refs.size(), false);
  for (std::size_t i : drift_idx) is_drift[i] = true;

  const auto t0 = Clock::now();
  std::vector<std::vector<TrackMatrix>> gen(refs.size());
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const int frames = is_drift[i] ? std::max(F_max, o.drift_frames) : F_max;
    const Eigen::RowVectorXd reference = refs[i].row(0);
    gen[i] = generate(reference, frames, o.samples, o.seed * 1000003ULL + i);
    if (gen[i].size() != static_cast<std::size_t>(o.samples))
      throw std::runtime_error("the generator returned " + std::to_string(gen[i].size()) + " sequences instead of " +
                               std::to_string(o.samples));
    for (const TrackMatrix& s : gen[i]) {
      if (s.rows() != frames + 1 || s.cols() != kFrameDim)
        throw std::runtime_error("the generator returned a sequence of the wrong shape");
      if (!s.allFinite()) throw std::runtime_error("the model produced non-finite coordinates (reference " + std::to_string(i) + ")");
    }
  }
  res.generation_seconds = seconds_since(t0);

  const auto t1 = Clock::now();
  std::vector<TrackMatrix> sample0, every_sample;
  for (const auto& g : gen) {
    sample0.push_back(g[0]);
    for (const TrackMatrix& s : g) every_sample.emplace_back(s.topRows(F_max + 1));
  }
  for (int F : o.horizons) {
    HorizonResult h;
    h.frames = F;
    const auto real = last_scored(refs, F);
    h.windows = static_cast<long>(real.size());
    h.report = suite.evaluate(real, last_scored(sample0, F), test, last_scored(every_sample, F));
    if (o.samples >= 2) {
      std::vector<std::vector<TrackMatrix>> groups;
      for (const auto& g : gen) {
        std::vector<TrackMatrix> group;
        for (const TrackMatrix& s : g) group.emplace_back(s.topRows(F + 1));
        groups.push_back(std::move(group));
      }
      std::vector<TrackMatrix> real_full;
      for (const TrackMatrix& r : refs) real_full.emplace_back(r.topRows(F + 1));
      h.diversity = diversity(groups, real_full);
    }
    h.anchors = protocol_anchors(suite, train, real, refs, test, every_sample.size());
    res.horizons.push_back(std::move(h));
  }
  if (!drift_idx.empty()) {
    std::vector<TrackMatrix> long_seqs, long_all;
    for (std::size_t i : drift_idx) {
      long_seqs.emplace_back(gen[i][0].middleRows(1, o.drift_frames));
      std::vector<TrackMatrix> own;
      for (const TrackMatrix& s : gen[i]) own.emplace_back(s.middleRows(1, o.drift_frames));
      res.drift_by_reference.push_back({origins[i], suite.implausible_drift(own, o.drift_block, o.drift_frames)});
      long_all.insert(long_all.end(), std::make_move_iterator(own.begin()), std::make_move_iterator(own.end()));
    }
    res.drift = suite.fld_drift(test, long_seqs, o.drift_block, o.drift_frames);
    res.implausible_drift = suite.implausible_drift(long_all, o.drift_block, o.drift_frames);
    res.drift_references = static_cast<long>(long_seqs.size());
    const Eigen::RowVectorXd& mean_shape = suite.plausibility().mean_shape();
    const auto [from, to] = collapse_frames(o.drift_frames);
    std::vector<std::vector<TrackMatrix>> drift_groups;
    for (std::size_t i : drift_idx) drift_groups.push_back(gen[i]);
    if (drift_groups.size() >= 2) res.reference_collapse = reference_collapse(drift_groups, mean_shape, from, to);
    std::vector<std::vector<TrackMatrix>> real_groups;
    for (TrackMatrix& w : cut_windows(train, to, from)) real_groups.push_back({std::move(w)});
    if (real_groups.size() >= 2) res.reference_collapse_real = reference_collapse(real_groups, mean_shape, from, to);
  }
  if (o.anchors) res.anchors = compute_anchors(suite, train, test, AnchorOptions{kScoredFrames, 20, o.drift_frames, o.seed});
  res.metric_seconds = seconds_since(t1);
  return res;
}

EvalResult evaluate_sequences(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                              const std::vector<TrackMatrix>& test, const EvalOptions& o,
                              const std::vector<TrackMatrix>& generated) {
  validate(o);
  if (generated.size() < 2) throw std::invalid_argument("at least 2 generated sequences are needed");
  const Eigen::Index T = generated[0].rows();
  for (const TrackMatrix& s : generated) {
    if (s.rows() != T || s.cols() != kFrameDim) throw std::invalid_argument("generated sequences must all be T x 136");
    if (!s.allFinite()) throw std::invalid_argument("generated sequences contain NaN or Inf");
  }
  const int F_max = max_horizon(o);
  if (F_max > T - 1)
    throw std::invalid_argument("frames: horizon " + std::to_string(F_max) + " needs sequences of " + std::to_string(F_max + 1) +
                                " frames (reference + generated); the file has " + std::to_string(T));
  const auto t1 = Clock::now();
  EvalResult res;
  const auto all_refs = reference_windows(test, F_max + 1, o.stride, o.max_references);
  res.test_windows = static_cast<long>(all_refs.size());
  const std::size_t n = std::min(all_refs.size(), generated.size());
  std::vector<TrackMatrix> refs, gen;
  for (std::size_t i : spread_indices(all_refs.size(), n)) refs.push_back(all_refs[i]);
  gen.assign(generated.begin(), generated.begin() + static_cast<std::ptrdiff_t>(n));
  res.references = static_cast<long>(n);
  for (int F : o.horizons) {
    HorizonResult h;
    h.frames = F;
    const auto real = last_scored(refs, F);
    h.windows = static_cast<long>(n);
    h.report = suite.evaluate(real, last_scored(gen, F), test, last_scored(generated, F));
    h.anchors = protocol_anchors(suite, train, real, refs, test, generated.size());
    res.horizons.push_back(std::move(h));
  }
  const int drift_frames = std::min<int>(static_cast<int>(T - 1), o.drift_frames);
  if (o.drift_references > 0 && drift_frames >= o.drift_block) {
    std::vector<TrackMatrix> long_seqs;
    for (const TrackMatrix& s : generated) long_seqs.emplace_back(s.middleRows(1, drift_frames));
    res.drift = suite.fld_drift(test, long_seqs, o.drift_block, drift_frames);
    res.implausible_drift = suite.implausible_drift(long_seqs, o.drift_block, drift_frames);
    res.drift_references = static_cast<long>(long_seqs.size());
  }
  if (o.anchors) res.anchors = compute_anchors(suite, train, test, AnchorOptions{kScoredFrames, 20, o.drift_frames, o.seed});
  res.metric_seconds = seconds_since(t1);
  return res;
}

std::string to_json(const EvalResult& r, const EvalOptions& o, const EvalSource& s) {
  std::ostringstream j;
  j << "{\n  \"format\": \"suhmo-eval/1\",\n";
  j << "  \"metric_names\": {\n"
       "    \"FLD\": \"Frechet Landmark Distance: landmark-space analogue of FID (PCA of per-frame normalised landmarks), not FID\",\n"
       "    \"FMD_tau\": \"Frechet Motion Distance over tau-frame windows: landmark-space analogue of FVD_tau, not FVD\",\n"
       "    \"t-FMD_40\": \"Frechet distance of 40-frame motion maps: landmark-space analogue of t-FID_40, not t-FID\",\n"
       "    \"speed_ratio\": \"mean landmark speed generated / real\",\n"
       "    \"static_share\": \"share of sequences whose mean speed is below 10% of the real median\",\n"
       "    \"diversity\": \"mean pairwise distance of samples from one reference, and the real windows' spread\",\n"
       "    \"KMD_tau\": \"Kernel Motion Distance: 100 x unbiased MMD^2 (KID construction, cubic polynomial kernel, d = 18) on tau-frame "
       "windows: 16 whitened PCA scores of the velocities divided by the window's RMS speed, plus standardised log RMS speed "
       "and log RMS acceleration; every sample of every reference against every real test window (stride tau/4); KMD_tau_se its standard error\",\n"
       "    \"implausible_share\": \"share of generated frames whose Procrustes-aligned shape is farther from every real train shape "
       "than the 95th percentile of real test frames (real test = 0.05)\",\n"
       "    \"drift\": \"FLD (sample 0) and implausible share (all samples) per 40-frame block of long generations; "
       "by_reference: each drift reference's file, frame and own implausible share per block\"\n  },\n";
  j << "  \"source\": {\"kind\": " << str(s.kind) << ", \"path\": " << str(s.path) << ", \"iteration\": "
    << (s.iteration >= 0 ? std::to_string(s.iteration) : "null") << ", \"model_config\": " << str(s.model_config) << "},\n";
  j << "  \"data\": {\"dir\": " << str(s.data) << ", \"split\": " << str(s.split) << ", \"train_split\": " << str(s.train_split)
    << "},\n";
  j << "  \"protocol\": {\"horizons\": [";
  for (std::size_t i = 0; i < o.horizons.size(); ++i) j << (i ? ", " : "") << o.horizons[i];
  j << "], \"scored_frames\": " << kScoredFrames << ", \"stride\": " << o.stride << ", \"samples\": " << o.samples
    << ", \"seed\": " << o.seed << ", \"references\": " << r.references << ", \"test_windows\": " << r.test_windows
    << ", \"drift_frames\": " << o.drift_frames << ", \"drift_block\": " << o.drift_block
    << ", \"drift_references\": " << r.drift_references << "},\n";
  j << "  \"horizons\": [\n";
  for (std::size_t k = 0; k < r.horizons.size(); ++k) {
    const HorizonResult& h = r.horizons[k];
    j << "    {\n      \"frames\": " << h.frames << ",\n      \"windows\": " << h.windows << ",\n";
    j << "      \"scores\": " << report_json(h.report, "      ") << ",\n";
    j << "      \"diversity\": ";
    if (h.diversity)
      j << "{\"generated\": " << num(h.diversity->generated) << ", \"real\": " << num(h.diversity->real)
        << ", \"ratio\": " << num(h.diversity->ratio) << "}";
    else
      j << "null";
    j << ",\n      \"protocol_anchors\": {";
    for (std::size_t a = 0; a < h.anchors.size(); ++a)
      j << (a ? "," : "") << "\n        " << str(h.anchors[a].name) << ": " << report_json(h.anchors[a].report, "        ");
    j << "\n      }\n    }" << (k + 1 < r.horizons.size() ? "," : "") << "\n";
  }
  j << "  ],\n";
  j << "  \"drift\": {\"block\": " << o.drift_block << ", \"references\": " << r.drift_references
    << ", \"fld\": " << drift_json(r.drift) << ", \"implausible_share\": " << list_json(r.implausible_drift)
    << ", \"reference_collapse\": " << num(r.reference_collapse) << ", \"reference_collapse_real_train\": " << num(r.reference_collapse_real)
    << ", \"by_reference\": " << by_reference_json(r.drift_by_reference, s.tracks) << "},\n";
  j << "  \"anchors\": {";
  for (std::size_t a = 0; a < r.anchors.size(); ++a)
    j << (a ? "," : "") << "\n    " << str(r.anchors[a].name) << ": "
      << report_json(r.anchors[a].report, "    ",
                     "\"drift\": " + drift_json(r.anchors[a].drift) + ",\n      \"implausible_drift\": " +
                         list_json(r.anchors[a].implausible_drift));
  j << "\n  },\n";
  j << "  \"seconds\": {\"generation\": " << num(r.generation_seconds) << ", \"metrics\": " << num(r.metric_seconds) << "}\n}\n";
  return j.str();
}

std::string format_eval(const EvalResult& r, const std::vector<FileRow>& tracks) {
  std::vector<int> taus;
  const MetricReport* any = r.horizons.empty() ? nullptr : &r.horizons.front().report;
  if (any != nullptr)
    for (const FmdScore& f : any->fmd) taus.push_back(f.tau);
  std::string out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-22s %7s", "frames / row", "FLD");
  out += buf;
  for (int tau : taus) {
    std::snprintf(buf, sizeof buf, "  %7s", ("FMD_" + std::to_string(tau)).c_str());
    out += buf;
  }
  out += "  KMD_40 (±se)   t-FMD_40  speed  static  implaus  diversity (gen/real)\n";
  for (const HorizonResult& h : r.horizons) {
    table_row(out, "model @" + std::to_string(h.frames) + " (N=" + std::to_string(h.windows) + ")", h.report, taus);
    if (h.diversity) {
      std::snprintf(buf, sizeof buf, "  %.3f/%.3f = %.2f", h.diversity->generated, h.diversity->real, h.diversity->ratio);
      out += buf;
    }
    out += '\n';
    for (const ProtocolAnchor& a : h.anchors) {
      table_row(out, "  " + a.name, a.report, taus);
      out += '\n';
    }
  }
  if (!r.drift.empty()) {
    std::snprintf(buf, sizeof buf, "FLD drift per 40-frame block (%ld references):", r.drift_references);
    out += buf;
    for (const FrechetResult& d : r.drift) {
      std::snprintf(buf, sizeof buf, " %.2f", d.distance);
      out += buf;
    }
    out += '\n';
  }
  if (!r.implausible_drift.empty()) {
    std::snprintf(buf, sizeof buf, "implausible share per 40-frame block (all samples):");
    out += buf;
    for (double d : r.implausible_drift) {
      std::snprintf(buf, sizeof buf, " %.2f", d);
      out += buf;
    }
    out += '\n';
  }
  if (!r.drift_by_reference.empty()) {
    // The block mean hides which faces fail; the worst few references by their worst block name them.
    std::vector<std::pair<double, std::size_t>> worst;
    for (std::size_t i = 0; i < r.drift_by_reference.size(); ++i) {
      const auto& share = r.drift_by_reference[i].implausible_share;
      worst.emplace_back(share.empty() ? 0.0 : *std::max_element(share.begin(), share.end()), i);
    }
    std::sort(worst.begin(), worst.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    out += "worst drift references (largest block's implausible share):";
    for (std::size_t k = 0; k < std::min<std::size_t>(3, worst.size()); ++k) {
      const FileRow place = window_place(tracks, r.drift_by_reference[worst[k].second].origin);
      std::snprintf(buf, sizeof buf, " %s frame %ld %.2f%s", place.file.c_str(), place.row, worst[k].first,
                    k + 1 < std::min<std::size_t>(3, worst.size()) ? ";" : "");
      out += buf;
    }
    out += '\n';
  }
  if (std::isfinite(r.reference_collapse)) {
    std::snprintf(buf, sizeof buf, "collapse across references (mean cosine of their shape offsets, 1 = all move alike): %.2f (real train windows %.2f)\n",
                  r.reference_collapse, r.reference_collapse_real);
    out += buf;
  }
  if (!r.horizons.empty() && !r.horizons.front().report.kmd.empty()) {
    const KernelDistance& k = r.horizons.front().report.kmd.back().result;
    std::snprintf(buf, sizeof buf, "KMD = 100 x MMD2_u; KMD_%d N: %ld generated vs %ld real windows\n",
                  r.horizons.front().report.kmd.back().tau, k.n, k.m);
    out += buf;
  }
  return out;
}

}  // namespace suhmo::metrics
