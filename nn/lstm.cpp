#include "nn/lstm.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "autograd/gemm.hpp"
#include "autograd/ops.hpp"
#include "autograd/parallel.hpp"

SUHMO_BEGIN
namespace nn {

namespace {
using Strided = Eigen::Map<const Mat, 0, Eigen::OuterStride<>>;
using StridedMut = Eigen::Map<Mat, 0, Eigen::OuterStride<>>;
using Arr = Eigen::Map<Eigen::Array<Real, Eigen::Dynamic, 1>>;
using ConstArr = Eigen::Map<const Eigen::Array<Real, Eigen::Dynamic, 1>>;
using ad::kParallelElements;

/// Rows (steps x batch) of gate gradients an lstm_sequence backward holds at once: enough for its
/// weight-gradient products to run at full speed, a fifth of a 40-step, B=120 sequence.
constexpr Index kGateGradientRows = 1024;

/// The gate-gradient block of an lstm_sequence backward: (chunk steps * B, 4H). One per thread,
/// shared by every sequence (each backward is done with it before the next starts), so a step does
/// not keep one such block per sequence on the tape; it grows to the largest chunk seen and stays.
Real* sequence_gate_gradients(std::size_t size) {
  thread_local std::vector<Real> block;
  if (block.size() < size) block.resize(size);
  return block.data();
}
/// The LSTM's gate backward for one row of one step (formulas: lstm_cell's doc comment), shared
/// by the step ops and lstm_sequence. `a` holds the gate activations [i f g o], `dh` dh'. On entry
/// `dc` holds the gradient reaching c' from outside the step; it becomes dc = dc' + dh' o
/// (1 - tanh^2 c'). Writes the gate gradients [di df dg do] to `d`; `dc` may be d's d_o block,
/// which is written last. When `dc_prev` is given, dc f is added to it.
void gate_backward_row(Index H, const Real* a, const Real* tanh_c, const Real* c_prev, const Real* dh, Real* dc, Real* d,
                       Real* dc_prev) {
  ConstArr i(a, H), f(a + H, H), g(a + 2 * H, H), o(a + 3 * H, H), tc(tanh_c, H), cp(c_prev, H), dhv(dh, H);
  Arr dcv(dc, H), di(d, H), df(d + H, H), dgg(d + 2 * H, H);
  dcv += dhv * o * (Real(1) - tc * tc);
  di = dcv * g * i * (Real(1) - i);
  df = dcv * cp * f * (Real(1) - f);
  dgg = dcv * i * (Real(1) - g * g);
  if (dc_prev != nullptr) Arr(dc_prev, H) += dcv * f;
  Arr(d + 3 * H, H) = dhv * tc * o * (Real(1) - o);
}

/// One step's backward: from the output gradient [dh' | dc'] (stride 2H), the gate activations
/// and tanh(c'), writes the gate gradients (B,4H) and, when the state needs a gradient, adds
/// dc f to its c part (stride 2H).
void cell_backward(Index B, Index H, const Real* act, const Real* tanh_c, const Real* state, Real* state_grad,
                   const Real* out_grad, Real* dgates) {
  ad::parallel_for(B, B * H >= kParallelElements, [&](Index b) {
    Real* d = dgates + b * 4 * H;
    Real* dc = d + 3 * H;  // dc is kept in the d_o block until that block is written
    Arr(dc, H) = ConstArr(out_grad + b * 2 * H + H, H);
    gate_backward_row(H, act + b * 4 * H, tanh_c + b * H, state + b * 2 * H + H, out_grad + b * 2 * H, dc, d,
                      state_grad != nullptr ? state_grad + b * 2 * H + H : nullptr);
  });
}

/// One step's gate activations in place and the new state: a (B,4H) pre-activations -> [i f g o];
/// c_prev rows at cp (stride cps); writes h (stride hs), c (stride cs) and tanh(c) (stride H).
void cell_forward(Index B, Index H, Real* act, const Real* cp, Index cps, Real* h, Index hs, Real* c, Index cs, Real* tanh_c) {
  ad::parallel_for(B, B * H >= kParallelElements, [&](Index b) {
    Real* a = act + b * 4 * H;
    Arr i(a, H), f(a + H, H), g(a + 2 * H, H), o(a + 3 * H, H);
    Arr hh(h + b * hs, H), cc(c + b * cs, H), tc(tanh_c + b * H, H);
    ConstArr cpr(cp + b * cps, H);
    i = (Real(1) + (-i).exp()).inverse();
    f = (Real(1) + (-f).exp()).inverse();
    o = (Real(1) + (-o).exp()).inverse();
    g = g.tanh();
    cc = f * cpr + i * g;
    tc = cc.tanh();
    hh = o * tc;
  });
}
/// The part of a step's backward that lstm_cell and lstm_step share: the gate gradients G (into
/// `dgates`, returned as a (B,4H) view), dW_hh += G^T h_prev (deferred, one GEMM over all steps)
/// and d[state] (dh += G W_hh, dc += dc f).
MatMap recurrent_backward(const ad::Node& n, const MatMap& act, const MatMap& tanh_c, Real* dgates, Var state, Var w_hh) {
  const Index B = act.rows(), H = act.cols() / 4;
  Real* state_grad = state.requires_grad() ? state.grad().data() : nullptr;
  cell_backward(B, H, act.data(), tanh_c.data(), state.val().data(), state_grad, n.grad, dgates);
  MatMap dg(dgates, B, 4 * H);
  if (w_hh.requires_grad()) ad::tape().accumulate_weight_grad(w_hh, dgates, 4 * H, state.val().data(), 2 * H, B);
  if (state_grad != nullptr) {
    StridedMut dh_prev(state_grad, B, H, Eigen::OuterStride<>(2 * H));
    ad::gemm(ad::operand(dg), ad::operand(w_hh.val()), dh_prev, true);
  }
  return dg;
}
}  // namespace

Var lstm_cell(Var x_proj, Var state, Var w_hh) {
  const Index B = state.rows(), H = w_hh.cols();
  SUHMO_CHECK_SHAPE(state.cols() == 2 * H && w_hh.rows() == 4 * H, "lstm_cell",
                  "state " + ad::shape_str(state) + " must be (B,2H) and W_hh " + ad::shape_str(w_hh) + " (4H,H)");
  SUHMO_CHECK_SHAPE(x_proj.rows() == B && x_proj.cols() == 4 * H, "lstm_cell",
                  "input projection " + ad::shape_str(x_proj) + " must be " + ad::shape_str(B, 4 * H));
  ad::Tape& tp = ad::tape();
  MatMap out = tp.new_value(B, 2 * H);
  MatMap act(tp.scratch(B * 4 * H), B, 4 * H);  // gate activations [i f g o], kept for backward
  MatMap tanh_c(tp.scratch(B * H), B, H);
  Strided h_prev(state.val().data(), B, H, Eigen::OuterStride<>(2 * H));

  act = x_proj.val();
  ad::gemm(ad::operand(h_prev), ad::operand(w_hh.val(), true), act, true);
  cell_forward(B, H, act.data(), state.val().data() + H, 2 * H, out.data(), 2 * H, out.data() + H, 2 * H, tanh_c.data());
  // Backward workspace, allocated with the step (its dW_hh product is deferred to the end of the
  // sweep, so it must outlive the backward call); none when no gradient will flow.
  const Var inputs[] = {x_proj, state, w_hh};
  Real* dgates = tp.records_backward(inputs) ? tp.scratch(B * 4 * H) : nullptr;
  return ad::make_op("lstm_cell", out, {x_proj, state, w_hh}, [x_proj, state, w_hh, act, tanh_c, dgates](const ad::Node& n) {
    MatMap dg = recurrent_backward(n, act, tanh_c, dgates, state, w_hh);
    if (x_proj.requires_grad()) x_proj.grad() += dg;
  });
}
SUHMO_REGISTER_OP("lstm_cell");

Var lstm_step(Var x, Var w_ih, Var bias, Var state, Var w_hh) {
  const Index B = state.rows(), H = w_hh.cols();
  SUHMO_CHECK_SHAPE(state.cols() == 2 * H && w_hh.rows() == 4 * H, "lstm_step",
                    "state " + ad::shape_str(state) + " must be (B,2H) and W_hh " + ad::shape_str(w_hh) + " (4H,H)");
  SUHMO_CHECK_SHAPE(x.rows() == B && w_ih.rows() == 4 * H && w_ih.cols() == x.cols() && bias.rows() == 1 && bias.cols() == 4 * H,
                    "lstm_step",
                    "input " + ad::shape_str(x) + ", W_ih " + ad::shape_str(w_ih) + " and bias " + ad::shape_str(bias) +
                        " must be (B,I), (4H,I) and (1,4H) with B=" + std::to_string(B) + ", H=" + std::to_string(H));
  ad::Tape& tp = ad::tape();
  MatMap out = tp.new_value(B, 2 * H);
  MatMap act(tp.scratch(B * 4 * H), B, 4 * H);  // pre-activations, then the gate activations
  MatMap tanh_c(tp.scratch(B * H), B, H);
  Strided h_prev(state.val().data(), B, H, Eigen::OuterStride<>(2 * H));
  act.rowwise() = bias.val().row(0);
  ad::gemm(ad::operand(x.val()), ad::operand(w_ih.val(), true), act, true);
  ad::gemm(ad::operand(h_prev), ad::operand(w_hh.val(), true), act, true);
  cell_forward(B, H, act.data(), state.val().data() + H, 2 * H, out.data(), 2 * H, out.data() + H, 2 * H, tanh_c.data());
  // The gate gradients outlive the backward call: both weight gradients are deferred.
  const Var inputs[] = {x, w_ih, bias, state, w_hh};
  Real* dgates = tp.records_backward(inputs) ? tp.scratch(B * 4 * H) : nullptr;
  return ad::make_op("lstm_step", out, {x, w_ih, bias, state, w_hh},
                     [x, w_ih, bias, state, w_hh, act, tanh_c, dgates](const ad::Node& n) {
    MatMap dg = recurrent_backward(n, act, tanh_c, dgates, state, w_hh);
    if (x.requires_grad()) ad::gemm(ad::operand(dg), ad::operand(w_ih.val()), x.grad(), true);
    if (w_ih.requires_grad()) ad::tape().accumulate_weight_grad(w_ih, dgates, dg.cols(), x.val().data(), x.cols(), dg.rows());
    if (bias.requires_grad()) bias.grad() += dg.colwise().sum();
  });
}
SUHMO_REGISTER_OP("lstm_step");

Var lstm_sequence(Var x, Var w_ih, Var bias, Var state, Var w_hh, Index steps) {
  const Index B = state.rows(), H = w_hh.cols();
  SUHMO_CHECK_SHAPE(state.cols() == 2 * H && w_hh.rows() == 4 * H, "lstm_sequence",
                    "state " + ad::shape_str(state) + " must be (B,2H) and W_hh " + ad::shape_str(w_hh) + " (4H,H)");
  SUHMO_CHECK_SHAPE(steps > 0 && x.rows() == steps * B, "lstm_sequence",
                    "input " + ad::shape_str(x) + " must have " + std::to_string(steps * B) + " rows (steps x batch)");
  SUHMO_CHECK_SHAPE(w_ih.rows() == 4 * H && w_ih.cols() == x.cols() && bias.rows() == 1 && bias.cols() == 4 * H,
                    "lstm_sequence",
                    "W_ih " + ad::shape_str(w_ih) + " must be " + ad::shape_str(4 * H, x.cols()) + " and the bias " +
                        ad::shape_str(bias) + " " + ad::shape_str(1, 4 * H));
  ad::Tape& tp = ad::tape();
  const Index T = steps;
  MatMap out = tp.new_value(B, 2 * H);
  // Kept for the backward pass: h_0..h_{T-1} and c_0..c_T (contiguous, one (B,H) block per
  // step), gate activations and tanh(c) of every step.
  Real* hs = tp.scratch(T * B * H);
  Real* cs = tp.scratch((T + 1) * B * H);
  Real* act = tp.scratch(T * B * 4 * H);
  Real* tanh_c = tp.scratch(T * B * H);
  const Real* sv = state.val().data();
  for (Index b = 0; b < B; ++b) {
    std::copy(sv + b * 2 * H, sv + b * 2 * H + H, hs + b * H);
    std::copy(sv + b * 2 * H + H, sv + b * 2 * H + 2 * H, cs + b * H);
  }
  // Every step's input projection x_t W_ih^T + b, straight into the gate buffer (one GEMM).
  MatMap(act, T * B, 4 * H).rowwise() = bias.val().row(0);
  ad::gemm(ad::operand(x.val()), ad::operand(w_ih.val(), true), act, 4 * H, true);
  // A zero initial h (the usual start) adds nothing through W_hh: skip that product (1/T of them).
  const bool zero_start = std::all_of(hs, hs + B * H, [](Real v) { return v == Real(0); });
  for (Index t = 0; t < T; ++t) {
    Real* a = act + t * B * 4 * H;
    const Real* h_prev = hs + t * B * H;
    if (t > 0 || !zero_start) ad::gemm({h_prev, B, H, H, false}, ad::operand(w_hh.val(), true), a, 4 * H, true);
    const bool last = t + 1 == T;
    // The new h goes to the next step's block, or (last step) straight into the output.
    Real* h_next = last ? out.data() : hs + (t + 1) * B * H;
    cell_forward(B, H, a, cs + t * B * H, H, h_next, last ? 2 * H : H, cs + (t + 1) * B * H, H, tanh_c + t * B * H);
  }
  for (Index b = 0; b < B; ++b) std::copy(cs + T * B * H + b * H, cs + T * B * H + (b + 1) * H, out.data() + b * 2 * H + H);
  Real* dhc = tp.scratch(2 * B * H);  // running dh, dc of the step being undone
  return ad::make_op("lstm_sequence", out, {x, w_ih, bias, state, w_hh},
                     [x, w_ih, bias, state, w_hh, T, B, H, hs, cs, act, tanh_c, dhc](const ad::Node& n) {
    // The steps are undone in chunks of about kGateGradientRows rows: each chunk's gate gradients
    // feed its share of dx, dW_ih, db and dW_hh at once, so the block holds one chunk, not all T steps.
    const Index chunk_steps = std::clamp<Index>(kGateGradientRows / B, 1, T);
    Real* dgates = sequence_gate_gradients(static_cast<std::size_t>(chunk_steps * B * 4 * H));
    Real* dh = dhc;
    Real* dc = dhc + B * H;
    for (Index b = 0; b < B; ++b) {
      std::copy(n.grad + b * 2 * H, n.grad + b * 2 * H + H, dh + b * H);
      std::copy(n.grad + b * 2 * H + H, n.grad + (b + 1) * 2 * H, dc + b * H);
    }
    for (Index t1 = T; t1 > 0; t1 -= chunk_steps) {
      const Index t0 = std::max<Index>(0, t1 - chunk_steps);
      for (Index t = t1 - 1; t >= t0; --t) {
        const Real* at = act + t * B * 4 * H;
        const Real* tct = tanh_c + t * B * H;
        const Real* cpt = cs + t * B * H;
        Real* dgt = dgates + (t - t0) * B * 4 * H;
        ad::parallel_for(B, B * H >= kParallelElements, [&](Index b) {
          const Real* a = at + b * 4 * H;
          gate_backward_row(H, a, tct + b * H, cpt + b * H, dh + b * H, dc + b * H, dgt + b * 4 * H, nullptr);
          Arr(dc + b * H, H) *= ConstArr(a + H, H);  // -> dc of the previous step's c: dc f
        });
        // dh of the previous step: dgates_t W_hh (its h fed only this step's gates).
        if (t > 0 || state.requires_grad())
          ad::gemm({dgt, B, 4 * H, 4 * H, false}, ad::operand(w_hh.val()), dh, H, false);
      }
      // The chunk's dgates is d(x_t W_ih^T + b + h W_hh^T) for its steps t0..t1-1 at once.
      const Index rows = (t1 - t0) * B, first = t0 * B;
      if (x.requires_grad())
        ad::gemm({dgates, rows, 4 * H, 4 * H, false}, ad::operand(w_ih.val()), x.grad().data() + first * x.cols(), x.cols(), true);
      // The weight gradients now, not deferred: the block is reused by the next chunk.
      const ad::GemmOperand gates_t{dgates, rows, 4 * H, 4 * H, true};
      if (w_ih.requires_grad())
        ad::gemm(gates_t, {x.val().data() + first * x.cols(), rows, x.cols(), x.cols(), false}, w_ih.grad(), true);
      if (bias.requires_grad()) bias.grad() += MatMap(dgates, rows, 4 * H).colwise().sum();
      if (w_hh.requires_grad()) ad::gemm(gates_t, {hs + first * H, rows, H, H, false}, w_hh.grad(), true);
    }
    if (state.requires_grad()) {
      Real* sg = state.grad().data();
      for (Index b = 0; b < B; ++b) {
        Arr(sg + b * 2 * H, H) += ConstArr(dh + b * H, H);
        Arr(sg + b * 2 * H + H, H) += ConstArr(dc + b * H, H);
      }
    }
  });
}
SUHMO_REGISTER_OP("lstm_sequence");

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
  SUHMO_CHECK_SHAPE(x.cols() == input_, "LSTM", name() + " expects " + std::to_string(input_) + " input columns, got " + ad::shape_str(x));
  Var bias = ad::add(b_ih_.var(), b_hh_.var());
  return ad::linear(x, w_ih_.var(), bias);
}

