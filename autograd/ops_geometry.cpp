// Geometric ops on batches of 2-D point sets, each row x0,y0,x1,y1,... (the landmark layout).
#include <cmath>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

/// A similarity transform per row: for row b with pose (s, θ, t_x, t_y) = pose.row(b) and every
/// point (X, Y) of points.row(b),
///   u = e^s (cos θ X − sin θ Y),  w = e^s (sin θ X + cos θ Y),  y = (u + t_x, w + t_y).
/// points (B, 2N), pose (B, 4) [log-scale, angle (radians), t_x, t_y] -> (B, 2N).
/// With (g_x, g_y) the output gradient of a point:
///   dX += e^s (cos θ g_x + sin θ g_y),  dY += e^s (−sin θ g_x + cos θ g_y)  (the transposed map),
///   ds += Σ (g_x u + g_y w),  dθ += Σ (g_y u − g_x w),  dt_x += Σ g_x,  dt_y += Σ g_y  (sums over points).
Var similarity_transform(Var points, Var pose) {
  SUHMO_CHECK_SHAPE(points.cols() % 2 == 0 && pose.cols() == 4 && pose.rows() == points.rows(), "similarity_transform",
                    "needs points (B,2N) and a pose (B,4), got " + shape_str(points) + " and " + shape_str(pose));
  const Index B = points.rows(), N = points.cols() / 2;
  MatMap y = tape().new_value(B, points.cols());
  for (Index b = 0; b < B; ++b) {
    const Real e = std::exp(pose.val()(b, 0)), c = e * std::cos(pose.val()(b, 1)), s = e * std::sin(pose.val()(b, 1));
    for (Index i = 0; i < N; ++i) {
      const Real X = points.val()(b, 2 * i), Y = points.val()(b, 2 * i + 1);
      y(b, 2 * i) = c * X - s * Y + pose.val()(b, 2);
      y(b, 2 * i + 1) = s * X + c * Y + pose.val()(b, 3);
    }
  }
  return make_op("similarity_transform", y, {points, pose}, [points, pose](const Node& n) {
    const Index B = points.rows(), N = points.cols() / 2;
    ConstMatMap g(n.grad, B, points.cols()), out(n.val, B, points.cols());
    for (Index b = 0; b < B; ++b) {
      const Real e = std::exp(pose.val()(b, 0)), c = e * std::cos(pose.val()(b, 1)), s = e * std::sin(pose.val()(b, 1));
      const Real tx = pose.val()(b, 2), ty = pose.val()(b, 3);
      Real ds = 0, dtheta = 0, dtx = 0, dty = 0;
      for (Index i = 0; i < N; ++i) {
        const Real gx = g(b, 2 * i), gy = g(b, 2 * i + 1);
        const Real u = out(b, 2 * i) - tx, w = out(b, 2 * i + 1) - ty;
        if (points.requires_grad()) {
          points.grad()(b, 2 * i) += c * gx + s * gy;
          points.grad()(b, 2 * i + 1) += -s * gx + c * gy;
        }
        ds += gx * u + gy * w;
        dtheta += gy * u - gx * w;
        dtx += gx;
        dty += gy;
      }
      if (pose.requires_grad()) {
        pose.grad()(b, 0) += ds;
        pose.grad()(b, 1) += dtheta;
        pose.grad()(b, 2) += dtx;
        pose.grad()(b, 3) += dty;
      }
    }
  });
}
SUHMO_REGISTER_OP("similarity_transform");

}  // namespace ad
SUHMO_END
