#include "autograd/tape.hpp"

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
  node->rows = rows;
  node->cols = cols;
  return Var(node);
}

void Tape::backward(Var loss) {
  check_shape(loss.rows() == 1 && loss.cols() == 1, "backward", "the loss must be 1x1, got " + shape_str(loss));
  check_shape(loss.requires_grad(), "backward", "the loss does not depend on anything that requires a gradient");
  loss.grad()(0, 0) += Real(1);
  backward_from_seeded(loss);
}

void Tape::backward_from_seeded(Var y) {
  // Nodes recorded after y cannot influence it; start the sweep at y.
  auto end = std::find(nodes_.rbegin(), nodes_.rend(), y.node());
  for (auto it = end; it != nodes_.rend(); ++it) (*it)->backward();
}

void Tape::clear() {
  nodes_.clear();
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
