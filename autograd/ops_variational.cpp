// Ops of variational models (ACTOR, HiT-DVAE): the reparameterised Gaussian sample and the KL
// divergences of diagonal Gaussians, which are parameterised by a mean mu and a log-variance lv
// (σ² = e^lv). The noise of a sample is an input, so the op itself is deterministic and its
// gradient checks like any other; the caller draws the noise.
#include <cmath>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

namespace {
void check_same(const char* op, const Var& a, const Var& b, const char* what) {
  SUHMO_CHECK_SHAPE(a.rows() == b.rows() && a.cols() == b.cols(), op,
                    std::string(what) + " shapes differ: " + shape_str(a) + " vs " + shape_str(b));
}
}  // namespace

/// z = mu + e^(lv/2) * eps   (Kingma & Welling's reparameterisation), element-wise.
/// dmu += dz;  dlv += dz * eps * e^(lv/2) / 2;  deps += dz * e^(lv/2).   mu, lv, eps (R,C) -> (R,C).
Var gaussian_sample(Var mu, Var logvar, Var eps) {
  check_same("gaussian_sample", mu, logvar, "mu and logvar");
  check_same("gaussian_sample", mu, eps, "mu and eps");
  const Index R = mu.rows(), C = mu.cols();
  MatMap z = tape().new_value(R, C);
  MatMap sigma(tape().scratch(R * C), R, C);
  sigma.array() = (Real(0.5) * logvar.val().array()).exp();
  z.array() = mu.val().array() + sigma.array() * eps.val().array();
  return make_op("gaussian_sample", z, {mu, logvar, eps}, [mu, logvar, eps, sigma](const Node& n) {
    auto dz = n.gradient().array();
    if (mu.requires_grad()) mu.grad().array() += dz;
    if (logvar.requires_grad()) logvar.grad().array() += Real(0.5) * dz * eps.val().array() * sigma.array();
    if (eps.requires_grad()) eps.grad().array() += dz * sigma.array();
  });
}
SUHMO_REGISTER_OP("gaussian_sample");

/// KL( N(mu, e^lv) || N(0, I) ) per row, averaged over the R rows (samples or steps):
///   y = (1/R) sum_ij (e^lv_ij + mu_ij^2 - 1 - lv_ij) / 2.
/// dmu += dy mu / R;  dlv += dy (e^lv - 1) / (2R).   mu, lv (R,C) -> (1,1).
Var kl_standard_normal(Var mu, Var logvar) {
  check_same("kl_standard_normal", mu, logvar, "mu and logvar");
  const Real inv_rows = Real(1) / static_cast<Real>(mu.rows());
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = Real(0.5) * inv_rows *
            (logvar.val().array().exp() + mu.val().array().square() - Real(1) - logvar.val().array()).sum();
  return make_op("kl_standard_normal", y, {mu, logvar}, [mu, logvar, inv_rows](const Node& n) {
    const Real g = n.gradient()(0, 0) * inv_rows;
    if (mu.requires_grad()) mu.grad() += g * mu.val();
    if (logvar.requires_grad()) logvar.grad().array() += Real(0.5) * g * (logvar.val().array().exp() - Real(1));
  });
}
SUHMO_REGISTER_OP("kl_standard_normal");

/// KL( q || p ) of diagonal Gaussians q = N(mu_q, e^lq), p = N(mu_p, e^lp) per row, averaged
/// over the R rows:  y = (1/R) sum_ij (lp - lq + (e^lq + (mu_q - mu_p)^2) e^-lp - 1) / 2.
/// With d = mu_q - mu_p:  dmu_q += dy d e^-lp / R;  dmu_p -= the same;
///   dlq += dy (e^(lq - lp) - 1) / (2R);  dlp += dy (1 - (e^lq + d^2) e^-lp) / (2R).
/// All four (R,C) -> (1,1). Zero, with zero gradient, when q equals p.
Var kl_diag_gaussians(Var mu_q, Var logvar_q, Var mu_p, Var logvar_p) {
  check_same("kl_diag_gaussians", mu_q, logvar_q, "mu_q and logvar_q");
  check_same("kl_diag_gaussians", mu_q, mu_p, "mu_q and mu_p");
  check_same("kl_diag_gaussians", mu_q, logvar_p, "mu_q and logvar_p");
  const Index R = mu_q.rows(), C = mu_q.cols();
  const Real inv_rows = Real(1) / static_cast<Real>(R);
  // inv_p = e^-lp and ratio = (e^lq + d^2) e^-lp, kept for the backward pass.
  MatMap inv_p(tape().scratch(R * C), R, C);
  MatMap ratio(tape().scratch(R * C), R, C);
  inv_p.array() = (-logvar_p.val().array()).exp();
  ratio.array() = (logvar_q.val().array().exp() + (mu_q.val() - mu_p.val()).array().square()) * inv_p.array();
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = Real(0.5) * inv_rows * (logvar_p.val().array() - logvar_q.val().array() + ratio.array() - Real(1)).sum();
  return make_op("kl_diag_gaussians", y, {mu_q, logvar_q, mu_p, logvar_p},
                 [mu_q, logvar_q, mu_p, logvar_p, inv_p, ratio, inv_rows](const Node& n) {
                   const Real g = n.gradient()(0, 0) * inv_rows;
                   if (mu_q.requires_grad() || mu_p.requires_grad()) {
                     auto dmu = g * (mu_q.val() - mu_p.val()).array() * inv_p.array();
                     if (mu_q.requires_grad()) mu_q.grad().array() += dmu;
                     if (mu_p.requires_grad()) mu_p.grad().array() -= dmu;
                   }
                   if (logvar_q.requires_grad())
                     logvar_q.grad().array() += Real(0.5) * g * (logvar_q.val().array().exp() * inv_p.array() - Real(1));
                   if (logvar_p.requires_grad()) logvar_p.grad().array() += Real(0.5) * g * (Real(1) - ratio.array());
                 });
}
SUHMO_REGISTER_OP("kl_diag_gaussians");

}  // namespace ad
SUHMO_END
