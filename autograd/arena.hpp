// A bump allocator for tape memory (node objects, values and gradients).
//
// Blocks start at 64 KiB and double while a first step finds out how much it needs. `recover_all()`
// rewinds to the start and, when the memory is spread over several blocks, replaces them by one
// block of the largest step's size (plus 1/8): a step's values are then contiguous, so the pages
// it touches (the resident memory) are what it uses, not the sum of half-used doubling blocks. A
// training loop that records graphs of a bounded size allocates nothing from the heap once the
// largest has been seen. Everything placed here must be trivially destructible: nothing is ever
// destroyed.
#pragma once

#include <cstddef>
#include <vector>

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace ad {

class Arena {
 public:
  static constexpr std::size_t kAlignment = 64;  // one cache line; also AVX-512 friendly

  struct Mark {
    std::size_t block = 0;
    std::size_t offset = 0;
    std::size_t live = 0;
  };

  Arena() = default;
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  ~Arena();

  /// Uninitialised, 64-byte aligned memory valid until the next recover_all()/rewind() past it.
  void* allocate(std::size_t bytes);

  Mark mark() const { return {current_, offset_, live_}; }
  /// Frees (for reuse) everything allocated after `m`.
  void rewind(Mark m);
  /// Frees everything, and gathers several blocks into one (see the file comment).
  void recover_all();

  std::size_t bytes_reserved() const;          ///< total size of all blocks
  std::size_t bytes_in_use() const;            ///< bytes handed out since the last recover_all()
  std::size_t block_allocations() const { return block_allocations_; }  ///< heap calls ever made

 private:
  struct Block {
    std::byte* data;
    std::size_t size;
  };
  std::vector<Block> blocks_;
  std::size_t current_ = 0;  // index of the block being filled
  std::size_t offset_ = 0;   // first free byte in blocks_[current_]
  std::size_t live_ = 0;     // bytes handed out and not recovered (without skipped block ends)
  std::size_t high_water_ = 0;  // the most ever live at once: the size recover_all() gathers to
  std::size_t block_allocations_ = 0;

  std::byte* new_block(std::size_t size);
};

}  // namespace ad
SUHMO_END
