// suhmo eval: scores a trained model (or a file of generated sequences) with the landmark-space
// metrics under the paper's protocol (metrics/evaluation.hpp): suite fitted on the train split,
// one reference per test window, the transformed partner, the last 40 generated frames against
// the real test windows (FLD, FMD_tau, KMD_tau, t-FMD_40, implausible share), plus diversity,
// drift and anchors. Prints a table, optionally writes JSON.
// Nothing is cached on disk.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "apps/cli_files.hpp"
#include "apps/run_dir.hpp"
#include "io/atomic_file.hpp"
#include "data/dataset.hpp"
#include "data/npy.hpp"
#include "metrics/evaluation.hpp"
#include "models/animator.hpp"

namespace suhmo::cli {
namespace {

namespace fs = std::filesystem;

std::vector<int> parse_horizons(const std::string& text) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size()) throw UsageError("--frames must be a comma-separated list of integers, got '" + text + "'");
    out.push_back(v);
  }
  if (out.empty()) throw UsageError("--frames must list at least one horizon");
  return out;
}

/// A split's tracks; `files`, when given, gets each track's file and the file row where it starts
/// (a file cut at a long gap gives several tracks), so the per-reference drift can name the face.
std::vector<TrackMatrix> load_split(const std::string& dir, const std::string& split,
                                    std::vector<metrics::FileRow>* files = nullptr) {
  std::vector<TrackMatrix> out;
  for (const Track& t : data::load_dataset(dir, split)) {
    out.push_back(t.frames);
    if (files != nullptr) files->push_back({t.file, t.start_frame});
  }
  if (out.empty()) throw std::runtime_error(dir + ": split '" + split + "' has no tracks");
  return out;
}

/// [S,T,68,2] or [S,T,136] -> S sequences of T x 136.
std::vector<TrackMatrix> read_generated(const std::string& path) {
  data::NpyArray a = data::read_npy(path);
  const auto& s = a.shape;
  const bool ok = (s.size() == 4 && s[2] == 68 && s[3] == 2) || (s.size() == 3 && s[2] == 136);
  if (!ok) throw std::runtime_error(path + " (--generated): expected [samples, frames, 68, 2] or [samples, frames, 136]");
  const std::size_t S = s[0], T = s[1];
  if (S < 2) throw std::runtime_error(path + " (--generated): at least 2 sequences are needed, got " + std::to_string(S));
  if (T < 41) throw std::runtime_error(path + " (--generated): sequences need at least 41 frames (reference + 40), got " + std::to_string(T));
  std::vector<TrackMatrix> out(S, TrackMatrix(static_cast<Eigen::Index>(T), kFrameDim));
  for (std::size_t k = 0; k < S; ++k)
    for (std::size_t t = 0; t < T; ++t)
      for (int i = 0; i < kFrameDim; ++i) {
        const double v = a.data[(k * T + t) * kFrameDim + static_cast<std::size_t>(i)];
        if (!std::isfinite(v))
          throw std::runtime_error(path + " (--generated): sequence " + std::to_string(k) + " frame " + std::to_string(t) + " is not finite");
        out[k](static_cast<Eigen::Index>(t), i) = v;
      }
  return out;
}

