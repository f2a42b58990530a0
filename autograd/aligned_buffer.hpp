// AlignedBuffer<T>: 64-byte aligned heap storage that only grows and keeps its memory. The
// matrix products' packing buffers, kept operand copies and scratchpads (gemm.cpp,
// gemm_avx512.cpp, gemm_onednn.cpp) live in these, so a steady-state product allocates nothing.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <utility>

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace ad {

template <class T>
class AlignedBuffer {
 public:
  AlignedBuffer() = default;
  ~AlignedBuffer() { std::free(data_); }
  AlignedBuffer(const AlignedBuffer&) = delete;
  AlignedBuffer& operator=(const AlignedBuffer&) = delete;
  AlignedBuffer(AlignedBuffer&& o) noexcept : data_(std::exchange(o.data_, nullptr)), capacity_(std::exchange(o.capacity_, 0)) {}
  AlignedBuffer& operator=(AlignedBuffer&& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(capacity_, o.capacity_);
    return *this;
  }

  /// Room for at least `count` elements, growing to exactly `count`: for kept copies, whose size
  /// repeats. The old contents are not preserved.
  T* fit(std::size_t count) {
    if (count > capacity_) replace(count);
    return data_;
  }
  /// Room for at least `count` elements, growing geometrically from `min_count` (a few
  /// reallocations early in a run, none once the largest product has been seen): for per-thread
  /// scratch. The old contents are not preserved.
  T* grow(std::size_t count, std::size_t min_count = std::size_t(1) << 18) {
    if (count > capacity_) replace(std::max({count, 2 * capacity_, min_count}));
    return data_;
  }

  T* data() const { return data_; }
  std::size_t capacity() const { return capacity_; }
  std::size_t bytes() const { return capacity_ * sizeof(T); }

 private:
  void replace(std::size_t count) {
    T* fresh = static_cast<T*>(std::aligned_alloc(64, (count * sizeof(T) + 63) / 64 * 64));
    if (fresh == nullptr) throw std::bad_alloc();
    std::free(data_);
    data_ = fresh;
    capacity_ = count;
  }

  T* data_ = nullptr;
  std::size_t capacity_ = 0;
};

}  // namespace ad
SUHMO_END
