// float32 vs float64 on the same benchmark iteration: the float64 build initialises the weights,
// the float32 build starts from the same values (rounded), both see the same data, noise and
// windows (drawn in double precision by the model), and the losses, gradients and updated
// weights are compared. Linked only into `suhmo_bench`, which holds both precisions.
#include <algorithm>
#include <cmath>

#include "bench/hooks.hpp"

namespace suhmo {
inline namespace real_f32 {
namespace bench {
bench_hooks::OneIteration one_iteration(int, int, std::uint64_t, const std::vector<double>*, const std::vector<double>*);
}
}  // namespace real_f32
inline namespace real_f64 {
namespace bench {
bench_hooks::OneIteration one_iteration(int, int, std::uint64_t, const std::vector<double>*, const std::vector<double>*);
}
}  // namespace real_f64
}  // namespace suhmo

namespace suhmo::bench_hooks {

namespace {
double max_abs(const std::vector<double>& a) {
  double m = 0;
  for (double x : a) m = std::max(m, std::abs(x));
  return m;
}
double max_rel(const std::vector<double>& x, const std::vector<double>& ref) {
  double m = 0;
  for (std::size_t i = 0; i < x.size(); ++i) m = std::max(m, std::abs(x[i] - ref[i]));
  return m / std::max(max_abs(ref), 1e-300);
}
double norm_rel(const std::vector<double>& x, const std::vector<double>& ref) {
  double d = 0, n = 0;
  for (std::size_t i = 0; i < x.size(); ++i) d += (x[i] - ref[i]) * (x[i] - ref[i]), n += ref[i] * ref[i];
  return std::sqrt(d / std::max(n, 1e-300));
}
std::vector<double> minus(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> r(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) r[i] = a[i] - b[i];
  return r;
}
}  // namespace

PrecisionReport precision_check(int hidden, int batch, std::uint64_t seed) {
  OneIteration r64 = real_f64::bench::one_iteration(hidden, batch, seed, nullptr, nullptr);
  OneIteration r32 = real_f32::bench::one_iteration(hidden, batch, seed, &r64.g_init, &r64.d_init);
  PrecisionReport p;
  p.d_loss32 = r32.d_loss, p.d_loss64 = r64.d_loss, p.g_loss32 = r32.g_loss, p.g_loss64 = r64.g_loss;
  p.loss_rel = std::max(std::abs(r32.d_loss - r64.d_loss) / std::abs(r64.d_loss),
                        std::abs(r32.g_loss - r64.g_loss) / std::abs(r64.g_loss));
  p.d_grad_rel = max_rel(r32.d_grad, r64.d_grad);
  p.g_grad_rel = max_rel(r32.g_grad, r64.g_grad);
  p.d_grad_norm_rel = norm_rel(r32.d_grad, r64.d_grad);
  p.g_grad_norm_rel = norm_rel(r32.g_grad, r64.g_grad);
  // The update is tiny (lr 1e-5..2e-5) next to the weights: compare the steps, not the weights.
  std::vector<double> step64 = minus(r64.g_after, r64.g_init), step32 = minus(r32.g_after, r32.g_init);
  std::vector<double> dstep64 = minus(r64.d_after, r64.d_init), dstep32 = minus(r32.d_after, r32.d_init);
  step64.insert(step64.end(), dstep64.begin(), dstep64.end());
  step32.insert(step32.end(), dstep32.begin(), dstep32.end());
  p.param_rel = max_rel(step32, step64);
  return p;
}

}  // namespace suhmo::bench_hooks
