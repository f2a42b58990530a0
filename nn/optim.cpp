// Adam, StepLR and gradient clipping over a ParamStore's flat arrays (see optim.hpp).
#include "nn/optim.hpp"

#include "autograd/gemm.hpp"
#include "autograd/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

SUHMO_BEGIN
namespace nn {

namespace {

// Reductions are split into chunks of a fixed size (not one per thread), and the partial sums
// are added in chunk order, so the norm is bitwise the same with 1 or 2 OpenMP threads.
constexpr std::size_t kChunk = 4096;

std::size_t chunk_count(std::size_t n) { return (n + kChunk - 1) / kChunk; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Adam
// ---------------------------------------------------------------------------------------------

Adam::Adam(ad::ParamStore& store, const AdamOptions& options)
    : store_(&store), options_(options), size_(store.size()) {
  if (!(options.lr >= 0)) throw std::invalid_argument("Adam: lr must be >= 0, got " + std::to_string(options.lr));
  if (!(options.beta1 >= 0 && options.beta1 < 1) || !(options.beta2 >= 0 && options.beta2 < 1))
    throw std::invalid_argument("Adam: betas must be in [0, 1), got (" + std::to_string(options.beta1) + ", " +
                                std::to_string(options.beta2) + ")");
  if (!(options.eps > 0)) throw std::invalid_argument("Adam: eps must be > 0");
}

void Adam::set_step_count(std::int64_t t) {
  if (t < 0) throw std::invalid_argument("Adam: negative step count " + std::to_string(t));
  step_ = t;
}

void Adam::reset() {
  step_ = 0;
  std::fill(store_->adam_m(), store_->adam_m() + store_->size(), Real(0));
  std::fill(store_->adam_v(), store_->adam_v() + store_->size(), Real(0));
}

void Adam::step() {
  if (store_->size() != size_)
    throw std::logic_error("Adam: the parameter store grew from " + std::to_string(size_) + " to " +
                           std::to_string(store_->size()) + " scalars after the optimiser was created");
  if (ad::declared_constant(store_->values(), store_->size()))
    throw std::logic_error("Adam: step inside an ad::ConstantOperandScope that declares these parameters constant");
  ++step_;
  const double t = static_cast<double>(step_);
  // The scalar factors are formed in double, as PyTorch forms them in Python floats.
  const double bias_correction1 = 1.0 - std::pow(options_.beta1, t);
  const double bias_correction2 = 1.0 - std::pow(options_.beta2, t);
  const Real step_size = static_cast<Real>(options_.lr / bias_correction1);
  const Real bc2_sqrt = static_cast<Real>(std::sqrt(bias_correction2));
  const Real b1 = static_cast<Real>(options_.beta1), b2 = static_cast<Real>(options_.beta2);
  const Real one_minus_b1 = static_cast<Real>(1.0 - options_.beta1);
  const Real one_minus_b2 = static_cast<Real>(1.0 - options_.beta2);
  const Real eps = static_cast<Real>(options_.eps);

  Real* __restrict p = store_->values();
  const Real* __restrict g = store_->grads();
  Real* __restrict m = store_->adam_m();
  Real* __restrict v = store_->adam_v();
  const Index n = static_cast<Index>(size_);
  // Element-wise, so any schedule is deterministic. The expression order mirrors ATen's kernels
  // (mul_+add_, addcmul_, sqrt/div/add_, addcdiv_) so float64 results agree to the last bits.
  // Chunks of a plain loop, so the compiler vectorises it (sqrt and division stay IEEE).
  constexpr Index kChunk = 4096;
  ad::parallel_for((n + kChunk - 1) / kChunk, n >= ad::kParallelElements, [&](Index chunk) {
    const Index end = std::min(n, (chunk + 1) * kChunk);
    for (Index i = chunk * kChunk; i < end; ++i) {
      m[i] = m[i] * b1 + g[i] * one_minus_b1;
      v[i] = v[i] * b2 + one_minus_b2 * g[i] * g[i];
      const Real denom = std::sqrt(v[i]) / bc2_sqrt + eps;
      p[i] = p[i] + (-step_size) * m[i] / denom;
    }
  });
}

// ---------------------------------------------------------------------------------------------
// StepLR
// ---------------------------------------------------------------------------------------------

StepLR::StepLR(double base_lr, std::int64_t step_size, double gamma)
    : base_lr_(base_lr), step_size_(step_size), gamma_(gamma) {
  if (step_size <= 0) throw std::invalid_argument("StepLR: step_size must be > 0, got " + std::to_string(step_size));
}

double StepLR::lr_at(std::int64_t iteration) const {
  if (iteration < 0) throw std::invalid_argument("StepLR: negative iteration " + std::to_string(iteration));
  return base_lr_ * std::pow(gamma_, static_cast<double>(iteration / step_size_));
}

// ---------------------------------------------------------------------------------------------
// Gradient norm and clipping
// ---------------------------------------------------------------------------------------------

double global_grad_norm(const ad::ParamStore& store) {
  const Real* g = store.grads();
  const std::size_t n = store.size();
  const std::ptrdiff_t chunks = static_cast<std::ptrdiff_t>(chunk_count(n));
  // Kept between calls so a training step allocates nothing (it only grows with the store).
  thread_local std::vector<double> partial;
  partial.assign(static_cast<std::size_t>(chunks), 0.0);
  double* parts = partial.data();  // the calling thread's buffer (worker threads have their own thread_locals)
  ad::parallel_for(chunks, chunks > 1, [&](Index c) {
    const std::size_t lo = static_cast<std::size_t>(c) * kChunk, hi = std::min(n, lo + kChunk);
    double s = 0;
    for (std::size_t i = lo; i < hi; ++i) s += static_cast<double>(g[i]) * static_cast<double>(g[i]);
    parts[c] = s;
  });
  double total = 0;
  for (double s : partial) total += s;
  return std::sqrt(total);
}

double clip_grad_norm(ad::ParamStore& store, double max_norm) {
  if (!(max_norm > 0)) throw std::invalid_argument("clip_grad_norm: max_norm must be > 0");
  const double norm = global_grad_norm(store);
  if (!std::isfinite(norm)) return norm;
  const double coef = max_norm / (norm + 1e-6);  // the 1e-6 keeps a zero gradient finite
  if (coef < 1.0) {
    const Real c = static_cast<Real>(coef);
    Real* g = store.grads();
    const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(store.size());
    ad::parallel_for(n, n >= ad::kParallelElements, [&](Index i) { g[i] *= c; });
  }
  return norm;
}

}  // namespace nn
SUHMO_END
