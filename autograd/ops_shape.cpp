// Ops that move data without arithmetic: concatenation, slices, gathers, transpose, reshape.
// Each backward routes the gradient back to where the element came from.
#include <algorithm>
#include <cstring>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

namespace {
/// Copies the parts into the arena so the backward lambda can hold them without owning memory.
struct VarList {
  const Var* data;
  std::size_t count;
};
VarList arena_copy(const std::vector<Var>& parts) {
  Var* p = tape().scratch_array<Var>(parts.size());
  std::copy(parts.begin(), parts.end(), p);
  return {p, parts.size()};
}
}  // namespace

/// y = [x_1 x_2 ... x_n] side by side.   x_i (R,C_i) -> (R, sum C_i).   dx_i += its block of dy.
Var concat_cols(const std::vector<Var>& parts) {
  SUHMO_CHECK_SHAPE(!parts.empty(), "concat_cols", "no inputs");
  Index rows = parts[0].rows(), cols = 0;
  for (const Var& p : parts) {
    SUHMO_CHECK_SHAPE(p.rows() == rows, "concat_cols", "row counts differ: " + shape_str(parts[0]) + " vs " + shape_str(p));
    cols += p.cols();
  }
  MatMap y = tape().new_value(rows, cols);
  Index at = 0;
  for (const Var& p : parts) {
    y.middleCols(at, p.cols()) = p.val();
    at += p.cols();
  }
  VarList list = arena_copy(parts);
  return make_op("concat_cols", y, std::span<const Var>(list.data, list.count), [list](const Node& n) {
    Index at = 0;
    for (std::size_t i = 0; i < list.count; ++i) {
      const Var& p = list.data[i];
      if (p.requires_grad()) p.grad() += n.gradient().middleCols(at, p.cols());
      at += p.cols();
    }
  });
}
SUHMO_REGISTER_OP("concat_cols");

/// y = [x_1; x_2; ...; x_n] stacked.   x_i (R_i,C) -> (sum R_i, C).   dx_i += its block of dy.
Var concat_rows(const std::vector<Var>& parts) {
  SUHMO_CHECK_SHAPE(!parts.empty(), "concat_rows", "no inputs");
  Index rows = 0, cols = parts[0].cols();
  for (const Var& p : parts) {
    SUHMO_CHECK_SHAPE(p.cols() == cols, "concat_rows", "column counts differ: " + shape_str(parts[0]) + " vs " + shape_str(p));
    rows += p.rows();
  }
  MatMap y = tape().new_value(rows, cols);
  Index at = 0;
  for (const Var& p : parts) {
    y.middleRows(at, p.rows()) = p.val();
    at += p.rows();
  }
  VarList list = arena_copy(parts);
  return make_op("concat_rows", y, std::span<const Var>(list.data, list.count), [list](const Node& n) {
    Index at = 0;
    for (std::size_t i = 0; i < list.count; ++i) {
      const Var& p = list.data[i];
      if (p.requires_grad()) p.grad() += n.gradient().middleRows(at, p.rows());
      at += p.rows();
    }
  });
}
SUHMO_REGISTER_OP("concat_rows");

/// y = x[first : first+count, :].   dx[first : first+count, :] += dy.
/// A view: y's value and gradient are x's rows (no copy), so consumers of y accumulate straight
/// into x's gradient and y itself has nothing to do in the backward pass.
Var slice_rows(Var x, Index first, Index count) {
  SUHMO_CHECK_SHAPE(first >= 0 && count >= 0 && first + count <= x.rows(), "slice_rows",
              "rows [" + std::to_string(first) + ", " + std::to_string(first + count) + ") out of " + shape_str(x));
  return tape().view_rows(x, first, count, "slice_rows");
}
SUHMO_REGISTER_OP("slice_rows");

/// y = x[:, first : first+count].   dx[:, first : first+count] += dy.
Var slice_cols(Var x, Index first, Index count) {
  SUHMO_CHECK_SHAPE(first >= 0 && count >= 0 && first + count <= x.cols(), "slice_cols",
              "cols [" + std::to_string(first) + ", " + std::to_string(first + count) + ") out of " + shape_str(x));
  MatMap y = tape().new_value(x.rows(), count);
  y = x.val().middleCols(first, count);
  return make_op("slice_cols", y, {x}, [x, first, count](const Node& n) {
    x.grad().middleCols(first, count) += n.gradient();
  });
}
SUHMO_REGISTER_OP("slice_cols");

/// y.row(i) = x.row(index[i]).   (R,C) -> (count,C).   dx.row(index[i]) += dy.row(i)
/// (rows gathered more than once accumulate, sequentially, so the result is deterministic).
Var gather_rows(Var x, const Index* index, Index count) {
  for (Index i = 0; i < count; ++i)
    SUHMO_CHECK_SHAPE(index[i] >= 0 && index[i] < x.rows(), "gather_rows",
                "index " + std::to_string(index[i]) + " out of " + shape_str(x));
  MatMap y = tape().new_value(count, x.cols());
  for (Index i = 0; i < count; ++i) y.row(i) = x.val().row(index[i]);
  Index* kept = tape().scratch_array<Index>(static_cast<std::size_t>(count));
  std::copy(index, index + count, kept);
  return make_op("gather_rows", y, {x}, [x, kept, count](const Node& n) {
    for (Index i = 0; i < count; ++i) x.grad().row(kept[i]) += n.gradient().row(i);
  });
}
SUHMO_REGISTER_OP("gather_rows");

/// y = x^T.   (R,C) -> (C,R).   dx += dy^T.
Var transpose(Var x) {
  MatMap y = tape().new_value(x.cols(), x.rows());
  y = x.val().transpose();
  return make_op("transpose", y, {x}, [x](const Node& n) { x.grad() += n.gradient().transpose(); });
}
SUHMO_REGISTER_OP("transpose");

/// y = x read in row-major order as (rows, cols).   dx += dy read back as x's shape.
Var reshape(Var x, Index rows, Index cols) {
  SUHMO_CHECK_SHAPE(rows * cols == x.size(), "reshape", "cannot view " + shape_str(x) + " as " + shape_str(rows, cols));
  MatMap y = tape().new_value(rows, cols);
  std::memcpy(y.data(), x.val().data(), sizeof(Real) * static_cast<std::size_t>(x.size()));
  return make_op("reshape", y, {x}, [x](const Node& n) {
    MatMap dx(x.grad().data(), 1, x.size());
    dx += ConstMatMap(n.grad, 1, n.rows * n.cols);
  });
}
SUHMO_REGISTER_OP("reshape");

}  // namespace ad
SUHMO_END
