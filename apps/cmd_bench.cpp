// suhmo bench: times the PyTorch peer's training iteration (bench/peer_gan.hpp) on the engine, the
// machine's fp32 peak, generation throughput of the streaming API, and (as an extra) the SUHMo
// trainer's own step. See docs/performance.md and bench/run_vs_torch.sh.
#include <cxxopts.hpp>
#include <omp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <numeric>
#include <optional>
#include <random>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "apps/command.hpp"
#include "apps/run_dir.hpp"
#include "autograd/gemm.hpp"
#include "autograd/gemm_onednn.hpp"
#include "autograd/ops.hpp"
#include "bench/hooks.hpp"
#include "bench/peer_gan.hpp"
#include "data/synth.hpp"
#include "dist/process_group.hpp"
#include "io/atomic_file.hpp"
#include "models/animator.hpp"
#include "models/trainer.hpp"

namespace suhmo::cli {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// ---- machine load: like the peer's foreign_cpu_s -----------------------------------------------
double machine_busy_s() {
  std::ifstream f("/proc/stat");
  std::string cpu;
  long long user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0;
  f >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq;
  return static_cast<double>(user + nice + system + irq + softirq) / static_cast<double>(sysconf(_SC_CLK_TCK));
}
double self_cpu_s() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return static_cast<double>(r.ru_utime.tv_sec + r.ru_stime.tv_sec) + 1e-6 * static_cast<double>(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}
double peak_rss_mb() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return static_cast<double>(r.ru_maxrss) / 1024.0;
}
std::int64_t heap_blocks() { return bench_hooks::heap_allocations ? bench_hooks::heap_allocations() : -1; }

