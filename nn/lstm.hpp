// LSTM with PyTorch's layout and semantics (gate order i, f, g, o; weight_ih (4H,in),
// weight_hh (4H,H), separate b_ih and b_hh), so weights exchange with nn.LSTM / nn.LSTMCell.
//
// The recurrent state of a batch is one (B, 2H) matrix [h | c]: the cell is a single fused tape
// node (one GEMM for all four gates of the recurrence, hand-written backward; derivation in
// docs/autograd.md), and a whole sequence never builds per-gate nodes.
#pragma once

#include "nn/linear.hpp"

SUHMO_BEGIN
namespace nn {

/// One fused LSTM step on a precomputed input projection.
///   gates = x_proj + h W_hh^T  (B,4H);  i,f,o = sigmoid, g = tanh of the four (B,H) blocks;
///   c' = f c + i g;  h' = o tanh(c').   Returns [h' | c'] (B,2H).
/// Backward (dh', dc' from the output gradient): dc = dc' + dh' o (1 - tanh^2 c');
///   do = dh' tanh c' o(1-o); di = dc g i(1-i); df = dc c f(1-f); dg = dc i (1-g^2);
///   dx_proj += [di df dg do];  dh += [..] W_hh;  dW_hh += [..]^T h;  dc += dc f.
/// x_proj (B,4H), state (B,2H), w_hh (4H,H).
Var lstm_cell(Var x_proj, Var state, Var w_hh);

/// lstm_cell(x W_ih^T + bias, state, w_hh) in one node: the projection goes straight into the gate
/// buffer, so there is no (B,4H) projection node (value and gradient). Backward as lstm_cell's,
/// then dx += G W_ih, dW_ih += G^T x (deferred like dW_hh), dbias += column sums of G.
/// x (B,I), w_ih (4H,I), bias (1,4H), state (B,2H), w_hh (4H,H) -> (B,2H).
Var lstm_step(Var x, Var w_ih, Var bias, Var state, Var w_hh);

/// A whole sequence of fused LSTM steps in one node, the input projection included:
///   x (T*B,I) time-major (rows t*B..t*B+B-1 are step t), w_ih (4H,I), bias (1,4H), state (B,2H),
///   w_hh (4H,H) -> the final [h | c] (B,2H).
/// Step t is lstm_cell(x_t W_ih^T + bias, state_{t-1}, w_hh): the same values as projecting then
/// stepping, without a (T*B,4H) projection node (no value, no gradient buffer: the projection is
/// computed straight into the gate buffer). The backward writes every step's gate gradients G
/// into one (T*B,4H) block (a per-thread workspace, not tape memory), and then dx += G W_ih,
/// dW_ih += G^T x, dbias += column sums of G and dW_hh += G^T [h_0..h_{T-1}] are one GEMM each
/// over all T*B rows, done at once (not deferred to the end of the sweep).
Var lstm_sequence(Var x, Var w_ih, Var bias, Var state, Var w_hh, Index steps);

/// h of a [h | c] state: (B,2H) -> (B,H).
Var lstm_hidden(Var state);

class LSTM : public Module {
 public:
  /// PyTorch default init: every weight and bias U(-1/sqrt(H), 1/sqrt(H)).
  LSTM(ParamStore& store, const std::string& name, Index input, Index hidden, Rng& rng);

  Index input_size() const { return input_; }
  Index hidden_size() const { return hidden_; }

  /// x W_ih^T + b_ih + b_hh for any number of rows: (N,in) -> (N,4H). When a whole sequence is
  /// known (discriminators), call it once on all T*B rows: one GEMM instead of T.
  Var project_input(Var x);
  /// One step from an input projection: returns the new [h | c] (B,2H).
  Var step_projected(Var x_proj, Var state);
  /// One step from the raw input x (B,in): lstm_step, the projection inside the step's node.
  Var step(Var x, Var state);

  /// Runs over a time-major sequence x (T*B, in) (rows t*B .. t*B+B-1 are time t) from `state`
  /// (B,2H); returns the final [h | c].
  Var run(Var x, Index steps, Var state);
  /// A zero [h | c] for a batch.
  Var zero_state(Index batch) const;

  Parameter weight_ih() const { return w_ih_; }
  Parameter weight_hh() const { return w_hh_; }
  Parameter bias_ih() const { return b_ih_; }
  Parameter bias_hh() const { return b_hh_; }

 private:
  Index input_, hidden_;
  Parameter w_ih_, w_hh_, b_ih_, b_hh_;
};

}  // namespace nn
SUHMO_END
