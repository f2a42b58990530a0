#include "autograd/params.hpp"

#include <algorithm>
#include <stdexcept>

SUHMO_BEGIN
namespace ad {

const ParamInfo& Parameter::info() const { return store_->params()[index_]; }

MatMap Parameter::value() const {
  const ParamInfo& p = info();
  return MatMap(store_->values() + p.offset, p.rows, p.cols);
}

MatMap Parameter::grad() const {
  const ParamInfo& p = info();
  return MatMap(store_->grads() + p.offset, p.rows, p.cols);
}

Var Parameter::var() const {
  const ParamInfo& p = info();
  Real* grad = store_->requires_grad() ? store_->grads() + p.offset : nullptr;
  return tape().external(store_->values() + p.offset, grad, p.rows, p.cols);
}

Parameter ParamStore::add(const std::string& name, Index rows, Index cols) {
  if (rows <= 0 || cols <= 0) throw std::invalid_argument("parameter " + name + ": empty shape " + shape_str(rows, cols));
  for (const ParamInfo& p : params_)
    if (p.name == name) throw std::invalid_argument("parameter " + name + " is defined twice");
  constexpr std::size_t kAlign = 64 / sizeof(Real);  // elements per 64 bytes
  std::size_t offset = (value_.size() + kAlign - 1) / kAlign * kAlign;
  std::size_t n = static_cast<std::size_t>(rows * cols);
  value_.resize(offset + n, Real(0));
  grad_.resize(offset + n, Real(0));
  m_.resize(offset + n, Real(0));
  v_.resize(offset + n, Real(0));
  params_.push_back({name, rows, cols, offset});
  return Parameter(this, params_.size() - 1);
}

Parameter ParamStore::find(const std::string& name) {
  for (std::size_t i = 0; i < params_.size(); ++i)
    if (params_[i].name == name) return Parameter(this, i);
  throw std::out_of_range("no parameter named '" + name + "'");
}

void ParamStore::zero_grad() { std::fill(grad_.begin(), grad_.end(), Real(0)); }

}  // namespace ad
SUHMO_END
