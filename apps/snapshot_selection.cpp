#include "apps/snapshot_selection.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "apps/run_dir.hpp"
#include "autograd/tape.hpp"
#include "io/atomic_file.hpp"
#include "metrics/evaluation.hpp"
#include "models/animator.hpp"

namespace suhmo::cli {

namespace fs = std::filesystem;

namespace {

std::vector<TrackMatrix> frames_of(const std::vector<Track>& tracks) {
  std::vector<TrackMatrix> out;
  for (const Track& t : tracks) out.push_back(t.frames);
  return out;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) throw std::runtime_error("cannot read " + path);
  return ss.str();
}

std::int64_t checkpoint_iteration(const std::string& file) {
  const nn::Checkpoint c = nn::load_checkpoint(file);
  const auto it = c.extra.find("iteration");
  return it == c.extra.end() ? -1 : std::atoll(it->second.c_str());
}

}  // namespace

SnapshotScorer make_snapshot_scorer(const RunData& data) {
  // Fitted once: the suite's PCA bases on the training tracks, references from the validation
  // tracks. Generation seeds come from the options, never from the trainer.
  auto train = std::make_shared<const std::vector<TrackMatrix>>(frames_of(data.train));
  auto validation = std::make_shared<const std::vector<TrackMatrix>>(frames_of(data.validation));
  auto suite = std::make_shared<const metrics::MetricSuite>(metrics::MetricSuite::fit(*train));
  metrics::EvalOptions o;
  o.horizons = {40, 80};
  o.samples = 4;
  o.max_references = 24;
  o.drift_references = 8;
  o.drift_frames = 400;
  o.anchors = false;
  o.seed = 1;
  metrics::reference_windows(*validation, 81, o.stride, o.max_references);  // fewer than 2 windows: fail now, not at the first snapshot
  return [train, validation, suite, o](models::Generator& g) {
    const metrics::GenerateFn generate = [&g](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t seed) {
      models::AnimatorOptions ao;
      ao.samples = samples;
      ao.seed = seed;
      return models::animate(g, ref, frames, ao);
    };
    const metrics::EvalResult r = metrics::evaluate_generator(*suite, *train, *validation, o, generate);
    metrics::SnapshotScore s;
    const auto fmd40 = [](const metrics::MetricReport& m) {
      for (const metrics::FmdScore& f : m.fmd)
        if (f.tau == 40) return f.result.distance;
      return std::nan("");
    };
    const metrics::HorizonResult& h40 = r.horizons.at(0);
    const metrics::HorizonResult& h80 = r.horizons.at(1);
    s.metrics.emplace_back("fmd_40", fmd40(h80.report));
    s.metrics.emplace_back("fld_80", h80.report.fld.distance);
    s.metrics.emplace_back("speed_ratio_40", h40.report.speed_ratio);
    s.metrics.emplace_back("speed_ratio_80", h80.report.speed_ratio);
    s.metrics.emplace_back("static_share_80", h80.report.static_share);
    s.metrics.emplace_back("diversity_80", h80.diversity ? h80.diversity->ratio : std::nan(""));
    double worst_drift = 0;
    for (std::size_t b = 0; b < r.drift.size(); ++b) {
      s.metrics.emplace_back("drift_fld_" + std::to_string((b + 1) * 40), r.drift[b].distance);
      worst_drift = std::max(worst_drift, r.drift[b].distance);
    }
    const bool admitted = h40.report.speed_ratio >= 0.7 && h40.report.speed_ratio <= 1.3 && h80.report.speed_ratio >= 0.7 &&
                          h80.report.speed_ratio <= 1.3 && h80.diversity && h80.diversity->ratio >= 0.1;
    s.metrics.emplace_back("admitted", admitted ? 1 : 0);
    s.selection = fmd40(h80.report) + (admitted ? 0 : 1e6);
    if (!admitted) s.note = "speed ratio outside [0.7, 1.3] or diversity below 0.1";
    return s;
  };
}

SnapshotSelection::SnapshotSelection(std::string run, SnapshotScorer scorer, std::int64_t resumed_iteration)
    : run_(std::move(run)), scorer_(std::move(scorer)), log_(validation_path(run_), resumed_iteration) {
  // A kill between writing a row and copying its snapshot, or a resume from before the best
  // snapshot, can leave RUNDIR/best out of line with the rows kept: the rows decide.
  const std::string best_file = checkpoint_path(best_path(run_));
  std::error_code ec;
  if (!log_.best_iteration()) {
    fs::remove(best_file, ec);
    return;
  }
  if (!fs::exists(best_file) || checkpoint_iteration(best_file) != *log_.best_iteration()) copy_to_best(*log_.best_iteration());
}

void SnapshotSelection::copy_to_best(std::int64_t iteration) const {
  const std::string from = checkpoint_path(snapshot_path(run_, iteration));
  std::error_code ec;
  fs::create_directories(best_path(run_), ec);
  if (ec) throw std::runtime_error("cannot create " + best_path(run_) + ": " + ec.message());
  io::write_file_atomic(checkpoint_path(best_path(run_)), read_bytes(from));
}

void SnapshotSelection::score(models::Trainer& trainer, std::int64_t iteration, bool quiet) {
  const auto t0 = std::chrono::steady_clock::now();
  metrics::SnapshotScore s;
  {
    ad::NoGrad no_grad;
    s = scorer_(trainer.averaged_generator());
  }
  const bool best = log_.add(iteration, s);
  if (best) copy_to_best(iteration);
  if (!quiet) {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("validation at iteration %lld: selection score %.4g (%.1fs, %s)%s%s\n", static_cast<long long>(iteration), s.selection,
                seconds, validation_path(run_).c_str(), best ? "; the best so far, copied to " : "", best ? best_path(run_).c_str() : "");
    std::fflush(stdout);
  }
}

}  // namespace suhmo::cli
