// The evaluation protocol of `suhmo eval` (paper §4.1-4.3), library-side so it can be
// tested without a model: a generator is anything that turns one reference pose into sequences.
//
// Protocol (one run of `evaluate_generator`):
//  1. The MetricSuite is fitted on the real *train* split (done by the caller, see MetricSuite::fit).
//  2. References: the real *test* tracks are cut into windows of L = max(horizons) + 1 frames at a
//     fixed stride (default 20). Window i gives one reference pose, its frame 0, and the real
//     continuation frames 1..L-1. Same number of references as real windows, by construction.
//  3. Generation: `samples` sequences of max(horizons) frames from every reference (each with its
//     own transformed partner, that is the generator's business; the seed differs per reference).
//     The first `drift_references` references (evenly spread over the test windows) are generated
//     out to `drift_frames` frames instead.
//  4. For every horizon F: the LAST 40 generated frames (F-39..F) of sample 0 of each reference
//     are compared with the real frames F-39..F of the same test windows: N generated vs N real
//     40-frame sequences. All metrics are in landmark space (see suite.hpp): FLD (analogue of
//     FID), FMD_tau (analogue of FVD_tau), t-FMD_40 (analogue of t-FID_40), with the speed ratio
//     and the share of near-static sequences.
//  5. Diversity at horizon F: the `samples` sequences of one reference (frames 0..F) form a group;
//     compared with the real spread of the test windows' frames 0..F (motion_stats.hpp).
//  6. Drift: FLD of each 40-frame block of generated frames 1..drift_frames of sample 0 of the
//     drift references against all frames of the test tracks (MetricSuite::fld_drift), and the
//     implausible share of each block over all samples of the drift references, and whether
//     the drift references all move the same way (reference_collapse, motion_stats.hpp). Each
//     drift reference's own implausible share per block is kept too, so a failing block can be
//     traced to the faces that make it.
//     KMD_tau (kernel.hpp) has no small-sample bias and so uses more data: the last 40 frames of
//     EVERY sample against every tau-frame window of the whole test tracks (stride tau/4). The
//     implausible share counts every frame of those last 40 frames of every sample.
//  7. Protocol anchors, scored exactly like a model (same real set, same N), so their numbers
//     are directly comparable with the model's:
//       real-train        N real 40-frame train windows (evenly picked; N x samples for KMD): the floor
//       static-reference  each reference repeated 40 times: what a model that never moves gets
//       slowed-train      real train windows played at 0.5x (slowed_anchor): a model that moves
//                         like real motion but too slowly, as the L2-only baseline does
//     compute_anchors (anchors.hpp) is reported too; it uses all test windows and so a different N.
//
// Generated output and real tracks are both in pixels of their source frames and go through the
// same per-sequence metric normalisation (features.hpp), so no other rescaling is needed.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <limits>
#include <vector>

#include "metrics/anchors.hpp"
#include "metrics/motion_stats.hpp"
#include "metrics/suite.hpp"