int run_eval(int argc, char** argv) {
  cxxopts::Options opts(argv[0],
                        "Score a trained model (or generated sequences) with the landmark-space metrics FLD / FMD_tau / KMD_tau / t-FMD_40\n"
                        "and the implausible share\n"
                        "(analogues of FID / FVD_tau / t-FID_40, not those metrics) under the paper's single-reference protocol.");
  // clang-format off
  opts.add_options()
    ("model", "run directory (or checkpoint file) of a trained model", cxxopts::value<std::string>())
    ("generated", "score these sequences instead: .npy [samples, frames, 68, 2], frame 0 = reference, pixels", cxxopts::value<std::string>())
    ("checkpoint", kCheckpointHelp, cxxopts::value<std::string>())
    ("data", "dataset folder with a manifest (train split fits the metrics, --split is scored against); default: the run's own "
             "dataset (a --model run directory trained on a folder), else the bundled real data, here " + describe_default_data(),
     cxxopts::value<std::string>())
    ("split", "real split to compare with", cxxopts::value<std::string>()->default_value("test"))
    ("train-split", "split the metric suite (PCA bases) is fitted on", cxxopts::value<std::string>()->default_value("train"))
    ("frames", "generated horizons, comma-separated, each >= 40 (default 40,80; --generated: frames in the file - 1)", cxxopts::value<std::string>())
    ("samples", "sequences per reference (diversity needs >= 2)", cxxopts::value<int>()->default_value("4"))
    ("stride", "frames between consecutive test windows", cxxopts::value<int>()->default_value("20"))
    ("max-references", "use at most this many test windows, evenly spread (0 = all)", cxxopts::value<int>()->default_value("0"))
    ("drift-references", "references generated out to --drift-frames for the drift curve (0 = none)", cxxopts::value<int>()->default_value("16"))
    ("drift-frames", "length of the drift generations", cxxopts::value<int>()->default_value("400"))
    ("no-anchors", "skip the anchor table (compute_anchors, about 90 s of CPU on the shared data)")
    ("seed", "random seed (partner transforms, anchors)", cxxopts::value<unsigned long long>()->default_value("1"))
    ("threads", "OpenMP threads (0 = default)", cxxopts::value<int>()->default_value("0"))
    ("json", "write the results as JSON to this file", cxxopts::value<std::string>())
    ("h,help", "show this help");
  // clang-format on
  auto a = parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  const bool from_model = a.count("model") > 0, from_file = a.count("generated") > 0;
  if (from_model == from_file) throw UsageError("give exactly one of --model RUNDIR or --generated FILE.npy");
  if (a.count("checkpoint") && !from_model) throw UsageError("--checkpoint selects a checkpoint of --model; it does not apply to --generated");
  if (a.count("samples") && !from_model)
    throw UsageError("--samples is the number of sequences --model generates; --generated is scored on the sequences it holds");
  std::string data_dir, data_origin = "--data";
  if (a.count("data")) {
    data_dir = a["data"].as<std::string>();
    if (data_dir == kSyntheticData)
      throw UsageError("--data synthetic: eval needs a dataset folder; the synthetic data of a run is RUNDIR/synth-data");
  } else if (from_model && !run_data_dir(a["model"].as<std::string>()).empty()) {
    data_dir = run_data_dir(a["model"].as<std::string>());
    data_origin = "the run's dataset";
  } else {
    const DataLocation d = default_data();
    data_dir = d.path, data_origin = d.origin;
  }
  if (!fs::is_directory(data_dir)) throw UsageError("--data " + data_dir + " is not a directory");
  if (!fs::exists(data_dir + "/manifest.csv"))
    throw UsageError("--data " + data_dir + " has no manifest.csv: train and test splits are needed");
  const std::string split = a["split"].as<std::string>(), train_split = a["train-split"].as<std::string>();
  if (split.empty() || split == "all" || train_split.empty() || train_split == "all")
    throw UsageError("--split and --train-split must name one split each");
  if (split == train_split) throw UsageError("--split and --train-split are both '" + split + "': score on held-out data");

  metrics::EvalOptions o;
  if (a.count("frames")) o.horizons = parse_horizons(a["frames"].as<std::string>());
  o.samples = a["samples"].as<int>();
  o.stride = a["stride"].as<int>();
  o.max_references = a["max-references"].as<int>();
  o.drift_references = a["drift-references"].as<int>();
  o.drift_frames = a["drift-frames"].as<int>();
  o.seed = a["seed"].as<unsigned long long>();
  o.anchors = !a.count("no-anchors");
  require_range("samples", o.samples, 1, 256);
  require_range("stride", o.stride, 1, 100000);
  require_range("max-references", o.max_references, 0, 1000000);
  if (o.max_references == 1) throw UsageError("--max-references must be 0 (all) or at least 2");
  require_range("drift-references", o.drift_references, 0, 100000);
  require_range("drift-frames", o.drift_frames, 40, 100000);
  set_threads(a["threads"].as<int>());
  std::string json_path;
  if (a.count("json")) {
    json_path = a["json"].as<std::string>();
    const fs::path parent = fs::path(json_path).parent_path();
    if (json_path.empty() || fs::is_directory(json_path)) throw UsageError("--json needs a file path, got '" + json_path + "'");
    if (!parent.empty() && !fs::is_directory(parent)) throw UsageError("--json: directory " + parent.string() + " does not exist");
  }
  require_files({{"--json", json_path}}, {{"--generated", from_file ? a["generated"].as<std::string>() : ""}});

  auto validate_options = [&] {
    try {
      metrics::validate(o);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--") + e.what());
    }
  };
  metrics::EvalSource source;
  source.data = data_dir, source.split = split, source.train_split = train_split;
  std::vector<TrackMatrix> generated;
  models::LoadedGenerator g;
  ResolvedCheckpoint chosen;
  if (from_file) {
    source.kind = "generated";
    source.path = a["generated"].as<std::string>();
    generated = read_generated(source.path);
    const int available = static_cast<int>(generated[0].rows()) - 1;
    if (!a.count("frames")) o.horizons = {available};
    validate_options();
    for (int f : o.horizons)
      if (f > available)
        throw UsageError("--frames " + std::to_string(f) + " needs sequences of " + std::to_string(f + 1) + " frames; " +
                         source.path + " has " + std::to_string(available + 1));
  } else {
    validate_options();
    source.kind = "model";
    source.path = a["model"].as<std::string>();
    chosen = resolve_checkpoint(source.path, a.count("checkpoint") ? a["checkpoint"].as<std::string>() : "");
    g = models::load_generator(chosen.file);
    source.model_config = g.config.to_text();
    source.iteration = checkpoint_iteration(chosen.file);
  }

  const auto t0 = std::chrono::steady_clock::now();
  const auto train = load_split(data_dir, train_split);
  const auto test = load_split(data_dir, split, &source.tracks);
  // The plausibility threshold is the 95th percentile of the scored split's own real frames.
  const metrics::MetricSuite suite = metrics::MetricSuite::fit(train, test);
  const double fit_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  metrics::EvalResult r;
  if (from_file) {
    r = metrics::evaluate_sequences(suite, train, test, o, generated);
  } else {
    metrics::GenerateFn generate = [&](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t seed) {
      models::AnimatorOptions ao;
      ao.samples = samples;
      ao.seed = seed;
      return models::animate(*g.generator, ref, frames, ao);
    };
    r = metrics::evaluate_generator(suite, train, test, o, generate);
  }

  std::printf("suhmo eval: %s %s vs %s [%s] (metric suite fitted on [%s] in %.1fs)\n"
              "landmark-space metrics: FLD ~ FID, FMD_tau ~ FVD_tau, t-FMD_40 ~ t-FID_40 (analogues, not comparable with the paper's numbers)\n",
              source.kind.c_str(), source.path.c_str(), data_dir.c_str(), split.c_str(), train_split.c_str(), fit_seconds);
  std::printf("data: %s (%s)\n", data_dir.c_str(), data_origin.c_str());
  if (source.iteration >= 0)
    std::printf("model: %s, %lld iterations, checkpoint %s: %s\n", models::to_string(g.config.variant), source.iteration,
                chosen.description.c_str(), chosen.file.c_str());
  std::printf("%ld references (%ld test windows), %d sample(s) each, last %d frames scored\n", r.references, r.test_windows,
              o.samples, metrics::kScoredFrames);
  std::printf("%s", metrics::format_eval(r, source.tracks).c_str());
  if (!r.anchors.empty())
    std::printf("anchors (compute_anchors: transformed train windows vs all test windows):\n%s"
                "the same, each metric divided by the real row's:\n%s",
                metrics::format_anchors(r.anchors).c_str(), metrics::format_anchor_ratios(r.anchors).c_str());
  std::printf("generation %.1fs, metrics %.1fs\n", r.generation_seconds, r.metric_seconds);
  if (!json_path.empty()) {
    io::write_file_atomic(json_path, metrics::to_json(r, o, source));
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}

}  // namespace

SUHMO_COMMAND("eval", "score a model or generated sequences with the landmark-space metrics (paper protocol)", run_eval);

}  // namespace suhmo::cli
