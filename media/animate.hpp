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
// Limits (docs/media.md): a triangle whose destination orientation flips (large rotations, lips
// crossing) folds, and the warp is then no longer one-to-one there (`folded_triangles` counts
// them); nothing is synthesised (the mouth interior, teeth, the far side of a turned head); hair,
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

class FaceMeshWarp {
 public:
  /// `photo`: the still image; `reference136`: its landmarks in its pixels (finite);
  /// `extent`: every destination landmark the warp will be asked for (the fixed border rectangle
  /// must enclose them; points outside it are still warped but clamp at the edge).
  FaceMeshWarp(Image photo, std::span<const double> reference136, std::span<const Point2> extent = {});

  /// The photo warped so the reference landmarks move to `frame136` (same size as the photo).
  Image warp(std::span<const double> frame136) const;
  /// Triangles whose orientation flips (or degenerates) at `frame136`: where the warp folds.
  int folded_triangles(std::span<const double> frame136) const;

  const Image& photo() const { return photo_; }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  /// The 76 control points of the reference: 68 landmarks then the 8 border points.
  const std::vector<Point2>& reference_points() const { return reference_; }

 private:
  std::vector<Point2> destination(std::span<const double> frame136) const;
  Image photo_;
  std::vector<Point2> reference_, border_;
  std::vector<Triangle> triangles_;
};

struct PhotoAnimationOptions {
  int max_side = 512;          ///< panels are the photo resized so its longer side is at most this (0: keep)
  bool frame_counter = true;   ///< "t/T" in the top-left corner
  bool draw_landmarks = false; ///< overlay the driving landmarks (debugging)
};

/// Composes an animation: one panel per sample, side by side. `tracks`: samples x T x 136 in the
/// photo's pixels, all with the same T >= 1; `reference136`: the photo's landmarks.
class PhotoAnimation {
 public:
  PhotoAnimation(const Image& photo, std::span<const double> reference136, const std::vector<TrackMatrix>& tracks,
                 PhotoAnimationOptions options = {});

  int samples() const { return static_cast<int>(tracks_.size()); }
  int frames() const { return static_cast<int>(tracks_.front().rows()); }
  int panel_width() const { return warp_.photo().width(); }
  int panel_height() const { return warp_.photo().height(); }
  double scale() const { return scale_; }  ///< panel pixels per photo pixel

  Image frame(int t) const;
  /// Maximum over samples and frames of folded_triangles (0 = the warp stayed one-to-one).
  int max_folded_triangles() const;

 private:
  std::vector<TrackMatrix> tracks_;  // in panel pixels
  PhotoAnimationOptions opt_;
  double scale_ = 1;
  FaceMeshWarp warp_;
};

struct PhotoAnimationReport {
  int frames = 0, width = 0, height = 0;
  int max_folded_triangles = 0;
};

/// Writes the animation as a looping GIF at `fps` (atomic: temp + rename).
PhotoAnimationReport write_photo_animation_gif(const std::string& path, const PhotoAnimation& animation, double fps);

}  // namespace suhmo::media