namespace suhmo::metrics {

constexpr int kScoredFrames = 40;  // metrics look at the last 40 generated frames (paper Table 1)

struct EvalOptions {
  std::vector<int> horizons{40, 80};  ///< generated frames after the reference, each >= 40
  int stride = 20;                    ///< between consecutive test windows
  int samples = 4;                    ///< sequences per reference (diversity needs >= 2)
  int max_references = 0;             ///< 0 = every test window; else an evenly spread subset
  int drift_references = 16;          ///< 0 = no drift curve
  int drift_frames = 400;
  int drift_block = 40;
  std::uint64_t seed = 1;
  bool anchors = true;                ///< also run compute_anchors (about 90 s of CPU on the shared data: 9 anchors, KMD and plausibility on each)
};

/// Throws std::invalid_argument naming the option when a value is out of range.
void validate(const EvalOptions& options);

/// `frames` frames after `reference` (1 x 136, pixels), `samples` sequences, each (frames + 1) x 136
/// with row 0 the reference, in the reference's pixel coordinates.
using GenerateFn = std::function<std::vector<TrackMatrix>(const Eigen::RowVectorXd& reference, int frames, int samples,
                                                          std::uint64_t seed)>;

struct ProtocolAnchor {
  std::string name;
  MetricReport report;
  long windows = 0;
};

struct HorizonResult {
  int frames = 0;
  long windows = 0;  ///< N: generated = real 40-frame sequences
  MetricReport report;
  std::optional<Diversity> diversity;  ///< absent with one sample or for --generated files
  std::vector<ProtocolAnchor> anchors;
};

/// One drift reference's own curve, so a bad block can be traced to the faces that make it:
/// where its window starts in the scored split, and its samples' implausible share per block.
struct DriftReference {
  WindowOrigin origin;
  std::vector<double> implausible_share;
};

struct EvalResult {
  long references = 0;        ///< test windows used as references
  long test_windows = 0;      ///< test windows available before any subsetting
  std::vector<HorizonResult> horizons;
  std::vector<FrechetResult> drift;   ///< FLD per block, sample 0 of the drift references
  std::vector<double> implausible_drift;  ///< implausible share per block, all samples of the drift references
  long drift_references = 0;
  std::vector<DriftReference> drift_by_reference;  ///< in drift-reference order (model sources only)
  /// reference_collapse over the second half of the drift generations (all samples), and the
  /// same for real windows of that length cut from the train tracks, each window its own
  /// reference (NaN when there are too few of either).
  double reference_collapse = std::numeric_limits<double>::quiet_NaN();
  double reference_collapse_real = std::numeric_limits<double>::quiet_NaN();
  std::vector<AnchorRow> anchors;  ///< compute_anchors on train/test (empty when disabled)
  double generation_seconds = 0, metric_seconds = 0;
};

/// The origins of the windows of `length` frames at `stride` cut from `tracks`, thinned to
/// `max_count` evenly spread ones when max_count > 0. Throws std::runtime_error if fewer than 2.
std::vector<WindowOrigin> reference_origins(const std::vector<TrackMatrix>& tracks, int length, int stride, int max_count);

/// The windows reference_origins points at.
std::vector<TrackMatrix> reference_windows(const std::vector<TrackMatrix>& tracks, int length, int stride, int max_count);

/// `count` indices spread evenly over [0, n) (all of them when count >= n), in increasing order.
std::vector<std::size_t> spread_indices(std::size_t n, std::size_t count);

/// Runs the whole protocol (see the file comment) with a fitted suite.
EvalResult evaluate_generator(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                              const std::vector<TrackMatrix>& test, const EvalOptions& options, const GenerateFn& generate);

/// Scores already generated sequences (all of the same length T, row 0 the reference frame):
/// each horizon F <= T-1 compares frames F-39..F of the first n sequences with the real frames
/// F-39..F of n test windows, n = min(#sequences, #test windows) (windows evenly picked). Drift
/// covers frames 1..min(T-1, drift_frames) of every sequence. No diversity (no grouping known).
EvalResult evaluate_sequences(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                              const std::vector<TrackMatrix>& test, const EvalOptions& options,
                              const std::vector<TrackMatrix>& generated);

/// A row of a data file: where a track of the scored split starts, or where a window of it does.
struct FileRow {
  std::string file;
  long row = 0;
};

/// What the JSON says about the scored source (model or file).
struct EvalSource {
  std::string kind;            ///< "model" or "generated"
  std::string path;
  std::string model_config;    ///< key=value lines (model only)
  long long iteration = -1;    ///< training iterations of the checkpoint (model only)
  std::string data, split, train_split;
  std::vector<FileRow> tracks;  ///< where each track of the scored split starts, in load order (empty: named by index)
};

/// The result as a JSON document: metric names (with the paper metric each is an analogue of),
/// options, source, per-horizon scores, diversity, drift, protocol anchors and compute_anchors.
std::string to_json(const EvalResult& result, const EvalOptions& options, const EvalSource& source);

/// A plain-text table: one row per horizon and protocol anchor, then the drift curve and the
/// three worst drift references, named from `tracks` (the scored split's files; else track indices).
std::string format_eval(const EvalResult& result, const std::vector<FileRow>& tracks = {});

}  // namespace suhmo::metrics
