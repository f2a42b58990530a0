#include "autograd/tape.hpp"

#include "autograd/gemm.hpp"

#include <algorithm>
#include <cstring>

SUHMO_BEGIN
namespace ad {

std::string shape_str(Index rows, Index cols) {
  return "(" + std::to_string(rows) + "x" + std::to_string(cols) + ")";
}

void check_shape(bool ok, const char* op, const std::string& what) {
  if (!ok) throw ShapeError(std::string(op) + ": " + what);
}

Tape::Tape() { nodes_.reserve(1 << 12); }

Real* Tape::alloc_reals(Index count) {
  return static_cast<Real*>(arena_.allocate(static_cast<std::size_t>(count) * sizeof(Real)));
}

MatMap Tape::new_value(Index rows, Index cols) { return MatMap(alloc_reals(rows * cols), rows, cols); }

Real* Tape::scratch(Index count) { return alloc_reals(count); }

Node* Tape::new_node(const char* op, Real* val, Index rows, Index cols, bool with_grad) {
  auto* node = new (arena_.allocate(sizeof(Node))) Node();
  node->op = op;
  node->val = val;
  node->rows = rows;
  node->cols = cols;
  if (with_grad) {
    node->grad = alloc_reals(rows * cols);
    node->gradient().setZero();
  }
  return node;
}

Var Tape::constant(const Eigen::Ref<const Mat>& m) {
  MatMap v = new_value(m.rows(), m.cols());
  v = m;
  return Var(new_node("constant", v.data(), m.rows(), m.cols(), false));
}

Var Tape::variable(const Eigen::Ref<const Mat>& m) {
  MatMap v = new_value(m.rows(), m.cols());
  v = m;
  return Var(new_node("variable", v.data(), m.rows(), m.cols(), grad_enabled_));
}

Var Tape::external(Real* val, Real* grad, Index rows, Index cols) {
  auto* node = new (arena_.allocate(sizeof(Node))) Node();
  node->op = "parameter";
  node->val = val;
  node->grad = grad_enabled_ ? grad : nullptr;
  node->accumulate_only = true;
  node->rows = rows;
  node->cols = cols;
  return Var(node);
}

void Tape::backward(Var loss) {
  SUHMO_CHECK_SHAPE(loss.rows() == 1 && loss.cols() == 1, "backward", "the loss must be 1x1, got " + shape_str(loss));
  SUHMO_CHECK_SHAPE(loss.requires_grad(), "backward", "the loss does not depend on anything that requires a gradient");
  loss.grad()(0, 0) += Real(1);
  backward_from_seeded(loss);
}

void Tape::backward_from_seeded(Var y) {
  // Nodes recorded after y cannot influence it; start the sweep at y.
  auto end = std::find(nodes_.rbegin(), nodes_.rend(), y.node());
  const bool outer = !in_sweep_;
  in_sweep_ = true;
  try {
    for (auto it = end; it != nodes_.rend(); ++it) (*it)->backward();
  } catch (...) {
    if (outer) {
      in_sweep_ = false;
      deferred_groups_ = 0;
      for (DeferredGroup& g : deferred_) g.products.clear();
    }
    throw;
  }
  if (outer) {
    flush_weight_grads();
    in_sweep_ = false;
  }
}

namespace {
using StridedConst = Eigen::Map<const Mat, 0, Eigen::OuterStride<>>;
}  // namespace

Var Tape::view_rows(Var parent, Index first, Index count, const char* op) {
  Node* p = parent.node();
  const Index cols = p->cols;
  auto* node = new (arena_.allocate(sizeof(Node))) Node();
  node->op = op;
  node->val = p->val + first * cols;
  node->rows = count;
  node->cols = cols;
  if (grad_enabled_ && p->grad != nullptr) {
    node->grad = p->grad + first * cols;
    node->accumulate_only = p->accumulate_only;
    // On the tape (with a no-op backward: its gradient already is the parent's) so that a sweep
    // seeded at the view starts at the right place.
    nodes_.push_back(node);
  }
  return Var(node);
}

void Tape::accumulate_weight_grad(Var w, const Real* dy, Index dy_stride, const Real* x, Index x_stride, Index rows) {
  Node* n = w.node();
  if (rows <= 0) return;
  if (!in_sweep_ || !n->accumulate_only) {
    gemm({dy, rows, n->rows, dy_stride, true}, {x, rows, n->cols, x_stride, false}, n->grad, n->cols, true);
    return;
  }
  DeferredGroup* g = nullptr;
  for (std::size_t i = 0; i < deferred_groups_; ++i)
    if (deferred_[i].grad == n->grad && deferred_[i].out == n->rows && deferred_[i].in == n->cols) g = &deferred_[i];
  if (g == nullptr) {
    if (deferred_groups_ == deferred_.size()) deferred_.emplace_back();
    g = &deferred_[deferred_groups_++];
    g->grad = n->grad;
    g->out = n->rows;
    g->in = n->cols;
    g->products.clear();
  }
  g->products.push_back({dy, dy_stride, x, x_stride, rows});
}

void Tape::flush_weight_grads() {
  // Staging of at most ~2M scalars per operand pair (8 MB in float32), but at least 256 rows:
  // enough depth for an efficient GEMM without a large buffer.
  constexpr Index kStageScalars = Index(1) << 21;
  for (std::size_t gi = 0; gi < deferred_groups_; ++gi) {
    DeferredGroup& g = deferred_[gi];
    MatMap W(g.grad, g.out, g.in);
    const std::size_t np = g.products.size();
    if (np == 1) {
      const DeferredProduct& p = g.products[0];
      gemm({p.dy, p.rows, g.out, p.dy_stride, true}, {p.x, p.rows, g.in, p.x_stride, false}, g.grad, g.in, true);
      g.products.clear();
      continue;
    }
    Index total = 0;
    for (const DeferredProduct& p : g.products) total += p.rows;
    const Index chunk = std::min(total, std::max<Index>(256, kStageScalars / (g.out + g.in)));
    if (stage_dy_.size() < static_cast<std::size_t>(chunk * g.out)) stage_dy_.resize(static_cast<std::size_t>(chunk * g.out));
    if (stage_x_.size() < static_cast<std::size_t>(chunk * g.in)) stage_x_.resize(static_cast<std::size_t>(chunk * g.in));
    std::size_t next = 0;
    while (next < np) {
      // Whole products into the stage while they fit (a product larger than the stage goes alone).
      Index rows = 0;
      std::size_t end = next;
      while (end < np && (rows == 0 || rows + g.products[end].rows <= chunk)) rows += g.products[end++].rows;
      if (end == next + 1 && rows > chunk) {
        const DeferredProduct& p = g.products[next];
        gemm({p.dy, p.rows, g.out, p.dy_stride, true}, {p.x, p.rows, g.in, p.x_stride, false}, g.grad, g.in, true);
        next = end;
        continue;
      }
      MatMap DY(stage_dy_.data(), rows, g.out), X(stage_x_.data(), rows, g.in);
      Index at = 0;
      for (std::size_t i = next; i < end; ++i) {
        const DeferredProduct& p = g.products[i];
        DY.middleRows(at, p.rows) = StridedConst(p.dy, p.rows, g.out, Eigen::OuterStride<>(p.dy_stride));
        X.middleRows(at, p.rows) = StridedConst(p.x, p.rows, g.in, Eigen::OuterStride<>(p.x_stride));
        at += p.rows;
      }
      gemm(operand(DY, true), operand(X), W, true);
      next = end;
    }
    g.products.clear();
  }
  deferred_groups_ = 0;
}

void Tape::clear() {
  nodes_.clear();
  deferred_groups_ = 0;
  arena_.recover_all();
}

void Tape::rewind(Mark m) {
  nodes_.resize(std::min(m.nodes, nodes_.size()));
  arena_.rewind(m.arena);
}

Tape& tape() {
  thread_local Tape t;
  return t;
}

Var detach(Var x) {
  return tape().constant(x.val());
}

namespace {
std::vector<RegisteredOp>& registry() {
  static std::vector<RegisteredOp> ops;
  return ops;
}
}  // namespace

const std::vector<RegisteredOp>& registered_ops() { return registry(); }

bool register_op(const char* name, const char* file) {
  registry().push_back({name, file});
  return true;
}

}  // namespace ad
SUHMO_END
