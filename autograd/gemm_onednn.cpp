#include "autograd/gemm_onednn.hpp"

#include <bit>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <vector>

#if SUHMO_HAVE_ONEDNN
#include <dnnl.h>

#include <cstddef>

#include "autograd/aligned_buffer.hpp"
#include <omp.h>
#endif

SUHMO_BEGIN
namespace ad {

namespace {

// CMake defines SUHMO_HAVE_ONEDNN for the float32 objects only (oneDNN's matmul here is f32).
#if SUHMO_HAVE_ONEDNN
static_assert(std::is_same_v<Real, float>, "the oneDNN back end is float32 only");
constexpr bool kCompiledIn = true;
#else
constexpr bool kCompiledIn = false;
#endif

}  // namespace

bool onednn_available() { return kCompiledIn; }

#if SUHMO_HAVE_ONEDNN

namespace {

void check(dnnl_status_t status, const char* what) {
  if (status != dnnl_success) throw std::runtime_error(std::string("oneDNN: ") + what + " failed (status " + std::to_string(status) + ")");
}

/// Everything that makes two products need different primitives.
struct ProductKey {
  Index m, n, k, a_stride, b_stride, ldc;
  bool a_transposed, b_transposed, accumulate;
  bool b_packed;  // B in the layout the kernel prefers (a kept copy), not in its own strides
  int threads;    // a primitive splits its work for the team size it was created under
  std::uint32_t alpha_bits;
  bool operator==(const ProductKey&) const = default;
};

struct ProductKeyHash {
  std::size_t operator()(const ProductKey& key) const {
    std::size_t h = 0;
    auto mix = [&h](std::uint64_t v) { h ^= std::hash<std::uint64_t>{}(v) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2); };
    mix(key.m), mix(key.n), mix(key.k), mix(key.a_stride), mix(key.b_stride), mix(key.ldc);
    mix(key.a_transposed | key.b_transposed << 1 | key.accumulate << 2 | key.b_packed << 3), mix(key.alpha_bits);
    mix(static_cast<std::uint64_t>(key.threads));
    return h;
  }
};

/// One cached product: its primitive and the memory objects whose data handles are re-pointed
/// on every call. `primitive == nullptr` records that oneDNN declined the case.
struct Product {
  dnnl_primitive_t primitive = nullptr;
  dnnl_memory_t a = nullptr, b = nullptr, c = nullptr, scratch = nullptr;
  std::size_t scratch_bytes = 0;
  dnnl_memory_desc_t b_md{};  // as the primitive wants B (its blocked layout when b_packed)
};

/// A weight kept in a primitive's preferred layout for the rest of a ConstantOperandScope (the
/// oneDNN counterpart of gemm.cpp's PackedOperand): the G's recurrent weight is used 40 times a
/// step, and re-laying it out on each use costs 15-50 % of a thin product.
struct PackedWeight {
  const float* data;
  Index rows, cols, stride;
  bool transposed;
  dnnl_memory_desc_t layout;
  void* buffer = nullptr;
  dnnl_primitive_t reorder = nullptr;
  dnnl_memory_t from = nullptr, to = nullptr;
  std::int64_t scope = 0;  // the scope whose values `buffer` holds (0: none)
  std::int64_t last_used_scope = 0;
  int uses = 0;  // in `last_used_scope`

  bool is(const GemmOperand& b, const dnnl_memory_desc_t& md) const {
    return data == b.data && rows == b.rows && cols == b.cols && stride == b.stride && transposed == b.transposed &&
           dnnl_memory_desc_equal(&layout, &md);
  }
  void release() {
    if (from) dnnl_memory_destroy(from);
    if (to) dnnl_memory_destroy(to);
    if (reorder) dnnl_primitive_destroy(reorder);
    std::free(buffer);
  }
};

class ProductCache {
 public:
  ProductCache() {
    check(dnnl_engine_create(&engine_, dnnl_cpu, 0), "engine_create");
    check(dnnl_stream_create(&stream_, engine_, dnnl_stream_default_flags), "stream_create");
  }
  ~ProductCache() {
    for (PackedWeight& w : packed_) w.release();
    for (auto& [key, p] : products_) {
      for (dnnl_memory_t m : {p.a, p.b, p.c, p.scratch})
        if (m) dnnl_memory_destroy(m);
      if (p.primitive) dnnl_primitive_destroy(p.primitive);
    }
    dnnl_stream_destroy(stream_);
    dnnl_engine_destroy(engine_);
  }
  ProductCache(const ProductCache&) = delete;
  ProductCache& operator=(const ProductCache&) = delete;

