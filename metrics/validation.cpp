// Validation scoring of training snapshots (see validation.hpp).
#include "metrics/validation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "metrics/motion_stats.hpp"

namespace suhmo::metrics {
namespace {

std::vector<TrackMatrix> rows_of(const std::vector<TrackMatrix>& seqs, int first, int count) {
  std::vector<TrackMatrix> out;
  out.reserve(seqs.size());
  for (const TrackMatrix& s : seqs) out.emplace_back(s.middleRows(first, count));
  return out;
}

double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

ValidationScorer::ValidationScorer(const std::vector<TrackMatrix>& train, const std::vector<TrackMatrix>& validation,
                                   const ValidationOptions& o, const SuiteConfig& config)
    : options_(o), validation_(validation) {
  auto fail = [](const std::string& m) { throw std::invalid_argument("validation scorer: " + m); };
  if (o.references < 2) fail("references must be >= 2");
  if (o.samples < 2) fail("samples must be >= 2 (diversity)");
  if (o.horizon < 2 * kScoredFrames) fail("horizon must be >= 80");
  if (o.stride < 1) fail("stride must be positive");
  if (o.drift_references < 1 || o.drift_references > o.references) fail("drift_references must be in [1, references]");
  if (o.rare_references < 0) fail("rare_references must be >= 0");
  if (o.block < 1 || o.drift_frames < o.block) fail("drift_frames must be >= block >= 1");
  if (validation.empty()) fail("no validation tracks");
  suite_ = MetricSuite::fit(train, validation, config);
  // References start from faces the yardstick itself calls faces: a real frame beyond the
  // threshold (5 % of them) would make even a perfect model look implausible from frame 1 on.
  std::vector<TrackMatrix> candidates;
  for (TrackMatrix& w : cut_windows(validation, o.horizon + 1, o.stride))
    if (suite_.plausibility().distances(TrackMatrix(w.topRows(1)))(0) <= suite_.plausibility().threshold())
      candidates.push_back(std::move(w));
  if (candidates.size() < 2)
    throw std::runtime_error("validation scorer: the validation tracks give " + std::to_string(candidates.size()) +
                             " usable window(s) of " + std::to_string(o.horizon + 1) + " frames; at least 2 are needed");
  refs_.clear();
  for (std::size_t i : spread_indices(candidates.size(), static_cast<std::size_t>(o.references))) refs_.push_back(candidates[i]);
  is_drift_.assign(refs_.size(), false);
  for (std::size_t i : spread_indices(refs_.size(), static_cast<std::size_t>(o.drift_references))) is_drift_[i] = true;
  // Rare faces apart: the evenly spread references start from typical frames, and a generator
  // that cannot leave a rare expression or head turn (held for 400 frames) fails only from such
  // a start. Per track, the window start whose frame lies farthest from the train bank; the
  // farthest `rare_references` of these, whatever the threshold says of them.
  std::vector<std::pair<double, TrackMatrix>> farthest;
  for (const TrackMatrix& track : validation) {
    const Eigen::Index starts = track.rows() - o.horizon;
    if (starts < 1) continue;
    Eigen::Index start = 0;
    const double distance = suite_.plausibility().distances(TrackMatrix(track.topRows(starts))).maxCoeff(&start);
    farthest.emplace_back(distance, track.middleRows(start, o.horizon + 1));
  }
  std::stable_sort(farthest.begin(), farthest.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  rare_refs_.clear();
  for (std::size_t k = 0; k < farthest.size() && k < static_cast<std::size_t>(o.rare_references); ++k)
    rare_refs_.push_back(std::move(farthest[k].second));
  std::vector<TrackMatrix> rare_continuations;
  for (const TrackMatrix& w : rare_refs_) rare_continuations.emplace_back(w.middleRows(1, o.horizon));
  rare_real_implausible_ = rare_continuations.empty() ? 0.0 : suite_.plausibility().implausible_share(rare_continuations);
  std::vector<TrackMatrix> real_continuations;
  for (std::size_t i = 0; i < refs_.size(); ++i)
    if (is_drift_[i]) real_continuations.emplace_back(refs_[i].middleRows(1, o.horizon));
  real_implausible_ = suite_.plausibility().implausible_share(real_continuations);
  std::vector<TrackMatrix> train_windows;
  if (o.speed_against_train) train_windows = cut_windows(train, o.horizon + 1, o.stride);
  const std::vector<TrackMatrix>& paced = o.speed_against_train ? train_windows : refs_;
  if (paced.empty()) fail("the train tracks give no window of " + std::to_string(o.horizon + 1) + " frames to measure the real pace on");
  real_pace_40_ = mean_speed(rows_of(paced, 1, kScoredFrames));
  real_pace_80_ = mean_speed(rows_of(paced, kScoredFrames + 1, kScoredFrames));
}

void ValidationScorer::apply_rule(ValidationScore& s) const {
  const SelectionRule& r = options_.rule;
  s.rejected_because.clear();
  const double implausible_bar = real_implausible_ + r.implausible_margin;
  if (!(s.max_block_implausible <= implausible_bar))
    s.rejected_because = "implausible share " + fmt("%.3f", s.max_block_implausible) + " > " + fmt("%.3f", implausible_bar) +
                         " (real continuations " + fmt("%.3f", real_implausible_) + " + " + fmt("%.2f", r.implausible_margin) + ")";
  else if (!(s.speed_ratio_40 >= r.min_speed_ratio && s.speed_ratio_40 <= r.max_speed_ratio))
    s.rejected_because = "speed ratio at 40 " + fmt("%.2f", s.speed_ratio_40) + " outside [" + fmt("%.2f", r.min_speed_ratio) +
                         ", " + fmt("%.2f", r.max_speed_ratio) + "]";
  else if (!(s.speed_ratio_80 >= r.min_speed_ratio && s.speed_ratio_80 <= r.max_speed_ratio))
    s.rejected_because = "speed ratio at 80 " + fmt("%.2f", s.speed_ratio_80) + " outside [" + fmt("%.2f", r.min_speed_ratio) +
                         ", " + fmt("%.2f", r.max_speed_ratio) + "]";
  else if (!(s.diversity_80 >= r.min_diversity))
    s.rejected_because = "diversity ratio at 80 " + fmt("%.3f", s.diversity_80) + " < " + fmt("%.2f", r.min_diversity);
  s.admitted = s.rejected_because.empty();
  s.selection_score = s.kmd40.value + (s.admitted ? 0.0 : r.rejected_penalty);
}

ValidationScore ValidationScorer::score(const GenerateFn& generate) const {
  const auto t0 = std::chrono::steady_clock::now();
  const ValidationOptions& o = options_;
  const int H = o.horizon;
  // Reference i's samples, checked; i numbers the rare faces after the others (its seed).
  auto generate_checked = [&](const TrackMatrix& window, int frames, std::size_t i) {
    std::vector<TrackMatrix> samples = generate(window.row(0), frames, o.samples, o.seed * 1000003ULL + i);
    if (samples.size() != static_cast<std::size_t>(o.samples))
      throw std::runtime_error("validation: the generator returned " + std::to_string(samples.size()) + " sequences instead of " +
                               std::to_string(o.samples));
    for (const TrackMatrix& s : samples)
      if (s.rows() != frames + 1 || s.cols() != kFrameDim) throw std::runtime_error("validation: a generated sequence has the wrong shape");
    return samples;
  };
  std::vector<std::vector<TrackMatrix>> gen(refs_.size());
  for (std::size_t i = 0; i < refs_.size(); ++i) gen[i] = generate_checked(refs_[i], is_drift_[i] ? std::max(H, o.drift_frames) : H, i);
  std::vector<TrackMatrix> rare_long;
  for (std::size_t i = 0; i < rare_refs_.size(); ++i)
    for (const TrackMatrix& s : generate_checked(rare_refs_[i], o.drift_frames, refs_.size() + i)) rare_long.emplace_back(s.middleRows(1, o.drift_frames));

  ValidationScore v;
  // A snapshot that produces NaN or Inf is as bad as it gets; score it without touching the metrics.
  bool finite = true;
  for (const auto& g : gen)
    for (const TrackMatrix& s : g) finite = finite && s.allFinite();
  for (const TrackMatrix& s : rare_long) finite = finite && s.allFinite();
  if (!finite) {
    v.max_block_implausible = 1.0;
    v.rare_implausible = 1.0;
    v.kmd40.value = std::numeric_limits<double>::infinity();
    v.rejected_because = "non-finite coordinates";
    v.admitted = false;
    v.selection_score = std::numeric_limits<double>::infinity();
    v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return v;
  }

  std::vector<TrackMatrix> all_1_40, all_41_80, all_1_H, sample0_1_40, drift_long;
  std::vector<std::vector<TrackMatrix>> groups;
  for (std::size_t i = 0; i < gen.size(); ++i) {
    std::vector<TrackMatrix> group;
    for (const TrackMatrix& s : gen[i]) {
      all_1_40.emplace_back(s.middleRows(1, kScoredFrames));
      all_41_80.emplace_back(s.middleRows(kScoredFrames + 1, kScoredFrames));
      all_1_H.emplace_back(s.middleRows(1, H));
      group.emplace_back(s.topRows(2 * kScoredFrames + 1));
      if (is_drift_[i]) drift_long.emplace_back(s.middleRows(1, o.drift_frames));
    }
    sample0_1_40.emplace_back(gen[i][0].middleRows(1, kScoredFrames));
    groups.push_back(std::move(group));
  }
  // The generations are not needed past this point: the drift references' move into their groups.
  std::vector<std::vector<TrackMatrix>> drift_groups;
  for (std::size_t i = 0; i < gen.size(); ++i)
    if (is_drift_[i]) drift_groups.push_back(std::move(gen[i]));
  if (drift_groups.size() >= 2) {
    const FrameRange r = collapse_frames(o.drift_frames);
    v.reference_collapse = reference_collapse(drift_groups, suite_.plausibility().mean_shape(), r.from, r.to);
  }
  const auto real_1_40 = rows_of(refs_, 1, kScoredFrames);
  const auto real_41_80 = rows_of(refs_, kScoredFrames + 1, kScoredFrames);

  v.implausible_blocks = suite_.implausible_drift(drift_long, o.block, o.drift_frames);
  v.max_block_implausible = v.implausible_blocks.empty() ? 0.0 : *std::max_element(v.implausible_blocks.begin(), v.implausible_blocks.end());
  // The whole 400 frames, not the worst block: leaving a rare face takes people part of the first
  // block too (their own continuations are implausible in some of its frames), so what tells a
  // generator that leaves it from one that holds it is the rest.
  if (!rare_long.empty()) v.rare_implausible = suite_.plausibility().implausible_share(rare_long);

  // KMD_40 at stride 10 on both sides: every sample and every real window count.
  const KmdScore k = suite_.kmd(validation_, all_1_H, kScoredFrames);
  v.kmd40 = k.result;
  const MetricReport r40 = suite_.evaluate(real_1_40, sample0_1_40);
  for (const FmdScore& f : r40.fmd)
    if (f.tau == kScoredFrames) v.fmd40 = f.result.distance;
  v.speed_ratio_40 = ratio(mean_speed(all_1_40), real_pace_40_);
  v.speed_ratio_80 = ratio(mean_speed(all_41_80), real_pace_80_);
  v.static_share = static_share(all_41_80, static_threshold(real_41_80, suite_.config().static_fraction));
  std::vector<TrackMatrix> real_0_80;
  for (const TrackMatrix& w : refs_) real_0_80.emplace_back(w.topRows(2 * kScoredFrames + 1));
  v.diversity_80 = diversity(groups, real_0_80).ratio;
  apply_rule(v);
  v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return v;
}

std::string ValidationScorer::csv_header() {
  return "selection_score,admitted,rejected_because,max_block_implausible,rare_implausible,reference_collapse,KMD_40,KMD_40_se,FMD_40,speed_ratio_40,"
         "speed_ratio_80,static_share,diversity_80,implausible_blocks,seconds";
}

std::string ValidationScorer::csv_row(const ValidationScore& s) {
  std::string blocks;
  for (std::size_t i = 0; i < s.implausible_blocks.size(); ++i) blocks += (i ? ";" : "") + fmt("%.4f", s.implausible_blocks[i]);
  std::string why = s.rejected_because;
  std::replace(why.begin(), why.end(), ',', ';');
  return fmt("%.6g", s.selection_score) + "," + (s.admitted ? "1" : "0") + "," + why + "," + fmt("%.4f", s.max_block_implausible) +
         "," + fmt("%.4f", s.rare_implausible) + "," + fmt("%.4f", s.reference_collapse) + "," + fmt("%.6g", s.kmd40.value) + "," + fmt("%.6g", s.kmd40.se) + "," + fmt("%.6g", s.fmd40) + "," +
         fmt("%.4f", s.speed_ratio_40) + "," + fmt("%.4f", s.speed_ratio_80) + "," + fmt("%.4f", s.static_share) + "," +
         fmt("%.4f", s.diversity_80) + "," + blocks + "," + fmt("%.3f", s.seconds);
}

}  // namespace suhmo::metrics
