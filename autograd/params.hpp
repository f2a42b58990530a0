// Parameters live outside the tape, in one contiguous store per model (llm.c's idea):
// values, gradients and the optimiser's moments are four flat arrays, so zero-grad, Adam,
// gradient clipping and checkpoints are single loops over memory.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "autograd/tape.hpp"

SUHMO_BEGIN
namespace ad {

struct ParamInfo {
  std::string name;  // dotted path, e.g. "gen.lstm.weight_hh"
  Index rows, cols;
  std::size_t offset;  // into the store's flat arrays
};

class ParamStore;

/// A handle to one parameter of a store. Stable while the store lives (it holds an index,
/// not a pointer into the arrays, which may move while parameters are still being added).
class Parameter {
 public:
  Parameter() = default;
  Parameter(ParamStore* store, std::size_t index) : store_(store), index_(index) {}

  MatMap value() const;
  MatMap grad() const;
  const ParamInfo& info() const;
  Index rows() const { return info().rows; }
  Index cols() const { return info().cols; }
  /// The parameter as a tape leaf; its gradient accumulates into the store without a copy.
  Var var() const;
  bool defined() const { return store_ != nullptr; }

 private:
  ParamStore* store_ = nullptr;
  std::size_t index_ = 0;
};

class ParamStore {
 public:
  ParamStore() = default;
  ParamStore(const ParamStore&) = delete;
  ParamStore& operator=(const ParamStore&) = delete;

  /// Adds a zero-initialised parameter. Names must be unique.
  Parameter add(const std::string& name, Index rows, Index cols);

  std::size_t size() const { return value_.size(); }  ///< total number of scalars
  const std::vector<ParamInfo>& params() const { return params_; }
  Parameter param(std::size_t i) { return Parameter(this, i); }
  /// Throws std::out_of_range naming the parameter when it does not exist.
  Parameter find(const std::string& name);

  Real* values() { return value_.data(); }
  Real* grads() { return grad_.data(); }
  Real* adam_m() { return m_.data(); }
  Real* adam_v() { return v_.data(); }
  const Real* values() const { return value_.data(); }
  /// All values, e.g. to declare them constant for a step (ad::ConstantOperandScope).
  std::span<const Real> value_span() const { return {value_.data(), value_.size()}; }
  const Real* grads() const { return grad_.data(); }
  const Real* adam_m() const { return m_.data(); }
  const Real* adam_v() const { return v_.data(); }

  void zero_grad();
  /// When false, tape leaves of this store carry no gradient (e.g. D frozen during the G step).
  void set_requires_grad(bool on) { requires_grad_ = on; }
  bool requires_grad() const { return requires_grad_; }

 private:
  // 64-byte aligned, and every parameter starts on a 64-byte boundary (padding between them is
  // zero and stays zero: its gradient is 0, so Adam leaves it). Eigen's vectorised reductions
  // peel a different number of leading scalars depending on an address's alignment, so without
  // this the last bits of a sum could differ between two processes, and a resumed run would not
  // reproduce an uninterrupted one exactly.
  template <class T>
  using AlignedVector = std::vector<T, Eigen::aligned_allocator<T>>;
  AlignedVector<Real> value_, grad_, m_, v_;
  std::vector<ParamInfo> params_;
  bool requires_grad_ = true;
};

}  // namespace ad
SUHMO_END