Var LSTM::step_projected(Var x_proj, Var state) { return lstm_cell(x_proj, state, w_hh_.var()); }

Var LSTM::step(Var x, Var state) {
  SUHMO_CHECK_SHAPE(x.cols() == input_, "LSTM", name() + " expects " + std::to_string(input_) + " input columns, got " + ad::shape_str(x));
  return lstm_step(x, w_ih_.var(), ad::add(b_ih_.var(), b_hh_.var()), state, w_hh_.var());
}

Var LSTM::run(Var x, Index steps, Var state) {
  SUHMO_CHECK_SHAPE(steps > 0 && x.rows() % steps == 0, "LSTM::run",
                  "rows of " + ad::shape_str(x) + " are not a multiple of " + std::to_string(steps) + " steps");
  SUHMO_CHECK_SHAPE(x.cols() == input_, "LSTM", name() + " expects " + std::to_string(input_) + " input columns, got " + ad::shape_str(x));
  return lstm_sequence(x, w_ih_.var(), ad::add(b_ih_.var(), b_hh_.var()), state, w_hh_.var(), steps);
}

Var LSTM::zero_state(Index batch) const {
  MatMap z = ad::tape().new_value(batch, 2 * hidden_);  // no heap temporary
  z.setZero();
  return ad::tape().constant(z);
}

}  // namespace nn
SUHMO_END
