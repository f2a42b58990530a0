// Fused neural-network ops whose composite form would be slower or less stable: row softmax,
// layer norm and single-head scaled dot-product attention. Derivations: docs/autograd.md.
#include <cmath>
#include <limits>

#include "autograd/ops.hpp"
#include "autograd/parallel.hpp"

SUHMO_BEGIN
namespace ad {

namespace {
/// Softmax of each row of `s` in place, masking out (to 0) column j > i + offset when causal.
template <class M>
void softmax_rows_inplace(M&& s, bool causal, Index offset) {
  for (Index i = 0; i < s.rows(); ++i) {
    Index live = causal ? std::min<Index>(s.cols(), std::max<Index>(i + offset + 1, 0)) : s.cols();
    auto row = s.row(i);
    if (live == 0) {
      row.setZero();
      continue;
    }
    Real m = row.head(live).maxCoeff();
    row.head(live) = (row.head(live).array() - m).exp();
    row.head(live) /= row.head(live).sum();
    row.tail(s.cols() - live).setZero();
  }
}
}  // namespace

/// y_i = softmax(x_i) over each row (masked entries j > i + offset are 0 when causal).
/// dx_i += y_i * (dy_i - <dy_i, y_i>)   (masked entries get 0 since y = 0 there).   (R,C) -> (R,C).
Var softmax_rows(Var x, bool causal, Index offset) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y = x.val();
  softmax_rows_inplace(y, causal, offset);
  return make_op("softmax_rows", y, {x}, [x](const Node& n) {
    MatMap yv = n.value(), dy = n.gradient();
    for (Index i = 0; i < yv.rows(); ++i) {
      Real dot = yv.row(i).dot(dy.row(i));
      x.grad().row(i).array() += yv.row(i).array() * (dy.row(i).array() - dot);
    }
  });
}
SUHMO_REGISTER_OP("softmax_rows");

/// Per row: mu = mean x, var = mean (x-mu)^2 (biased, as PyTorch), r = 1/sqrt(var + eps),
/// xh = (x - mu) r, y = xh * gain + bias.   x (R,C), gain and bias (1,C).
/// With g = dy * gain:  dx = r (g - mean(g) - xh mean(g xh));  dgain += sum_rows dy xh;  dbias += sum_rows dy.
Var layer_norm(Var x, Var gain, Var bias, Real eps) {
  SUHMO_CHECK_SHAPE(gain.rows() == 1 && gain.cols() == x.cols() && bias.rows() == 1 && bias.cols() == x.cols(), "layer_norm",
              "gain and bias must be (1," + std::to_string(x.cols()) + "), got " + shape_str(gain) + " and " + shape_str(bias));
  const Index R = x.rows(), C = x.cols();
  MatMap y = tape().new_value(R, C);
  MatMap xhat(tape().scratch(R * C), R, C);
  Real* rstd = tape().scratch(R);
  for (Index i = 0; i < R; ++i) {
    Real mu = x.val().row(i).mean();
    xhat.row(i).array() = x.val().row(i).array() - mu;
    Real var = xhat.row(i).squaredNorm() / static_cast<Real>(C);
    rstd[i] = Real(1) / std::sqrt(var + eps);
    xhat.row(i) *= rstd[i];
    y.row(i) = xhat.row(i).cwiseProduct(gain.val().row(0)) + bias.val().row(0);
  }
  return make_op("layer_norm", y, {x, gain, bias}, [x, gain, bias, xhat, rstd](const Node& n) {
    MatMap dy = n.gradient();
    if (gain.requires_grad()) gain.grad() += dy.cwiseProduct(xhat).colwise().sum();
    if (bias.requires_grad()) bias.grad() += dy.colwise().sum();
    if (!x.requires_grad()) return;
    const Real invC = Real(1) / static_cast<Real>(xhat.cols());
    auto g_row = gain.val().row(0).array();
    for (Index i = 0; i < xhat.rows(); ++i) {
      auto g = dy.row(i).array() * g_row;  // expression, no temporary
      Real mean_g = g.sum() * invC;
      Real mean_gx = (g * xhat.row(i).array()).sum() * invC;
      x.grad().row(i).array() += rstd[i] * (g - mean_g - xhat.row(i).array() * mean_gx);
    }
  });
}
SUHMO_REGISTER_OP("layer_norm");

