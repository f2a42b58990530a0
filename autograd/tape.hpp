// The reverse-mode core: nodes, the Var handle, the linear tape and the op-definition helper.
//
// A Node holds a value and (when it needs one) a gradient, both in the tape's arena, plus a
// backward() that adds its gradient's contribution into its inputs' gradients. The tape is a
// plain list of nodes in creation order, which is already a topological order: backward() seeds
// the loss and walks the list from newest to oldest. No DFS, no reference counts, no frees.
//
// Ops are written with make_op() (see ops_*.cpp): compute the value into tape().new_value(),
// then hand make_op a lambda that accumulates (+=) into the inputs' gradients.
#pragma once

#include <initializer_list>
#include <new>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "autograd/arena.hpp"
#include "autograd/real.hpp"

SUHMO_BEGIN
namespace ad {

/// A node of the graph. Trivially destructible (it lives in the arena and is never destroyed).
struct Node {
  Real* val = nullptr;
  Real* grad = nullptr;  // null when no gradient flows through this node
  Index rows = 0, cols = 0;
  const char* op = "leaf";
  /// The gradient is parameter memory that nothing reads during a reverse sweep (parameter leaves
  /// and row views of them), so weight-gradient products into it may be deferred and batched
  /// (Tape::accumulate_weight_grad).
  bool accumulate_only = false;

  MatMap value() const { return MatMap(val, rows, cols); }
  MatMap gradient() const { return MatMap(grad, rows, cols); }
  virtual void backward() {}
};

/// A cheap, copyable handle to a node. Valid until the tape is cleared or rewound past it.
class Var {
 public:
  Var() = default;
  explicit Var(Node* n) : n_(n) {}

  MatMap val() const { return n_->value(); }
  /// The gradient buffer; only valid when requires_grad().
  MatMap grad() const { return n_->gradient(); }
  Index rows() const { return n_->rows; }
  Index cols() const { return n_->cols; }
  Index size() const { return n_->rows * n_->cols; }
  bool requires_grad() const { return n_->grad != nullptr; }
  const char* op() const { return n_->op; }
  Node* node() const { return n_; }
  bool defined() const { return n_ != nullptr; }

 private:
  Node* n_ = nullptr;
};

/// Thrown for shape mismatches and other misuse; the message names the op and the shapes.
class ShapeError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

std::string shape_str(Index rows, Index cols);
inline std::string shape_str(const Var& v) { return shape_str(v.rows(), v.cols()); }
/// Throws ShapeError("op: what (shapes...)") unless `ok`.
void check_shape(bool ok, const char* op, const std::string& what);
/// check_shape that builds its message only on failure (hot paths: no string work per op call).
#define SUHMO_CHECK_SHAPE(ok, op, what)                                   \
  do {                                                                    \
    if (!(ok)) ::suhmo::ad::check_shape(false, op, what);                 \
  } while (0)

class Tape {
 public:
  Tape();
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  /// Arena buffer for an op's output value (uninitialised).
  MatMap new_value(Index rows, Index cols);
  /// Arena scratch memory an op keeps for its backward (e.g. gate activations), uninitialised.
  Real* scratch(Index count);
  /// Arena array of trivially destructible T (e.g. the input list of a concat, gather indices).
  template <class T>
  T* scratch_array(std::size_t count) {
    static_assert(std::is_trivially_destructible_v<T>, "arena objects are never destroyed");
    return static_cast<T*>(arena_.allocate(count * sizeof(T)));
  }

  /// A constant leaf: a copy of `m` with no gradient.
  Var constant(const Eigen::Ref<const Mat>& m);
  /// A leaf that collects a gradient (when gradients are enabled).
  Var variable(const Eigen::Ref<const Mat>& m);
  /// A leaf over external memory (parameters): value and gradient are not copied, so backward
  /// accumulates straight into `grad`. Pass grad = nullptr for a frozen parameter.
  Var external(Real* val, Real* grad, Index rows, Index cols);

  /// Rows [first, first+count) of `parent` as a node of their own that aliases the parent's value
  /// and (when it has one) gradient: no copy, and gradients flowing into the view land in the
  /// parent's directly. Row slices of a row-major matrix are contiguous, so this is exact.
  Var view_rows(Var parent, Index first, Index count, const char* op);

  /// grad(w) (out,in) += dy^T x, with dy (rows,out) and x (rows,in) given by pointer and row
  /// stride. Called from backward passes for weight gradients. When w's gradient is parameter
  /// memory (Node::accumulate_only) the product is deferred to the end of the sweep and all the
  /// products into the same w are done as one GEMM over the stacked rows (a recurrent layer's
  /// T small-K products become one large-K product); otherwise it happens now. dy and x must stay
  /// valid until the sweep ends (tape memory does).
  void accumulate_weight_grad(Var w, const Real* dy, Index dy_stride, const Real* x, Index x_stride, Index rows);

  /// Records a node whose value is `value` (from new_value) and whose backward calls
  /// `backward(node)`. The node gets a zeroed gradient and joins the tape only if gradients are
  /// enabled and some input requires one; otherwise it is a plain constant and `backward` is dropped.
  template <class Backward>
  Var record(const char* op, MatMap value, std::span<const Var> inputs, Backward&& backward);

  /// Seeds d loss / d loss = 1 (loss must be 1x1) and runs the reverse sweep.
  void backward(Var loss);
  /// Reverse sweep with the output gradient already set by the caller (y.grad() filled).
  void backward_from_seeded(Var y);

