#include "tests/gradcheck.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace suhmo::test {

using namespace suhmo::ad;

Mat randn(Index rows, Index cols, std::mt19937_64& rng, double stddev) {
  std::normal_distribution<double> n(0.0, stddev);
  Mat m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
  return m;
}

Mat uniform(Index rows, Index cols, std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  Mat m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

namespace {

struct Evaluation {
  std::vector<Mat> grads;
  Mat output;
};

/// Forward f on fresh leaves, seed the output gradient with `upstream`, run backward.
/// `prefill` is added to every input gradient before backward (accumulation check).
Evaluation run_backward(const GradFn& f, const std::vector<Mat>& inputs, const Mat* upstream, double prefill) {
  tape().clear();
  std::vector<Var> xs;
  for (const Mat& m : inputs) {
    Var x = tape().variable(m);
    x.grad().setConstant(prefill);
    xs.push_back(x);
  }
  Var y = f(xs);
  Evaluation e;
  e.output = y.val();
  if (upstream != nullptr && y.requires_grad()) {
    y.grad() += *upstream;
    tape().backward_from_seeded(y);
  }
  for (const Var& x : xs) e.grads.push_back(x.grad());
  tape().clear();
  return e;
}

double weighted_output(const GradFn& f, const std::vector<Mat>& inputs, const Mat& upstream) {
  NoGrad no_grad;
  TapeScope scope;
  std::vector<Var> xs;
  for (const Mat& m : inputs) xs.push_back(tape().constant(m));
  Var y = f(xs);
  return (y.val().array() * upstream.array()).sum();
}

std::string where(Index flat, const Mat& m) {
  return "element " + std::to_string(flat) + " (row " + std::to_string(flat / m.cols()) + ", col " +
         std::to_string(flat % m.cols()) + ")";
}

}  // namespace

GradcheckReport gradcheck(const std::string& name, const GradFn& f, const std::vector<Mat>& inputs,
                          const GradcheckOptions& o) {
  GradcheckReport r;
  std::ostringstream msg;
  msg.precision(12);
  auto fail = [&](const std::string& why) {
    r.ok = false;
    msg << name << ": " << why << "\n";
  };

  std::mt19937_64 rng(o.seed);
  Mat probe = run_backward(f, inputs, nullptr, 0.0).output;
  if (!probe.allFinite()) fail("forward output is not finite");
  Mat upstream = randn(probe.rows(), probe.cols(), rng);

  Evaluation first = run_backward(f, inputs, &upstream, 0.0);
  Evaluation second = run_backward(f, inputs, &upstream, 0.0);
  Mat zero = Mat::Zero(upstream.rows(), upstream.cols());
  Evaluation zeroed = run_backward(f, inputs, &zero, 0.0);
  Evaluation accumulated = run_backward(f, inputs, &upstream, 1.0);

  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const std::string input = "input " + std::to_string(i) + " " + shape_str(inputs[i].rows(), inputs[i].cols());
    const Mat& a = first.grads[i];
    if (!a.allFinite()) fail(input + ": analytical gradient is not finite");
    if (!(a.array() == second.grads[i].array()).all()) fail(input + ": a second backward pass gave different gradients (not reentrant)");
    if (!(zeroed.grads[i].array() == 0).all()) fail(input + ": a zero upstream gradient gave a non-zero input gradient");
    Mat expected = a.array() + 1.0;
    if (((accumulated.grads[i] - expected).array().abs() > 1e-12 * (1.0 + a.array().abs())).any())
      fail(input + ": backward does not accumulate into a pre-filled gradient (assigns instead of +=?)");

    // Coordinates to check: all, or a seeded sample.
    std::vector<Index> coords(static_cast<std::size_t>(inputs[i].size()));
    std::iota(coords.begin(), coords.end(), Index(0));
    if (static_cast<int>(coords.size()) > o.max_coords) {
      std::shuffle(coords.begin(), coords.end(), rng);
      coords.resize(static_cast<std::size_t>(o.max_coords));
      std::sort(coords.begin(), coords.end());
    }
    std::vector<Mat> x = inputs;
    double worst_excess = 0;
    Index worst = -1;
    double worst_a = 0, worst_n = 0;
    std::ostringstream pairs;
    int shown = 0;
    for (Index c : coords) {
      double saved = x[i].data()[c];
      x[i].data()[c] = saved + o.eps;
      double plus = weighted_output(f, x, upstream);
      x[i].data()[c] = saved - o.eps;
      double minus = weighted_output(f, x, upstream);
      x[i].data()[c] = saved;
      double n = (plus - minus) / (2 * o.eps);
      double an = a.data()[c];
      double excess = std::abs(an - n) - (o.atol + o.rtol * std::abs(n));
      if (shown < 5) {
        pairs << "  [" << c << "] analytical " << an << "  numerical " << n << "\n";
        ++shown;
      }
      if (excess > worst_excess || !std::isfinite(n)) {
        worst_excess = std::isfinite(n) ? excess : INFINITY;
        worst = c;
        worst_a = an;
        worst_n = n;
      }
    }
    if (worst >= 0) {
      std::ostringstream w;
      w.precision(12);
      w << input << ": gradient mismatch at " << where(worst, inputs[i]) << ": analytical " << worst_a
        << ", numerical " << worst_n << "\n first pairs:\n"
        << pairs.str();
      fail(w.str());
    }
  }
  if (r.ok) msg << name << ": ok (" << inputs.size() << " inputs)";
  r.message = msg.str();
  return r;
}

}  // namespace suhmo::test