struct LoadMeter {
  double busy0 = machine_busy_s(), self0 = self_cpu_s();
  Clock::time_point t0 = Clock::now();
  double foreign() const { return (machine_busy_s() - busy0) - (self_cpu_s() - self0); }
  double self() const { return self_cpu_s() - self0; }
  double wall() const { return seconds_since(t0); }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// ---- fp32 peak ---------------------------------------------------------------------------------
// Independent FMA chains on 16-float vectors (one zmm register each with -march=native on an
// AVX-512 machine): 2 flops x 16 lanes x chains per iteration, one thread per OpenMP thread.
typedef float v16 __attribute__((vector_size(64)));
double fma_peak_gflops(int threads, double seconds) {
  constexpr int kChains = 16;
  const long long iters = 1 << 22;
  double best = 0;
  for (int rep = 0; rep < 3; ++rep) {
    double total_flops = 0;
    auto t0 = Clock::now();
#pragma omp parallel num_threads(threads) reduction(+ : total_flops)
    {
      v16 acc[kChains];
      v16 a, b;
      for (int l = 0; l < 16; ++l) a[l] = 0.999999f, b[l] = 1e-7f;
      for (int c = 0; c < kChains; ++c)
        for (int l = 0; l < 16; ++l) acc[c][l] = static_cast<float>(c + l);
      long long n = 0;
      auto start = Clock::now();
      do {
        for (long long i = 0; i < iters / 64; ++i) {
#pragma GCC unroll 16
          for (int c = 0; c < kChains; ++c) acc[c] = acc[c] * a + b;
        }
        n += iters / 64;
      } while (seconds_since(start) < seconds / 3);
      float sink = 0;
      for (int c = 0; c < kChains; ++c) sink += acc[c][0];
      if (sink == 12345.f) std::printf(" ");  // keep the chains alive
      total_flops += 2.0 * 16 * kChains * static_cast<double>(n);
    }
    best = std::max(best, total_flops / seconds_since(t0) / 1e9);
  }
  return best;
}

double eigen_sgemm_gflops(int m, int k, int n, double seconds) {
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(m, k), b = Eigen::MatrixXf::Random(k, n), c(m, n);
  c.noalias() = a * b;
  double best = 0, spent = 0;
  while (spent < seconds) {
    auto t0 = Clock::now();
    c.noalias() = a * b;
    double s = seconds_since(t0);
    spent += s;
    best = std::max(best, 2.0 * m * k * n / s / 1e9);
  }
  return best;
}

// ---- JSON ----------------------------------------------------------------------------------------
struct Json {
  std::ostringstream o;
  bool first = true;
  Json() { o << "{"; }
  void key(const std::string& k) {
    o << (first ? "" : ", ") << "\"" << k << "\": ";
    first = false;
  }
  void num(const std::string& k, double v) {
    key(k);
    if (std::isfinite(v))
      o << v;
    else
      o << "null";
  }
  void str(const std::string& k, const std::string& v) {
    key(k);
    o << "\"" << v << "\"";
  }
  void raw(const std::string& k, const std::string& v) {
    key(k);
    o << v;
  }
  std::string done() { return o.str() + "}"; }
};
std::string json_array(const std::vector<double>& v, int precision = 6) {
  std::ostringstream o;
  o.precision(precision);
  o << "[";
  for (std::size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
  return o.str() + "]";
}

std::vector<bench::Window> read_windows(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot read the window file");
  std::vector<bench::Window> w;
  Index start = 0, tau = 0;
  while (f >> start >> tau) w.push_back({start, tau});
  return w;
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

// ---- the GEMM back ends on the benchmark's product shapes ------------------------------------------
/// Shapes of the peer iteration at H=1024, B=120 (m x n x k, op(A) / op(B) transposed): the G's
/// recurrent step forward (x W^T) and backward (dY W), the D's whole-sequence products (B T rows),
/// their weight gradients (dY^T X), and the frame D's 256-wide layers.
struct GemmShape {
  Index m, n, k;
  bool ta, tb;
  bool kept;  // B declared constant and used before in the scope (the G step's weights)
};
constexpr GemmShape kGemmShapes[] = {
    {120, 4096, 1024, false, true, true},   {120, 1024, 4096, false, false, true}, {32, 4096, 1024, false, true, true},
    {120, 4096, 1024, false, true, false},  {4800, 4096, 1024, false, true, false}, {4800, 1024, 4096, false, false, false},
    {4096, 1024, 4800, true, false, false}, {4800, 256, 408, false, true, false},   {256, 408, 4800, true, false, false},
};

/// GFLOP/s (best of 4 rounds of ~0.1 s) and heap blocks per call of each available back end.
void bench_gemm_shapes(Json& js, bool quiet) {
  std::vector<ad::GemmBackend> backends;
  for (ad::GemmBackend b : {ad::GemmBackend::avx512, ad::GemmBackend::onednn, ad::GemmBackend::eigen})
    if (ad::gemm_backend_available(b)) backends.push_back(b);
  std::ostringstream rows;
  if (!quiet) {
    std::printf("| m x n x k | op(A), op(B) | B kept |");
    for (ad::GemmBackend b : backends) std::printf(" %s GFLOP/s (blocks/call) |", ad::gemm_backend_name(b));
    std::printf("\n|---|---|---|");
    for (std::size_t i = 0; i < backends.size(); ++i) std::printf("---|");
    std::printf("\n");
  }
  std::mt19937 rng(5);
  std::normal_distribution<float> normal;
  for (const GemmShape& s : kGemmShapes) {
    Mat A(s.ta ? s.k : s.m, s.ta ? s.m : s.k), B(s.tb ? s.n : s.k, s.tb ? s.k : s.n), C(s.m, s.n);
    for (Mat* x : {&A, &B})
      for (Index i = 0; i < x->size(); ++i) x->data()[i] = normal(rng);
    const ad::GemmOperand a = ad::operand(A, s.ta), b = ad::operand(B, s.tb);
    const double flops = 2.0 * static_cast<double>(s.m * s.n * s.k);
    const int calls = std::max(3, static_cast<int>(2e10 / flops / 4));
    std::vector<double> best(backends.size(), 0.0), blocks(backends.size(), 0.0);
    for (int round = 0; round < 4; ++round)
      for (std::size_t i = 0; i < backends.size(); ++i) {
        ad::GemmBackendScope backend(backends[i]);
        std::optional<ad::ConstantOperandScope> scope;
        if (s.kept) scope.emplace(std::initializer_list<std::span<const Real>>{{B.data(), static_cast<std::size_t>(B.size())}});
        for (int warm = 0; warm < 2; ++warm) ad::gemm(a, b, C, false);
        const std::int64_t blocks0 = heap_blocks();
        auto t0 = Clock::now();
        for (int c = 0; c < calls; ++c) ad::gemm(a, b, C, false);
        const double sec = seconds_since(t0);
        best[i] = std::max(best[i], flops * calls / sec / 1e9);
        blocks[i] = blocks0 >= 0 ? static_cast<double>(heap_blocks() - blocks0) / calls : NAN;
      }
    if (!quiet) {
      std::printf("| %ld x %ld x %ld | %s, %s | %s |", static_cast<long>(s.m), static_cast<long>(s.n), static_cast<long>(s.k),
                  s.ta ? "T" : "N", s.tb ? "T" : "N", s.kept ? "yes" : "no");
      for (std::size_t i = 0; i < backends.size(); ++i) std::printf(" %.1f (%.1f) |", best[i], blocks[i]);
      std::printf("\n");
    }
    for (std::size_t i = 0; i < backends.size(); ++i)
      rows << (rows.tellp() > 0 ? ", " : "") << "{\"m\": " << s.m << ", \"n\": " << s.n << ", \"k\": " << s.k << ", \"ta\": " << s.ta
           << ", \"tb\": " << s.tb << ", \"kept\": " << s.kept << ", \"backend\": \"" << ad::gemm_backend_name(backends[i])
           << "\", \"gflops\": " << best[i] << ", \"blocks_per_call\": " << (std::isfinite(blocks[i]) ? blocks[i] : -1) << "}";
  }
  js.raw("gemm_shapes", "[" + rows.str() + "]");
}

// ---- the peer's iteration ------------------------------------------------------------------------
void bench_peer_step(Json& js, Index H, Index B, int untimed_iters, int iters, double peak, const std::string& windows_file,
                     bool reuse_packed, bool quiet) {
  bench::PeerConfig cfg;
  cfg.hidden = H;
  cfg.batch = B;
  cfg.reuse_packed_weights = reuse_packed;
  js.num("reuse_packed_weights", reuse_packed ? 1 : 0);
  bench::PeerGAN gan(cfg);
  if (!windows_file.empty()) gan.preset_windows(read_windows(windows_file));
  std::vector<double> untimed_ms;
  for (int i = 0; i < untimed_iters; ++i) {
    auto t0 = Clock::now();
    gan.iteration();
    untimed_ms.push_back(1e3 * seconds_since(t0));
  }
  // Steady state means every buffer at its final size: the tape's arena grows with the longest
  // window, and a weight is kept in packed form for the thin products of the shortest ones. A
  // drawn warm-up may meet neither, so it ends with both (outside the window draws, which stay
  // those of the peer's run).
  if (untimed_iters > 0)
    for (Index tau : {bench::kShortestWindow, cfg.frames}) {
      auto t0 = Clock::now();
      gan.iteration_at(tau);
      untimed_ms.push_back(1e3 * seconds_since(t0));
    }
  std::vector<double> ms, flops, taus;
  ms.reserve(static_cast<std::size_t>(iters));
  flops.reserve(static_cast<std::size_t>(iters));
  taus.reserve(static_cast<std::size_t>(4 * iters));
  bench::StepResult last;
  LoadMeter load;
  const std::int64_t blocks0 = heap_blocks();
  if (const char* t = std::getenv("SUHMO_BENCH_TRACE_ALLOCS"); t && bench_hooks::trace_allocations)
    bench_hooks::trace_allocations(std::atoi(t));
  for (int i = 0; i < iters; ++i) {
    bench::IterWindows w;
    auto t0 = Clock::now();
    last = gan.iteration(&w);
    ms.push_back(1e3 * seconds_since(t0));
    flops.push_back(bench::iteration_gemm_flops(cfg, w));
    for (const bench::Window& x : {w.d[0], w.d[1], w.g[0], w.g[1]}) taus.push_back(static_cast<double>(x.tau));
  }
  const std::int64_t blocks1 = heap_blocks();
  const double foreign = load.foreign(), self = load.self(), wall = load.wall();
  const double total_ms = std::accumulate(ms.begin(), ms.end(), 0.0);
  const double gflops = std::accumulate(flops.begin(), flops.end(), 0.0) / (total_ms * 1e-3) / 1e9;
  js.num("H", static_cast<double>(H));
  js.num("B", static_cast<double>(B));
  js.num("T", static_cast<double>(cfg.frames));
  js.num("iters", iters);
  js.num("untimed_iters", untimed_iters);
  js.num("median_ms", median(ms));
  js.num("min_ms", *std::min_element(ms.begin(), ms.end()));
  js.num("max_ms", *std::max_element(ms.begin(), ms.end()));
  js.raw("times_ms", json_array(ms, 5));
  js.raw("untimed_ms", json_array(untimed_ms, 5));
  js.raw("taus", json_array(taus, 3));
  js.num("gemm_gflop_per_iter_mean", std::accumulate(flops.begin(), flops.end(), 0.0) / iters / 1e9);
  js.num("gemm_gflops", gflops);
  js.num("peak_gflops", peak);
  js.num("peak_share", peak > 0 ? gflops / peak : NAN);
  js.num("peak_rss_mb", peak_rss_mb());
  // Where the memory is: the tape's arena (every intermediate of a step), the packed weights.
  js.num("tape_reserved_mb", static_cast<double>(ad::tape().arena().bytes_reserved()) / (1 << 20));
  js.num("params_mb", static_cast<double>(4 * (gan.g_params().size() + gan.d_params().size()) * sizeof(Real)) / (1 << 20));
  js.num("packed_operands", static_cast<double>(ad::packed_operand_count()));
  js.num("packed_operands_mb", static_cast<double>(ad::packed_operand_bytes()) / (1 << 20));
  js.num("onednn_packed_weights_mb", static_cast<double>(ad::onednn_packed_weight_bytes()) / (1 << 20));
  js.num("onednn_primitives", static_cast<double>(ad::onednn_primitive_count()));
  js.num("heap_allocs_per_iter", blocks0 >= 0 ? static_cast<double>(blocks1 - blocks0) / iters : NAN);
  js.num("foreign_cpu_s", foreign);
  js.num("self_cpu_s", self);
  js.num("wall_s", wall);
  js.num("d_loss", last.d_loss);
  js.num("g_loss", last.g_loss);
  js.num("params_G", static_cast<double>(gan.g_params().size()));
  js.num("params_D", static_cast<double>(gan.d_params().size()));
  if (!quiet)
    std::printf("H=%ld B=%ld: median %.2f ms/iter (min %.2f), GEMM %.1f GFLOP/s = %.1f%% of %.0f peak, "
                "RSS %.0f MB, %s heap allocs/iter, foreign CPU %.2f s\n",
                static_cast<long>(H), static_cast<long>(B), median(ms), *std::min_element(ms.begin(), ms.end()), gflops,
                peak > 0 ? 100 * gflops / peak : NAN, peak, peak_rss_mb(),
                blocks0 >= 0 ? std::to_string(static_cast<double>(blocks1 - blocks0) / iters).c_str() : "n/a", foreign);
}

// ---- the SUHMo trainer's own step (extra) --------------------------------------------------------
void bench_suhmo_step(Json& js, Index H, Index B, models::Variant variant, int untimed_iters, int iters, bool quiet,
                      dist::ProcessGroup* group) {
  data::SynthOptions so;
  so.clips = 8;
  so.frames = 200;
  so.test_clips = 1;
  models::ModelConfig mc;
  mc.variant = variant;
  mc.hidden = static_cast<int>(H);
  models::TrainConfig tc;
  tc.batch = static_cast<int>(B);
  models::Trainer trainer(mc, tc, data::synthesise(so), group);
  for (int i = 0; i < untimed_iters; ++i) trainer.step();
  std::vector<double> ms, reduce_ms;
  ms.reserve(static_cast<std::size_t>(iters));
  reduce_ms.reserve(static_cast<std::size_t>(iters));
  const std::int64_t blocks0 = heap_blocks();
  if (group) group->reset_timers();
  LoadMeter load;
  for (int i = 0; i < iters; ++i) {
    const double reduce0 = group ? group->average_seconds() : 0;
    auto t0 = Clock::now();
    trainer.step();
    ms.push_back(1e3 * seconds_since(t0));
    reduce_ms.push_back(group ? 1e3 * (group->average_seconds() - reduce0) : 0);
  }
  const double foreign = load.foreign();
  const std::int64_t blocks1 = heap_blocks();
  if (group) {
    // Rank 0's figures; the all-reduce time includes waiting for the slowest rank.
    const double reduce = median(reduce_ms), step = median(ms);
    const double bytes = static_cast<double>(group->average_bytes()) / std::max<std::int64_t>(group->average_calls(), 1);
    js.num("ranks", group->size());
    js.num("allreduce_ms", reduce);
    js.raw("allreduce_times_ms", json_array(reduce_ms, 5));
    js.num("allreduce_share", step > 0 ? reduce / step : NAN);
    js.num("allreduce_calls_per_iter", static_cast<double>(group->average_calls()) / iters);
    js.num("allreduce_mb_per_call", bytes / (1 << 20));
    if (!quiet && group->root())
      std::printf("%d ranks, batch %ld (%ld per rank): all-reduce %.2f ms of %.2f ms per iteration = %.1f%% "
                  "(%.0f calls of %.2f MB per iteration)\n",
                  group->size(), static_cast<long>(B), static_cast<long>(B / group->size()), reduce, step,
                  step > 0 ? 100 * reduce / step : 0.0, static_cast<double>(group->average_calls()) / iters, bytes / (1 << 20));
  }
  js.str("model", "suhmo");
  js.str("variant", models::to_string(variant));
  js.num("H", static_cast<double>(H));
  js.num("B", static_cast<double>(B));
  js.num("median_ms", median(ms));
  js.raw("times_ms", json_array(ms, 5));
  js.num("peak_rss_mb", peak_rss_mb());
  js.num("heap_allocs_per_iter", blocks0 >= 0 ? static_cast<double>(blocks1 - blocks0) / iters : NAN);
  js.num("foreign_cpu_s", foreign);
  if (!quiet)
    std::printf("suhmo %s H=%ld B=%ld: median %.2f ms/iter, RSS %.0f MB, foreign CPU %.2f s\n", models::to_string(variant),
                static_cast<long>(H), static_cast<long>(B), median(ms), peak_rss_mb(), foreign);
}

// ---- generation throughput of the streaming API --------------------------------------------------
void bench_generation(Json& js, models::Variant variant, Index H, int faces, int frames, int bucket, bool quiet) {
  models::ModelConfig mc;
  mc.variant = variant;
  mc.hidden = static_cast<int>(H);
  mc.embed = static_cast<int>(H);
  nn::Rng rng(1);
  std::unique_ptr<models::Generator> g = models::make_generator(mc, rng);
  data::SynthOptions so;
  so.clips = 2;
  so.frames = 60;
  so.test_clips = 1;
  std::vector<Track> tracks = data::synthesise(so);
  Eigen::RowVectorXd reference = tracks[0].frames.row(0);
  models::AnimatorOptions ao;
  ao.samples = faces;
  models::FaceAnimator animator(*g, ao);
  animator.reset(reference);
  for (int i = 0; i < 5; ++i) animator.next();  // warm-up (the tape's arena reaches its size)
  animator.reset(reference);
  std::vector<double> per_frame_us;  // mean per bucket
  const std::int64_t blocks0 = heap_blocks();
  LoadMeter load;
  auto t_all = Clock::now();
  for (int f = 0; f < frames; f += bucket) {
    auto t0 = Clock::now();
    for (int i = 0; i < bucket && f + i < frames; ++i) animator.next();
    per_frame_us.push_back(1e6 * seconds_since(t0) / std::min(bucket, frames - f));
  }
  const double total = seconds_since(t_all);
  const double foreign = load.foreign();
  const std::int64_t blocks1 = heap_blocks();
  const double fps = static_cast<double>(faces) * frames / total;
  js.str("variant", models::to_string(variant));
  js.num("H", static_cast<double>(H));
  js.num("faces", faces);
  js.num("frames", frames);
  js.num("face_frames_per_s", fps);
  js.num("us_per_step", 1e6 * total / frames);
  js.num("bucket", bucket);
  js.raw("us_per_step_by_bucket", json_array(per_frame_us, 5));
  js.num("last_over_first_bucket", per_frame_us.back() / per_frame_us.front());
  js.num("heap_allocs_per_frame", blocks0 >= 0 ? static_cast<double>(blocks1 - blocks0) / frames : NAN);
  js.num("foreign_cpu_s", foreign);
  if (!quiet)
    std::printf("generate %s H=%ld faces=%d: %.0f face-frames/s (%.1f us per step), per-step cost first/last %d-frame "
                "bucket %.1f / %.1f us\n",
                models::to_string(variant), static_cast<long>(H), faces, fps, 1e6 * total / frames, bucket,
                per_frame_us.front(), per_frame_us.back());
}

int run_bench(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Time the PyTorch peer's GAN iteration on the engine (see docs/performance.md)");
  opts.add_options()
      ("hidden", "hidden size H", cxxopts::value<int>()->default_value("256"))
      ("batch", "batch B (even)", cxxopts::value<int>()->default_value("32"))
      ("iters", "timed iterations", cxxopts::value<int>()->default_value("10"))
      ("untimed-iters", "iterations run before the timed ones, not timed (the peer model adds one at the shortest and one at the longest windows)", cxxopts::value<int>()->default_value("3"))
      ("threads", "OpenMP / Eigen threads", cxxopts::value<int>()->default_value("2"))
      ("variant", "rnn|transformer (--model suhmo, --generate)", cxxopts::value<std::string>()->default_value("rnn"))
      ("model", "peer (the PyTorch peer's model) | suhmo (the SUHMo trainer's step)", cxxopts::value<std::string>()->default_value("peer"))
      ("windows", "file of 'start tau' lines: the windows to use, in draw order (bench/torch_windows.py)", cxxopts::value<std::string>()->default_value(""))
      ("reuse-packed", "each step packs a weight once for all its products (ad::ConstantOperandScope); false: per product",
       cxxopts::value<bool>()->default_value("true"))
      ("gemm", "avx512|onednn|eigen: the kernels of the large products (avx512: a float32 build for AVX-512F; "
               "onednn: a float32 build with oneDNN)",
       cxxopts::value<std::string>()->default_value(ad::gemm_backend_name(ad::gemm_backend())))
      ("peak", "measure the fp32 peak (FMA kernel, Eigen sgemm) first", cxxopts::value<bool>()->default_value("true"))
      ("peak-gflops", "use this fp32 peak instead of measuring it", cxxopts::value<double>()->default_value("0"))
      ("precision", "also compare float32 with float64 on one iteration (suhmo_bench only)", cxxopts::value<bool>()->default_value("false"))
      ("generate", "time the streaming generation API instead of training", cxxopts::value<bool>()->default_value("false"))
      ("gemm-shapes", "time every available GEMM back end on the benchmark's product shapes instead of training",
       cxxopts::value<bool>()->default_value("false"))
      ("faces", "faces for --generate", cxxopts::value<int>()->default_value("1"))
      ("frames", "frames for --generate", cxxopts::value<int>()->default_value("1000"))
      ("json", "write the result as one JSON object to this file (appended as a line)", cxxopts::value<std::string>()->default_value(""))
      ("mpi", "time the SUHMo trainer's data-parallel step under mpirun/srun (--batch is the global batch, divisible by 2 x ranks) "
              "and print the gradient all-reduce's share of the iteration (rank 0 prints and writes --json)",
       cxxopts::value<bool>()->default_value("false"))
      ("quiet", "no human-readable line", cxxopts::value<bool>()->default_value("false"))
      ("h,help", "this help");
  auto a = opts.parse(argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  const int threads = a["threads"].as<int>();
  const Index H = a["hidden"].as<int>(), B = a["batch"].as<int>();
  const int iters = a["iters"].as<int>(), untimed_iters = a["untimed-iters"].as<int>();
  suhmo::cli::require_range("threads", threads, 1, 256);  // the same bound as every other command's
  if (threads < 1 || H < 1 || B < 2 || B % 2 || iters < 1 || untimed_iters < 0)
    throw UsageError("--threads >= 1, --hidden >= 1, --batch even >= 2, --iters >= 1, --untimed-iters >= 0");
  const std::string model = a["model"].as<std::string>(), variant_s = a["variant"].as<std::string>();
  const models::Variant variant = models::parse_variant(variant_s);
  omp_set_num_threads(threads);
  Eigen::setNbThreads(threads);
  bool quiet = a["quiet"].as<bool>();
  dist::ProcessGroup* group = nullptr;
  if (a["mpi"].as<bool>()) {
    if (!dist::ProcessGroup::available()) throw UsageError("--mpi: this suhmo was built without MPI (-DSUHMO_MPI=OFF)");
    group = &dist::ProcessGroup::world();
    if (!group->launched()) throw UsageError("--mpi: start it under mpirun or srun, e.g. mpirun -np 2 suhmo bench --mpi --model suhmo");
    if (a["model"].as<std::string>() != "suhmo") throw UsageError("--mpi times the SUHMo trainer: it needs --model suhmo");
    if (B % (2 * group->size()) != 0)
      throw UsageError("--batch " + std::to_string(B) + " must be divisible by 2 x " + std::to_string(group->size()) + " ranks");
    quiet = quiet || !group->root();
  }
  const std::string gemm = a["gemm"].as<std::string>();
  try {
    ad::set_gemm_backend(ad::parse_gemm_backend(gemm));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--gemm: ") + e.what());
  }

  Json js;
  js.str("cpu", cpu_model());
  js.num("threads", threads);
  js.str("precision", sizeof(Real) == 4 ? "float32" : "float64");
  js.str("gemm_backend", gemm);
  if (a["gemm-shapes"].as<bool>()) {
    js.str("mode", "gemm_shapes");
    bench_gemm_shapes(js, quiet);
  } else if (a["generate"].as<bool>()) {
    js.str("mode", "generate");
    bench_generation(js, variant, H, a["faces"].as<int>(), a["frames"].as<int>(), 100, quiet);
  } else {
    double peak = a["peak-gflops"].as<double>();
    if (peak <= 0 && a["peak"].as<bool>()) {
      peak = fma_peak_gflops(threads, 1.5);
      const double gemm = eigen_sgemm_gflops(2048, 2048, 2048, 1.0);
      js.num("eigen_sgemm_2048_gflops", gemm);
      if (!quiet) std::printf("fp32 peak: FMA kernel %.1f GFLOP/s on %d threads; Eigen sgemm 2048^3 %.1f GFLOP/s\n", peak, threads, gemm);
    }
    js.str("mode", "step");
    if (model == "peer") {
      if (variant != models::Variant::Rnn) throw UsageError("the peer's model is the RNN one: --variant transformer needs --model suhmo");
      js.str("model", "peer");
      bench_peer_step(js, H, B, untimed_iters, iters, peak, a["windows"].as<std::string>(), a["reuse-packed"].as<bool>(), quiet);
    } else if (model == "suhmo") {
      bench_suhmo_step(js, H, B, variant, untimed_iters, iters, quiet, group);
    } else {
      throw UsageError("--model must be peer or suhmo");
    }
    if (a["precision"].as<bool>()) {
      if (!bench_hooks::precision_check) throw UsageError("--precision needs the suhmo_bench executable (both precisions)");
      bench_hooks::PrecisionReport p = bench_hooks::precision_check(static_cast<int>(H), static_cast<int>(B), 0);
      js.num("f32_f64_loss_rel", p.loss_rel);
      js.num("f32_f64_d_grad_rel", p.d_grad_rel);
      js.num("f32_f64_g_grad_rel", p.g_grad_rel);
      js.num("f32_f64_d_grad_norm_rel", p.d_grad_norm_rel);
      js.num("f32_f64_g_grad_norm_rel", p.g_grad_norm_rel);
      js.num("f32_f64_update_rel", p.param_rel);
      if (!quiet)
        std::printf("float32 vs float64, one iteration: losses D %.9g / %.9g, G %.9g / %.9g (rel %.2e); gradients "
                    "max-abs rel D %.2e G %.2e, norm rel D %.2e G %.2e; Adam update rel %.2e\n",
                    p.d_loss32, p.d_loss64, p.g_loss32, p.g_loss64, p.loss_rel, p.d_grad_rel, p.g_grad_rel,
                    p.d_grad_norm_rel, p.g_grad_norm_rel, p.param_rel);
    }
  }
  const std::string out = a["json"].as<std::string>();
  if (!out.empty() && (!group || group->root())) {
    // Appending rewrites the file through write_file_atomic: a crash or a full disk can then
    // not leave a half line that breaks every reader of the JSON lines.
    std::string lines;
    if (std::ifstream previous{out, std::ios::binary}) {
      lines.assign(std::istreambuf_iterator<char>(previous), std::istreambuf_iterator<char>());
      if (previous.bad()) throw std::runtime_error(out + ": cannot read the lines written before");
    }
    suhmo::io::write_file_atomic(out, lines + js.done() + "\n");
  }
  return 0;
}

}  // namespace

SUHMO_COMMAND("bench", "time the training iteration against the PyTorch peer, generation throughput", run_bench);

}  // namespace suhmo::cli