  bool run(const GemmOperand& A, const GemmOperand& B, float* c, Index ldc, bool accumulate, float alpha) {
    ProductKey key{A.op_rows(), B.op_cols(), A.op_cols(), A.stride, B.stride, ldc,
                   A.transposed, B.transposed, accumulate, false, omp_get_max_threads(), std::bit_cast<std::uint32_t>(alpha)};
    const std::int64_t scope = open_constant_scope();
    if (scope != last_scope_seen_) forget_unused(scope);
    // As on the Eigen path: thin products whose B is declared constant keep B in the kernel's layout.
    const bool reusable = scope != 0 && key.m <= kThinProductRows &&
                          declared_constant(B.data, static_cast<std::size_t>((B.rows - 1) * B.stride + B.cols));
    if (reusable) {
      key.b_packed = true;
      Product& packed = product(key);
      // No copy on B's first use in the scope, or when oneDNN has no kernel for a blocked B.
      if (packed.primitive)
        if (const float* b = packed_weight(B, packed, scope)) {
          execute(packed, A.data, b, c);
          return true;
        }
      key.b_packed = false;
    }
    Product& plain = product(key);
    if (!plain.primitive) return false;
    execute(plain, A.data, B.data, c);
    return true;
  }

  std::size_t size() const { return products_.size(); }
  std::size_t packed_bytes() const {
    std::size_t bytes = 0;
    for (const PackedWeight& w : packed_) bytes += dnnl_memory_desc_get_size(&w.layout);
    return bytes;
  }

 private:
  Product& product(const ProductKey& key) {
    auto it = products_.find(key);
    if (it == products_.end()) it = products_.emplace(key, create(key)).first;
    return it->second;
  }

  void execute(Product& p, const float* a, const float* b, float* c) {
    void* scratch = scratch_.fit(p.scratch_bytes);
    check(dnnl_memory_set_data_handle(p.a, const_cast<float*>(a)), "set_data_handle");
    check(dnnl_memory_set_data_handle(p.b, const_cast<float*>(b)), "set_data_handle");
    check(dnnl_memory_set_data_handle(p.c, c), "set_data_handle");
    check(dnnl_memory_set_data_handle(p.scratch, scratch), "set_data_handle");
    const dnnl_exec_arg_t args[] = {{DNNL_ARG_SRC, p.a}, {DNNL_ARG_WEIGHTS, p.b}, {DNNL_ARG_DST, p.c}, {DNNL_ARG_SCRATCHPAD, p.scratch}};
    check(dnnl_primitive_execute(p.primitive, stream_, 4, args), "primitive_execute");
  }

  /// B's kept copy in the layout product `p` wants, re-laid out if this scope has not done so
  /// yet; null on B's first use in the scope (a weight used once gains nothing from a copy).
  const float* packed_weight(const GemmOperand& B, const Product& p, std::int64_t scope) {
    PackedWeight* w = nullptr;
    for (PackedWeight& candidate : packed_)
      if (candidate.is(B, p.b_md)) w = &candidate;
    if (w == nullptr) {
      w = &packed_.emplace_back(PackedWeight{B.data, B.rows, B.cols, B.stride, B.transposed, p.b_md});
    }
    if (w->last_used_scope != scope) w->uses = 0;
    w->last_used_scope = scope;
    if (w->scope == scope) return static_cast<const float*>(w->buffer);
    if (++w->uses < 2) return nullptr;
    if (w->reorder == nullptr) {
      const dnnl_memory_desc_t own = describe(B.op_rows(), B.op_cols(), B.stride, B.transposed);
      dnnl_primitive_desc_t pd;
      check(dnnl_reorder_primitive_desc_create(&pd, &own, engine_, &w->layout, engine_, nullptr), "reorder_desc_create");
      check(dnnl_primitive_create(&w->reorder, pd), "reorder_create");
      dnnl_primitive_desc_destroy(pd);
      w->buffer = std::aligned_alloc(64, (dnnl_memory_desc_get_size(&w->layout) + 63) / 64 * 64);
      if (w->buffer == nullptr) throw std::bad_alloc();
      check(dnnl_memory_create(&w->from, &own, engine_, DNNL_MEMORY_NONE), "memory_create");
      check(dnnl_memory_create(&w->to, &w->layout, engine_, w->buffer), "memory_create");
    }
    check(dnnl_memory_set_data_handle(w->from, const_cast<float*>(B.data)), "set_data_handle");
    const dnnl_exec_arg_t args[] = {{DNNL_ARG_FROM, w->from}, {DNNL_ARG_TO, w->to}};
    check(dnnl_primitive_execute(w->reorder, stream_, 2, args), "reorder_execute");
    w->scope = scope;
    return static_cast<const float*>(w->buffer);
  }

  /// Once per scope: drops the copies no scope has used for kPackedOperandLifetime scopes.
  void forget_unused(std::int64_t scope) {
    last_scope_seen_ = scope;
    if (scope == 0) return;
    std::erase_if(packed_, [&](PackedWeight& w) {
      if (scope - w.last_used_scope < kPackedOperandLifetime) return false;
      w.release();
      return true;
    });
  }

