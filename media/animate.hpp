// Animating a still photo with landmark motion (`suhmo animate`): the photo is warped, frame by
// frame, so its face follows a generated 68-point track. Precision-independent (no model code):
// the command generates the track with SUHMo and hands it here.
//
// The warp is piecewise affine over ONE mesh: the Delaunay triangulation of the reference
// landmarks plus 8 fixed border points, built once and reused for every frame (media/warp.hpp's
// PiecewiseAffineWarp re-triangulates the destination each time, so edges may flip between
// frames and the texture between face and border "pops"; a fixed mesh moves continuously).
// Every destination triangle maps back to its reference triangle; pixels are sampled bilinearly.
// The border rectangle encloses the photo and every landmark of every frame, so the photo's edge
// stays put and everything between it and the face stretches smoothly.
//
// Folds: a triangle whose destination orientation flips (large rotations, lips crossing) would
// tear the picture. warp() prevents it: the vertices of every triangle that would flip (or
// shrink below kMinAreaRatio of its reference area) are pulled, step by step, towards where a
// rigid motion of the whole face (the least-squares similarity from the reference landmarks to
// the frame's) would put them, and if that is not enough towards the reference, until no
// triangle flips; the border points never move. FoldReport says how many triangles the
// requested motion folded, how many fold after the correction (0 by construction) and how far
// points were moved. Other limits (docs/media.md): nothing is synthesised (the mouth interior, teeth, the far side of a turned head); hair,
// neck and background follow the face only through that smooth stretch.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "raster/image.hpp"
#include "raster/raster.hpp"
#include "media/warp.hpp"

namespace suhmo::media {

/// What the fold prevention did to one frame.
struct FoldReport {
  int requested_folds = 0;  ///< triangles the requested motion flips (or degenerates)
  int folds = 0;            ///< triangles flipped in the warp actually drawn (0 unless prevention is off)
  int moved_points = 0;     ///< landmarks moved away from the requested motion to prevent folds
  double max_shift = 0;     ///< the largest such move, in pixels of the warped image
};

class FaceMeshWarp {
 public:
  /// A triangle counts as folding below this fraction of its reference area (keeps slivers out).
  static constexpr double kMinAreaRatio = 0.02;

  /// `photo`: the still image; `reference136`: its landmarks in its pixels (finite);
  /// `extent`: every destination landmark the warp will be asked for (the fixed border rectangle
  /// must enclose them; points outside it are still warped but clamp at the edge).
  FaceMeshWarp(Image photo, std::span<const double> reference136, std::span<const Point2> extent = {});

  /// The photo warped so the reference landmarks move to `frame136` (same size as the photo),
  /// with folds prevented (see above) unless `prevent_folds` is false; `report` is filled if given.
  Image warp(std::span<const double> frame136, bool prevent_folds = true, FoldReport* report = nullptr) const;
  /// Triangles whose orientation flips (or degenerates) at `frame136`: where the uncorrected warp folds.
  int folded_triangles(std::span<const double> frame136) const;
  /// All 76 destination points of `frame136` after fold prevention.
  std::vector<Point2> fold_free_destination(std::span<const double> frame136, FoldReport* report = nullptr) const;

  const Image& photo() const { return photo_; }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  /// The 76 control points of the reference: 68 landmarks then the 8 border points.
  const std::vector<Point2>& reference_points() const { return reference_; }

 private:
  std::vector<Point2> destination(std::span<const double> frame136) const;
  int count_folds(const std::vector<Point2>& d, double min_area_ratio, std::vector<unsigned char>* offending) const;
  Image warp_points(const std::vector<Point2>& dst) const;
  Image photo_;
  std::vector<Point2> reference_, border_;
  std::vector<Triangle> triangles_;
  std::vector<double> reference_area_;  // per triangle, twice its signed area (> 0)
};

struct PhotoAnimationOptions {
  int max_side = 512;          ///< panels are the photo resized so its longer side is at most this (0: keep)
  bool frame_counter = true;   ///< "t/T" in the top-left corner
  bool draw_landmarks = false; ///< overlay the driving landmarks (the photo's own on the still panel)
  bool compare = false;        ///< a first panel with the still photo, then the animated ones
  bool prevent_folds = true;   ///< FaceMeshWarp's fold prevention (off: the plain warp, for comparison)
};

/// Composes an animation: one panel per sample, side by side (after the still photo with
/// `compare`). `tracks`: samples x T x 136 in the photo's pixels, all with the same T >= 1;
/// `reference136`: the photo's landmarks.
class PhotoAnimation {
 public:
  PhotoAnimation(const Image& photo, std::span<const double> reference136, const std::vector<TrackMatrix>& tracks,
                 PhotoAnimationOptions options = {});

  int samples() const { return static_cast<int>(tracks_.size()); }
  int panels() const { return samples() + (opt_.compare ? 1 : 0); }
  int width() const { return panel_width() * panels(); }
  int height() const { return panel_height(); }
  int frames() const { return static_cast<int>(tracks_.front().rows()); }
  int panel_width() const { return warp_.photo().width(); }
  int panel_height() const { return warp_.photo().height(); }
  double scale() const { return scale_; }  ///< panel pixels per photo pixel

  /// Frame t (0 = the photo itself); `folds`, if given, gets one FoldReport per sample.
  Image frame(int t, std::vector<FoldReport>* folds = nullptr) const;
  /// The fold prevention's report for frame t, one per sample, without drawing it.
  std::vector<FoldReport> folds(int t) const;
  /// One sample's warped panel at frame t (with the landmarks if asked for, no counter).
  Image panel(int sample, int t, FoldReport* folds = nullptr) const;
  /// A contact strip: samples as rows, frames 0, k, 2k, ... as columns (k from
  /// contact_sheet_stride for at most `max_columns`), each cell labelled with its frame number.
  Image strip(int max_columns = 8) const;
  /// The still photo panel at panel size (what frame 0 of every sample shows).
  const Image& still() const { return warp_.photo(); }

 private:
  std::vector<TrackMatrix> tracks_;  // in panel pixels
  PhotoAnimationOptions opt_;
  double scale_ = 1;
  FaceMeshWarp warp_;
};

}  // namespace suhmo::media