/// For each sequence b (rows b*Tq.. of q, b*Tk.. of k and v):
///   S = Q K^T / sqrt(d),  P = softmax_rows(S) (causal: query t sees keys j <= t + Tk - Tq),  O = P V.
/// dV += P^T dO;  dP = dO V^T;  dS = P * (dP - rowsum(dP * P));  dQ += dS K / sqrt(d);  dK += dS^T Q / sqrt(d).
/// q (B*Tq, d), k (B*Tk, d), v (B*Tk, dv) -> (B*Tq, dv).  P is kept for the backward pass.
Var attention(Var q, Var k, Var v, Index batch, bool causal) {
  SUHMO_CHECK_SHAPE(batch > 0 && q.rows() % batch == 0 && k.rows() % batch == 0, "attention",
              "rows of q " + shape_str(q) + " and k " + shape_str(k) + " must be multiples of the batch " + std::to_string(batch));
  SUHMO_CHECK_SHAPE(q.cols() == k.cols(), "attention", "q " + shape_str(q) + " and k " + shape_str(k) + " need the same width");
  SUHMO_CHECK_SHAPE(k.rows() == v.rows(), "attention", "k " + shape_str(k) + " and v " + shape_str(v) + " need the same rows");
  const Index Tq = q.rows() / batch, Tk = k.rows() / batch, dv = v.cols();
  SUHMO_CHECK_SHAPE(!causal || Tq <= Tk, "attention", "causal attention needs at least as many keys as queries");
  const Real inv_sqrt_d = Real(1) / std::sqrt(static_cast<Real>(q.cols()));
  MatMap out = tape().new_value(batch * Tq, dv);
  Real* probs = tape().scratch(batch * Tq * Tk);
  Real* dscores = tape().scratch(batch * Tq * Tk);  // backward workspace, allocated with the step
  parallel_for(batch, batch * Tq * Tk * q.cols() > 100000, [&](Index b) {
    MatMap P(probs + b * Tq * Tk, Tq, Tk);
    P.noalias() = inv_sqrt_d * q.val().middleRows(b * Tq, Tq) * k.val().middleRows(b * Tk, Tk).transpose();
    softmax_rows_inplace(P, causal, Tk - Tq);
    out.middleRows(b * Tq, Tq).noalias() = P * v.val().middleRows(b * Tk, Tk);
  });
  return make_op("attention", out, {q, k, v}, [q, k, v, batch, Tq, Tk, probs, dscores, inv_sqrt_d](const Node& n) {
    MatMap dout = n.gradient();
    parallel_for(batch, batch * Tq * Tk * q.cols() > 100000, [&](Index b) {
      MatMap P(probs + b * Tq * Tk, Tq, Tk);
      auto dO = dout.middleRows(b * Tq, Tq);
      if (v.requires_grad()) v.grad().middleRows(b * Tk, Tk).noalias() += P.transpose() * dO;
      if (!q.requires_grad() && !k.requires_grad()) return;
      MatMap dS(dscores + b * Tq * Tk, Tq, Tk);
      dS.noalias() = dO * v.val().middleRows(b * Tk, Tk).transpose();  // dP, turned into dS in place
      for (Index i = 0; i < Tq; ++i) {
        Real dot = dS.row(i).dot(P.row(i));
        dS.row(i).array() = P.row(i).array() * (dS.row(i).array() - dot);
      }
      if (q.requires_grad()) q.grad().middleRows(b * Tq, Tq).noalias() += inv_sqrt_d * dS * k.val().middleRows(b * Tk, Tk);
      if (k.requires_grad()) k.grad().middleRows(b * Tk, Tk).noalias() += inv_sqrt_d * dS.transpose() * q.val().middleRows(b * Tq, Tq);
    });
  });
}
SUHMO_REGISTER_OP("attention");

}  // namespace ad
SUHMO_END
