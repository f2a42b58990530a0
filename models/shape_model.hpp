// The shape model of the pose + expression output space (ModelConfig::output_space): 2-D
// similarity alignment of landmark shapes and the expression basis measured on training tracks.
//
// A frame x (136 = 68 x (x, y)) is written x = e^s R(θ) (S + E c) + t, with
//   S    the reference's own shape: centred, unit RMS radius, rotation relative to the train mean
//        shape removed (shape_in_pose_frame());
//   E    (136, K) the leading principal directions of aligned train shapes' deviations from
//        their own track's mean shape, each scaled by its standard deviation, so that the
//        coefficients c are in units of the data's spread (c_k ~ 1 at one standard deviation);
//   s, θ, t  log RMS radius, in-plane rotation relative to the mean shape, centroid.
// Identity (the differences between tracks' mean shapes) is outside E's span by construction.
//
// Alignment of a centred unit shape z to a template m (both 136, points (x_i, y_i)): the rotation
// minimising |R(θ) m − z|² is θ = atan2(Σ (m_x z_y − m_y z_x), Σ (m_x z_x + m_y z_y)).
#pragma once

#include <vector>

#include "autograd/real.hpp"
#include "data/landmarks.hpp"

SUHMO_BEGIN
namespace models {

/// The similarity pose of a shape: x = e^log_scale R(angle) u + (tx, ty) for its unit shape u.
struct ShapePose {
  double log_scale = 0, angle = 0, tx = 0, ty = 0;
};

/// The pose of `shape` (1 x 136) against a centred unit `template_shape`: centroid, log RMS radius
/// about it, and the rotation that maps the template onto the shape's centred unit form.
ShapePose pose_of(const Eigen::RowVectorXd& shape, const Eigen::RowVectorXd& template_shape);
/// R(−θ) (x − t) / e^s: the shape in the frame of `pose` (centred, unit RMS, unrotated).
Eigen::RowVectorXd shape_in_pose_frame(const Eigen::RowVectorXd& shape, const ShapePose& pose);
/// e^s R(θ) u + t.
Eigen::RowVectorXd shape_from_pose_frame(const Eigen::RowVectorXd& unit_shape, const ShapePose& pose);

struct ShapeModel {
  Eigen::RowVectorXd mean_shape;  ///< (1, 136): the train mean shape, centred, unit RMS radius
  Eigen::MatrixXd basis;          ///< (136, K): principal directions times their standard deviation
  double explained = 0;           ///< share of the within-track shape variance the K directions hold
  /// Within-track standard deviations of the log-scale and the rotation (radians) of the frames
  /// against the mean shape: the spread the decoder's pose bound is measured in.
  double log_scale_spread = 0, angle_spread = 0;
  /// (1, K): the RMS over tracks of their own mean shape's coefficients, in within-track standard
  /// deviations: how much of each direction is identity rather than expression (about 2 on the
  /// bundled train tracks, so one frame's coefficients are mostly its person's).
  Eigen::RowVectorXd identity_spread;
};

/// The coefficients c of E c nearest to `deviation` (136, a unit shape minus the mean shape):
/// c_k = E_k · d / |E_k|², exact since E's columns are orthogonal.
Eigen::RowVectorXd expression_coefficients(const Eigen::RowVectorXd& deviation, const Eigen::MatrixXd& basis);

/// The range of each coefficient over the training frames: row 0 the `quantile`, row 1 the
/// 1 − `quantile` quantile (2, K) of expression_coefficients(aligned frame − mean shape) over every
/// `frame_stride`-th frame of `tracks` and of their mirrored copies (the frames the model was
/// estimated on). Identity is in these coefficients too: a face is judged against the faces of
/// the data, whoever's they are.
Eigen::MatrixXd coefficient_range(const std::vector<TrackMatrix>& tracks, const ShapeModel& model, double quantile,
                                  int frame_stride = 2);

/// The share of a frame's coefficients expected to be its momentary expression rather than its
/// person's mean shape: with identity m ~ N(0, B²) and expression w ~ N(0, 1) per direction,
/// E[w | m + w = g] = g / (1 + B²). Returns 1 / (1 + identity_spread²), elementwise.
Eigen::RowVectorXd expression_share(const ShapeModel& model);

/// Generalised Procrustes mean of all frames (every `frame_stride`-th), with mirrored copies of
/// every track (training mirrors windows), and the K leading principal directions of the aligned
/// frames' deviations from their own track's mean. Tracks in any units (pixels or normalised).
ShapeModel estimate_shape_model(const std::vector<TrackMatrix>& tracks, int modes, int frame_stride = 2);

/// Fits pose and expression coefficients to a frame, for a reference shape S and basis E (the
/// decoder's inverse): t = centroid; then a few rounds of (similarity of S + E c onto x; c = least
/// squares of E c = R(−θ)(x − t)/e^s − S). Exact (to rounding) for frames inside the model.
struct PoseExpression {
  ShapePose pose;
  Eigen::VectorXd coefficients;  ///< (K)
};
PoseExpression fit_pose_expression(const Eigen::RowVectorXd& frame, const Eigen::RowVectorXd& reference_shape,
                                   const Eigen::MatrixXd& basis, int rounds = 4);

/// The RMS per-frame step of each pose + expression coordinate [log-scale, angle, t_x, t_y, c_1..c_K]
/// over `windows` (each frame fitted with fit_pose_expression against its window's first frame as
/// the reference, as G sees a reference), the unit of G's steps with ModelConfig::scaled_steps.
/// Every entry is positive: a coordinate that never moves gets a thousandth of the largest.
Eigen::RowVectorXd pose_expression_step_spread(const std::vector<TrackMatrix>& windows, const Eigen::RowVectorXd& mean_shape,
                                               const Eigen::MatrixXd& basis);

}  // namespace models
SUHMO_END