  /// Forget every node and rewind the arena; its blocks are kept for the next step.
  void clear();

  struct Mark {
    std::size_t nodes;
    Arena::Mark arena;
  };
  Mark mark() const { return {nodes_.size(), arena_.mark()}; }
  void rewind(Mark m);

  bool grad_enabled() const { return grad_enabled_; }
  /// Whether an op over these inputs records a backward (gradients on, some input needs one):
  /// the rule record() applies, for ops that want to skip backward-only work otherwise.
  bool records_backward(std::span<const Var> inputs) const {
    if (!grad_enabled_) return false;
    for (const Var& in : inputs)
      if (in.requires_grad()) return true;
    return false;
  }
  void set_grad_enabled(bool on) { grad_enabled_ = on; }
  std::size_t num_nodes() const { return nodes_.size(); }
  const Arena& arena() const { return arena_; }

 private:
  Real* alloc_reals(Index count);
  Node* new_node(const char* op, Real* val, Index rows, Index cols, bool with_grad);

  template <class Backward>
  struct FnNode final : Node {
    Backward fn;
    explicit FnNode(Backward&& f) : fn(std::move(f)) {}
    void backward() override { fn(static_cast<const Node&>(*this)); }
  };

  void flush_weight_grads();

  Arena arena_;
  std::vector<Node*> nodes_;  // recorded nodes, creation (= topological) order
  bool grad_enabled_ = true;

  // Deferred weight-gradient products of the running sweep, grouped by gradient buffer. The
  // vectors keep their capacity, so after the first step the sweep allocates nothing.
  struct DeferredProduct {
    const Real* dy;
    Index dy_stride;
    const Real* x;
    Index x_stride;
    Index rows;
  };
  struct DeferredGroup {
    Real* grad = nullptr;
    Index out = 0, in = 0;
    std::vector<DeferredProduct> products;
  };
  std::vector<DeferredGroup> deferred_;
  std::size_t deferred_groups_ = 0;
  bool in_sweep_ = false;
  std::vector<Real> stage_dy_, stage_x_;
};

/// The calling thread's tape. Ops record here.
Tape& tape();

/// RAII: no nodes are recorded inside (generation, the D step's fake samples, finite differences).
class NoGrad {
 public:
  NoGrad() : prev_(tape().grad_enabled()) { tape().set_grad_enabled(false); }
  ~NoGrad() { tape().set_grad_enabled(prev_); }
  NoGrad(const NoGrad&) = delete;
  NoGrad& operator=(const NoGrad&) = delete;

 private:
  bool prev_;
};

/// RAII: everything recorded inside is discarded on exit (nested tape region).
class TapeScope {
 public:
  TapeScope() : mark_(tape().mark()) {}
  ~TapeScope() { tape().rewind(mark_); }
  TapeScope(const TapeScope&) = delete;
  TapeScope& operator=(const TapeScope&) = delete;

 private:
  Tape::Mark mark_;
};

/// A copy of `x` that stops gradients.
Var detach(Var x);

template <class Backward>
Var Tape::record(const char* op, MatMap value, std::span<const Var> inputs, Backward&& backward) {
  using Fn = std::decay_t<Backward>;
  static_assert(std::is_trivially_destructible_v<Fn>,
                "a backward lambda lives in the arena and is never destroyed: capture only Vars, "
                "scalars, pointers and Eigen::Map views");
  if (!records_backward(inputs)) return Var(new_node(op, value.data(), value.rows(), value.cols(), false));
  void* mem = arena_.allocate(sizeof(FnNode<Fn>));
  auto* node = new (mem) FnNode<Fn>(Fn(std::forward<Backward>(backward)));
  node->op = op;
  node->val = value.data();
  node->rows = value.rows();
  node->cols = value.cols();
  node->grad = alloc_reals(value.size());
  node->gradient().setZero();
  nodes_.push_back(node);
  return Var(node);
}

/// The op-writing entry point: tape().record on the calling thread's tape.
template <class Backward>
Var make_op(const char* op, MatMap value, std::initializer_list<Var> inputs, Backward&& backward) {
  return tape().record(op, value, std::span<const Var>(inputs.begin(), inputs.size()), std::forward<Backward>(backward));
}
template <class Backward>
Var make_op(const char* op, MatMap value, std::span<const Var> inputs, Backward&& backward) {
  return tape().record(op, value, inputs, std::forward<Backward>(backward));
}

// ---------------------------------------------------------------------------------------------
// Op registry: every op file registers its op names next to their definitions, and the test
// suite fails when a registered op has no row in the gradient-check table (tests/op_table.cpp).
// ---------------------------------------------------------------------------------------------
struct RegisteredOp {
  const char* name;
  const char* file;
};
const std::vector<RegisteredOp>& registered_ops();
bool register_op(const char* name, const char* file);

}  // namespace ad
SUHMO_END

#define SUHMO_AD_CONCAT_(a, b) a##b
#define SUHMO_AD_CONCAT(a, b) SUHMO_AD_CONCAT_(a, b)
/// Registers an op name (a string literal, the same one passed to make_op).
#define SUHMO_REGISTER_OP(name) \
  static const bool SUHMO_AD_CONCAT(suhmo_registered_op_, __COUNTER__) = ::suhmo::ad::register_op(name, __FILE__)
