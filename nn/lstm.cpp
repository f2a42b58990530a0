#include "nn/lstm.hpp"

#include <cmath>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace nn {

namespace {
using Strided = Eigen::Map<const Mat, 0, Eigen::OuterStride<>>;
using StridedMut = Eigen::Map<Mat, 0, Eigen::OuterStride<>>;

Real sigmoid(Real x) { return Real(1) / (Real(1) + std::exp(-x)); }
}  // namespace

Var lstm_cell(Var x_proj, Var state, Var w_hh) {
  const Index B = state.rows(), H = w_hh.cols();
  ad::check_shape(state.cols() == 2 * H && w_hh.rows() == 4 * H, "lstm_cell",
                  "state " + ad::shape_str(state) + " must be (B,2H) and W_hh " + ad::shape_str(w_hh) + " (4H,H)");
  ad::check_shape(x_proj.rows() == B && x_proj.cols() == 4 * H, "lstm_cell",
                  "input projection " + ad::shape_str(x_proj) + " must be " + ad::shape_str(B, 4 * H));
  ad::Tape& tp = ad::tape();
  MatMap out = tp.new_value(B, 2 * H);
  MatMap act(tp.scratch(B * 4 * H), B, 4 * H);  // gate activations [i f g o], kept for backward
  MatMap tanh_c(tp.scratch(B * H), B, H);
  Strided h_prev(state.val().data(), B, H, Eigen::OuterStride<>(2 * H));
  Strided c_prev(state.val().data() + H, B, H, Eigen::OuterStride<>(2 * H));

  act = x_proj.val();
  act.noalias() += h_prev * w_hh.val().transpose();
  for (Index b = 0; b < B; ++b) {
    Real* a = act.row(b).data();
    Real* h = out.row(b).data();
    Real* c = h + H;
    const Real* cp = c_prev.row(b).data();
    for (Index j = 0; j < H; ++j) {
      Real i = sigmoid(a[j]), f = sigmoid(a[H + j]), g = std::tanh(a[2 * H + j]), o = sigmoid(a[3 * H + j]);
      a[j] = i, a[H + j] = f, a[2 * H + j] = g, a[3 * H + j] = o;
      c[j] = f * cp[j] + i * g;
      tanh_c(b, j) = std::tanh(c[j]);
      h[j] = o * tanh_c(b, j);
    }
  }
  Real* dgates = tp.scratch(B * 4 * H);  // backward workspace, allocated with the step
  return ad::make_op("lstm_cell", out, {x_proj, state, w_hh}, [x_proj, state, w_hh, act, tanh_c, dgates](const ad::Node& n) {
    const Index B = act.rows(), H = act.cols() / 4;
    MatMap dg(dgates, B, 4 * H);
    Strided c_prev(state.val().data() + H, B, H, Eigen::OuterStride<>(2 * H));
    for (Index b = 0; b < B; ++b) {
      const Real* a = act.row(b).data();
      const Real* dh = n.grad + b * 2 * H;
      const Real* dc_out = dh + H;
      Real* d = dg.row(b).data();
      for (Index j = 0; j < H; ++j) {
        Real i = a[j], f = a[H + j], g = a[2 * H + j], o = a[3 * H + j], tc = tanh_c(b, j);
        Real dc = dc_out[j] + dh[j] * o * (Real(1) - tc * tc);
        d[j] = dc * g * i * (Real(1) - i);
        d[H + j] = dc * c_prev(b, j) * f * (Real(1) - f);
        d[2 * H + j] = dc * i * (Real(1) - g * g);
        d[3 * H + j] = dh[j] * tc * o * (Real(1) - o);
      }
    }
    if (x_proj.requires_grad()) x_proj.grad() += dg;
    if (w_hh.requires_grad()) {
      Strided h_prev(state.val().data(), B, H, Eigen::OuterStride<>(2 * H));
      w_hh.grad().noalias() += dg.transpose() * h_prev;
    }
    if (state.requires_grad()) {
      StridedMut dh_prev(state.grad().data(), B, H, Eigen::OuterStride<>(2 * H));
      StridedMut dc_prev(state.grad().data() + H, B, H, Eigen::OuterStride<>(2 * H));
      dh_prev.noalias() += dg * w_hh.val();
      for (Index b = 0; b < B; ++b) {
        const Real* dh = n.grad + b * 2 * H;
        for (Index j = 0; j < H; ++j) {
          Real dc = dh[H + j] + dh[j] * act(b, 3 * H + j) * (Real(1) - tanh_c(b, j) * tanh_c(b, j));
          dc_prev(b, j) += dc * act(b, H + j);
        }
      }
    }
  });
}
SUHMO_REGISTER_OP("lstm_cell");

Var lstm_hidden(Var state) { return ad::slice_cols(state, 0, state.cols() / 2); }

LSTM::LSTM(ParamStore& store, const std::string& name, Index input, Index hidden, Rng& rng)
    : Module(store, name), input_(input), hidden_(hidden) {
  w_ih_ = add_param("weight_ih", 4 * hidden, input);
  w_hh_ = add_param("weight_hh", 4 * hidden, hidden);
  b_ih_ = add_param("bias_ih", 1, 4 * hidden);
  b_hh_ = add_param("bias_hh", 1, 4 * hidden);
  const Real bound = Real(1) / std::sqrt(static_cast<Real>(hidden));
  for (Parameter p : {w_ih_, w_hh_, b_ih_, b_hh_}) fill_uniform(p.value(), bound, rng);
}

Var LSTM::project_input(Var x) {
  ad::check_shape(x.cols() == input_, "LSTM", name() + " expects " + std::to_string(input_) + " input columns, got " + ad::shape_str(x));
  Var bias = ad::add(b_ih_.var(), b_hh_.var());
  return ad::add_rowvec(ad::matmul_nt(x, w_ih_.var()), bias);
}

Var LSTM::step_projected(Var x_proj, Var state) { return lstm_cell(x_proj, state, w_hh_.var()); }

Var LSTM::run(Var x, Index steps, Var state) {
  ad::check_shape(steps > 0 && x.rows() % steps == 0, "LSTM::run",
                  "rows of " + ad::shape_str(x) + " are not a multiple of " + std::to_string(steps) + " steps");
  const Index B = x.rows() / steps;
  Var proj = project_input(x);
  Var w_hh = w_hh_.var();
  for (Index t = 0; t < steps; ++t) state = lstm_cell(ad::slice_rows(proj, t * B, B), state, w_hh);
  return state;
}

Var LSTM::zero_state(Index batch) const { return ad::tape().constant(Mat::Zero(batch, 2 * hidden_)); }

}  // namespace nn
SUHMO_END
