#include "autograd/arena.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>

SUHMO_BEGIN
namespace ad {

namespace {
constexpr std::size_t kFirstBlock = 64 * 1024;
std::size_t round_up(std::size_t n, std::size_t a) { return (n + a - 1) / a * a; }
}  // namespace

Arena::~Arena() {
  for (Block& b : blocks_) std::free(b.data);
}

std::byte* Arena::new_block(std::size_t size) {
  auto* data = static_cast<std::byte*>(std::aligned_alloc(kAlignment, size));
  if (data == nullptr) throw std::bad_alloc();
#ifdef SUHMO_DEBUG_ARENA
  std::memset(data, 0xFF, size);  // NaN pattern: reading memory that was never written fails loudly
#endif
  ++block_allocations_;
  return data;
}

void* Arena::allocate(std::size_t bytes) {
  bytes = round_up(std::max<std::size_t>(bytes, 1), kAlignment);
  live_ += bytes;
  high_water_ = std::max(high_water_, live_);
  while (current_ < blocks_.size()) {
    Block& b = blocks_[current_];
    if (offset_ + bytes <= b.size) {
      void* p = b.data + offset_;
      offset_ += bytes;
      return p;
    }
    // The rest of this block is wasted for this step; move on to the next kept block, if it fits.
    if (current_ + 1 < blocks_.size() && blocks_[current_ + 1].size >= bytes) {
      ++current_;
      offset_ = 0;
      continue;
    }
    break;
  }
  std::size_t size = blocks_.empty() ? kFirstBlock : blocks_.back().size * 2;
  size = std::max(size, round_up(bytes, kFirstBlock));
  std::byte* data;
  try {
    data = new_block(size);
  } catch (...) {
    live_ -= bytes;
    throw;
  }
  // Insert right after the current block so the blocks already in use keep their order.
  std::size_t at = blocks_.empty() ? 0 : current_ + 1;
  blocks_.insert(blocks_.begin() + static_cast<std::ptrdiff_t>(at), Block{data, size});
  current_ = at;
  offset_ = bytes;
  return data;
}

void Arena::rewind(Mark m) {
#ifdef SUHMO_DEBUG_ARENA
  for (std::size_t i = m.block; i < blocks_.size() && i <= current_; ++i) {
    std::size_t from = i == m.block ? m.offset : 0;
    std::size_t to = i == current_ ? offset_ : blocks_[i].size;
    if (to > from) std::memset(blocks_[i].data + from, 0xFF, to - from);
  }
#endif
  current_ = m.block;
  offset_ = m.offset;
  live_ = m.live;
}

void Arena::recover_all() {
  rewind({});
  if (blocks_.size() <= 1) return;
  // Nothing is live: gather the blocks into one that holds the largest step seen, plus 1/8 so a
  // slightly larger step does not spill at once.
  const std::size_t size = round_up(high_water_ + high_water_ / 8, kFirstBlock);
  for (Block& b : blocks_) std::free(b.data);
  blocks_.clear();
  blocks_.push_back(Block{new_block(size), size});
}

std::size_t Arena::bytes_reserved() const {
  std::size_t n = 0;
  for (const Block& b : blocks_) n += b.size;
  return n;
}

std::size_t Arena::bytes_in_use() const {
  std::size_t n = offset_;
  for (std::size_t i = 0; i < current_ && i < blocks_.size(); ++i) n += blocks_[i].size;
  return n;
}

}  // namespace ad
SUHMO_END
