// Validation scoring of training snapshots: a small, fast version of the eval protocol
// (evaluation.hpp) on a held-out *validation* split, for choosing which snapshot a run keeps.
//
// Construction (once per run): the metric suite is fitted on the real train tracks and the
// plausibility threshold calibrated on the validation tracks (their frames' 95th percentile
// distance to the train bank, so real validation motion scores 5 % by construction). References
// are validation windows of horizon + 1 frames cut at `stride` whose first frame is itself
// plausible (a real frame beyond the threshold would make a perfect model look implausible),
// `references` of them evenly spread; `drift_references` of those (evenly spread) are also
// generated out to `drift_frames`. Apart from them, the rare faces: per validation track, the
// window whose first frame lies farthest from the train bank, and the `rare_references` farthest
// of those, generated out to `drift_frames` too. Everything is deterministic given the options.
//
// score(generate), per snapshot:
//   implausible_blocks     implausible share of every `block`-frame block of generated frames
//                          1..drift_frames (all samples of the drift references), and its max
//   kmd40                  KMD_40 of generated frames 1..horizon of every sample (40-frame windows
//                          at stride 10) against every 40-frame validation window (stride 10)
//   fmd40                  FMD_40 of frames 1..40 of sample 0 against the references' real frames
//                          1..40 (paired, as in eval; small N, so biased: reported, not ranked on)
//   speed_ratio_40/_80     mean speed of generated frames 1..40 / 41..80 (all samples) over the
//                          real pace: frames 1..40 / 41..80 of every train window (horizon + 1
//                          frames at `stride`), or with speed_against_train off of the reference
//                          windows. A generator cannot know a person's pace from one pose, so the
//                          pace to meet is people's, and a few validation windows of a few people
//                          estimate it badly (docs/training.md).
//   static_share           near-static share of generated frames 41..80 (all samples)
//   diversity_80           diversity ratio (motion_stats.hpp) of the samples' frames 0..80
//   reference_collapse     collapse across references (motion_stats.hpp) of the drift references'
//                          generations over their second half, as eval reports it for the test
//                          split: whether G moves every face to one expression. Reported, not in
//                          the rule (NaN with fewer than 2 drift references).
//   rare_implausible       implausible share of the rare faces' generations, frames 1..drift_frames:
//                          whether G leaves a rare expression or head turn, as people do within a
//                          second or two (their own frames 1..horizon: rare_real_implausible()).
//                          Reported, not in the rule: from the few validation people, every
//                          configuration measured holds such a face (docs/training.md), so a rule
//                          on it would reject every snapshot and rank on nothing else.
//
// Selection rule (SelectionRule, documented in docs/metrics.md): a snapshot is *rejected* when
// its face stops being a face (max block implausible share more than 0.10 above the share of the
// real continuations of the same drift references: with a validation split of a few people, one
// reference near the threshold is a large part of the drift set, and a generator that keeps
// every reference's shape would score that reference's share, not 0.05), when it
// moves at the wrong pace (speed ratio at 40 or 80 outside [0.7, 1.3]), or when its samples are
// identical (diversity ratio at 80 below 0.1). Admitted snapshots rank by KMD_40 (lower is
// better). selection_score is KMD_40 for admitted snapshots and KMD_40 + 1e6 for rejected ones,
// so sorting by it (ascending) puts every admitted snapshot first and still orders the rejected
// ones if a run has nothing better.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "metrics/evaluation.hpp"
#include "metrics/kernel.hpp"
#include "metrics/suite.hpp"

namespace suhmo::metrics {

struct SelectionRule {
  double implausible_margin = 0.10;  ///< over the real continuations' implausible share
  double min_speed_ratio = 0.7;
  double max_speed_ratio = 1.3;
  double min_diversity = 0.1;
  double rejected_penalty = 1e6;  ///< added to KMD_40 in selection_score
};

struct ValidationOptions {
  int references = 24;       ///< validation windows used as references, evenly spread
  int samples = 4;           ///< sequences per reference (diversity needs >= 2; training: --validation-samples)
  int horizon = 80;          ///< frames generated per reference (>= 80: speed ratio and diversity at 80)
  int stride = 20;           ///< between candidate validation windows
  int drift_references = 8;  ///< of the references, also generated to drift_frames
  int rare_references = 3;   ///< rare faces (one per track at most), scored apart from the references
  int drift_frames = 400;
  int block = 40;
  std::uint64_t seed = 1;
  bool speed_against_train = true;  ///< the speed ratio's real pace (training: --speed-against-train)
  SelectionRule rule;
};

struct ValidationScore {
  std::vector<double> implausible_blocks;  ///< per block of the drift generations
  double max_block_implausible = 0;
  double rare_implausible = 0;             ///< of the rare faces' generations (0 without any)
  double reference_collapse = std::numeric_limits<double>::quiet_NaN();  ///< of the drift references
  KernelDistance kmd40;                    ///< x SuiteConfig::kernel.scale
  double fmd40 = 0;
  double speed_ratio_40 = 0, speed_ratio_80 = 0;
  double static_share = 0;
  double diversity_80 = 0;
  bool admitted = false;
  std::string rejected_because;            ///< empty when admitted; else which rule, with the value
  double selection_score = 0;              ///< lower is better (see the file comment)
  double seconds = 0;                      ///< generation + metrics
};

class ValidationScorer {
 public:
  /// Fits the suite on `train`, calibrates plausibility on `validation`, picks the references.
  /// Throws std::invalid_argument on bad options and std::runtime_error when the validation
  /// tracks give fewer than 2 windows of horizon + 1 frames.
  ValidationScorer(const std::vector<TrackMatrix>& train, const std::vector<TrackMatrix>& validation,
                   const ValidationOptions& options = {}, const SuiteConfig& config = {});

  /// Generates from every reference (same GenerateFn contract as evaluate_generator) and scores.
  ValidationScore score(const GenerateFn& generate) const;

  /// Applies the selection rule to already computed metrics (fills admitted, rejected_because,
  /// selection_score).
  void apply_rule(ValidationScore& s) const;

  /// True when a should be preferred to b (a.selection_score < b.selection_score).
  static bool better(const ValidationScore& a, const ValidationScore& b) { return a.selection_score < b.selection_score; }

  /// One CSV line per snapshot (no newline): the columns of csv_header(), blocks joined by ';'.
  static std::string csv_header();
  static std::string csv_row(const ValidationScore& s);

  const MetricSuite& suite() const { return suite_; }
  const std::vector<TrackMatrix>& references() const { return refs_; }  ///< windows, row 0 = reference
  const std::vector<TrackMatrix>& rare_references() const { return rare_refs_; }  ///< windows, row 0 = the rare face
  /// Implausible share of the real frames 1..horizon of the rare faces' windows.
  double rare_real_implausible() const { return rare_real_implausible_; }
  /// Implausible share of the real frames 1..horizon of the drift references' windows: the
  /// share the rule's implausibility bar is relative to.
  double real_implausible() const { return real_implausible_; }
  /// The real pace the speed ratios divide by: mean speed of real frames 1..40 and 41..80.
  double real_pace_40() const { return real_pace_40_; }
  double real_pace_80() const { return real_pace_80_; }
  const ValidationOptions& options() const { return options_; }

 private:
  ValidationOptions options_;
  MetricSuite suite_;
  std::vector<TrackMatrix> validation_;
  std::vector<TrackMatrix> refs_, rare_refs_;
  std::vector<bool> is_drift_;
  double real_implausible_ = 0, rare_real_implausible_ = 0;
  double real_pace_40_ = 0, real_pace_80_ = 0;
};

}  // namespace suhmo::metrics