  /// A (rows x cols) operand as oneDNN sees it: logical dims of op(X), strides of the storage.
  static dnnl_memory_desc_t describe(Index rows, Index cols, Index stride, bool transposed) {
    dnnl_memory_desc_t md;
    const dnnl_dims_t dims = {rows, cols};
    const dnnl_dims_t strides = {transposed ? 1 : stride, transposed ? stride : 1};
    check(dnnl_memory_desc_init_by_strides(&md, 2, dims, dnnl_f32, strides), "memory_desc_init");
    return md;
  }

  Product create(const ProductKey& key) {
    const dnnl_memory_desc_t a_md = describe(key.m, key.k, key.a_stride, key.a_transposed);
    dnnl_memory_desc_t b_md = describe(key.k, key.n, key.b_stride, key.b_transposed);
    if (key.b_packed) {
      const dnnl_dims_t dims = {key.k, key.n};
      check(dnnl_memory_desc_init_by_tag(&b_md, 2, dims, dnnl_f32, dnnl_format_tag_any), "memory_desc_init");
    }
    const dnnl_memory_desc_t c_md = describe(key.m, key.n, key.ldc, false);
    dnnl_matmul_desc_t desc;
    check(dnnl_matmul_desc_init(&desc, &a_md, &b_md, nullptr, &c_md), "matmul_desc_init");

    dnnl_primitive_attr_t attr;
    check(dnnl_primitive_attr_create(&attr), "attr_create");
    check(dnnl_primitive_attr_set_scratchpad_mode(attr, dnnl_scratchpad_mode_user), "set_scratchpad_mode");
    const float alpha = std::bit_cast<float>(key.alpha_bits);
    if (alpha != 1.0f) check(dnnl_primitive_attr_set_output_scales(attr, 1, 0, &alpha), "set_output_scales");
    dnnl_post_ops_t post_ops = nullptr;
    if (key.accumulate) {
      check(dnnl_post_ops_create(&post_ops), "post_ops_create");
      check(dnnl_post_ops_append_sum(post_ops, 1.0f), "post_ops_append_sum");
      check(dnnl_primitive_attr_set_post_ops(attr, post_ops), "set_post_ops");
    }

    Product p;
    dnnl_primitive_desc_t pd = nullptr;
    // A case oneDNN has no implementation for is not an error: Eigen does that product.
    if (dnnl_primitive_desc_create(&pd, &desc, attr, engine_, nullptr) == dnnl_success) {
      const dnnl_memory_desc_t* scratch_md = dnnl_primitive_desc_query_md(pd, dnnl_query_scratchpad_md, 0);
      p.scratch_bytes = dnnl_memory_desc_get_size(scratch_md);
      p.b_md = *dnnl_primitive_desc_query_md(pd, dnnl_query_weights_md, 0);
      check(dnnl_primitive_create(&p.primitive, pd), "primitive_create");
      check(dnnl_memory_create(&p.a, &a_md, engine_, DNNL_MEMORY_NONE), "memory_create");
      check(dnnl_memory_create(&p.b, &p.b_md, engine_, DNNL_MEMORY_NONE), "memory_create");
      check(dnnl_memory_create(&p.c, &c_md, engine_, DNNL_MEMORY_NONE), "memory_create");
      check(dnnl_memory_create(&p.scratch, scratch_md, engine_, DNNL_MEMORY_NONE), "memory_create");
      dnnl_primitive_desc_destroy(pd);
    }
    if (post_ops) dnnl_post_ops_destroy(post_ops);
    dnnl_primitive_attr_destroy(attr);
    return p;
  }

  dnnl_engine_t engine_ = nullptr;
  dnnl_stream_t stream_ = nullptr;
  std::unordered_map<ProductKey, Product, ProductKeyHash> products_;
  std::vector<PackedWeight> packed_;
  std::int64_t last_scope_seen_ = 0;
  AlignedBuffer<std::byte> scratch_;  // shared by every primitive: one product runs at a time per thread
};

ProductCache& product_cache() {
  thread_local ProductCache cache;
  return cache;
}

}  // namespace

bool onednn_gemm(const GemmOperand& a, const GemmOperand& b, Real* c, Index ldc, bool accumulate, Real alpha) {
  return product_cache().run(a, b, c, ldc, accumulate, alpha);
}

std::size_t onednn_primitive_count() { return product_cache().size(); }
std::size_t onednn_packed_weight_bytes() { return product_cache().packed_bytes(); }

#else  // no oneDNN in this build

bool onednn_gemm(const GemmOperand&, const GemmOperand&, Real*, Index, bool, Real) { return false; }
std::size_t onednn_primitive_count() { return 0; }
std::size_t onednn_packed_weight_bytes() { return 0; }

#endif

}  // namespace ad
SUHMO_END
