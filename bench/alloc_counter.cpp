// The counting allocator of alloc_counter.hpp. Every function here must itself allocate
// nothing from the heap while counting or tracing (only alloc_trace_print, run after a trace,
// may).
#include "bench/alloc_counter.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SUHMO_ALLOC_COUNTER 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SUHMO_ALLOC_COUNTER 0
#endif
#endif
#ifndef SUHMO_ALLOC_COUNTER
#if defined(__GLIBC__) || defined(__linux__)
#define SUHMO_ALLOC_COUNTER 1
#else
#define SUHMO_ALLOC_COUNTER 0
#endif
#endif

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <map>
#include <new>
#include <string>
#include <vector>

#if SUHMO_ALLOC_COUNTER
#include <dlfcn.h>
#include <execinfo.h>
#include <unistd.h>
#endif

#ifndef SUHMO_SOURCE_DIR
#define SUHMO_SOURCE_DIR ""
#endif

namespace {

std::atomic<std::uint64_t> g_blocks{0}, g_news{0}, g_bytes{0};

constexpr int kDepth = 24;
constexpr std::size_t kMaxTraces = 16384;
struct Trace {
  void* frames[kDepth];
  int depth;
};
Trace g_traces[kMaxTraces];  // static: tracing allocates nothing
std::atomic<bool> g_tracing{false};
std::atomic<std::size_t> g_trace_next{0}, g_trace_limit{0};

#if SUHMO_ALLOC_COUNTER
thread_local bool t_in_trace = false;

void record_trace() {
  t_in_trace = true;  // backtrace() may allocate (the first time); do not trace that
  std::size_t i = g_trace_next.fetch_add(1, std::memory_order_relaxed);
  if (i < g_trace_limit.load(std::memory_order_relaxed)) g_traces[i].depth = backtrace(g_traces[i].frames, kDepth);
  t_in_trace = false;
}
#endif

inline void note_block(std::size_t bytes) {
  g_blocks.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(bytes, std::memory_order_relaxed);
#if SUHMO_ALLOC_COUNTER
  // g_tracing first: thread-local storage is only touched once main() is running.
  if (g_tracing.load(std::memory_order_relaxed) && !t_in_trace) record_trace();
#endif
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The C allocator, interposed (glibc exports its own implementation as __libc_*).
// ---------------------------------------------------------------------------------------------
#if SUHMO_ALLOC_COUNTER
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) noexcept {
  void* p = __libc_malloc(size);
  if (p) note_block(size);
  return p;
}
void free(void* p) noexcept { __libc_free(p); }
void* calloc(std::size_t n, std::size_t size) noexcept {
  void* p = __libc_calloc(n, size);
  if (p) note_block(n * size);
  return p;
}
void* realloc(void* old, std::size_t size) noexcept {
  void* p = __libc_realloc(old, size);
  if (p) note_block(size);
  return p;
}
void* reallocarray(void* old, std::size_t n, std::size_t size) noexcept {
  if (size != 0 && n > static_cast<std::size_t>(-1) / size) {
    errno = ENOMEM;
    return nullptr;
  }
  return realloc(old, n * size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  void* p = __libc_memalign(alignment, size);
  if (p) note_block(size);
  return p;
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept { return memalign(alignment, size); }
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (alignment % sizeof(void*) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = memalign(alignment, size);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(std::size_t size) noexcept { return memalign(static_cast<std::size_t>(sysconf(_SC_PAGESIZE)), size); }
void* pvalloc(std::size_t size) noexcept {
  const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  return memalign(page, (size + page - 1) / page * page);
}
}  // extern "C"

// ---------------------------------------------------------------------------------------------
// The replaceable global allocation functions ([new.delete]): all of them go through malloc
// above (so a new is one block), and count themselves as news.
// ---------------------------------------------------------------------------------------------
namespace {
void* new_block(std::size_t size) {
  if (size == 0) size = 1;
  for (;;) {
    if (void* p = std::malloc(size)) {
      g_news.fetch_add(1, std::memory_order_relaxed);
      return p;
    }
    std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}
void* new_aligned_block(std::size_t size, std::align_val_t al) {
  const std::size_t a = std::max(static_cast<std::size_t>(al), sizeof(void*));
  if (size == 0) size = 1;
  for (;;) {
    if (void* p = memalign(a, size)) {
      g_news.fetch_add(1, std::memory_order_relaxed);
      return p;
    }
    std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}
}  // namespace

void* operator new(std::size_t size) { return new_block(size); }
void* operator new[](std::size_t size) { return new_block(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return new_block(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return new_block(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t al) { return new_aligned_block(size, al); }
void* operator new[](std::size_t size, std::align_val_t al) { return new_aligned_block(size, al); }
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return new_aligned_block(size, al);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return new_aligned_block(size, al);
  } catch (...) {
    return nullptr;
  }
}

void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#endif  // SUHMO_ALLOC_COUNTER

// ---------------------------------------------------------------------------------------------
// Queries and traces
// ---------------------------------------------------------------------------------------------
namespace suhmo::alloc_counter {

AllocCounts alloc_counts() {
  return {g_blocks.load(std::memory_order_relaxed), g_news.load(std::memory_order_relaxed),
          g_bytes.load(std::memory_order_relaxed)};
}

bool alloc_counting_available() { return SUHMO_ALLOC_COUNTER != 0; }

void alloc_trace_begin(std::size_t max_traces) {
#if SUHMO_ALLOC_COUNTER
  void* prime[4];
  backtrace(prime, 4);  // the first call loads libgcc_s (allocating); do it before tracing
  g_trace_limit.store(std::min(max_traces, kMaxTraces));
  g_trace_next.store(0);
  g_tracing.store(true);
#endif
}

std::size_t alloc_trace_end() {
  g_tracing.store(false);
  return std::min(g_trace_next.load(), g_trace_limit.load());
}

#if SUHMO_ALLOC_COUNTER
namespace {

struct Frame {
  std::string text;       // "function at file:line" (or "library+0xoffset")
  std::string file_line;  // file:line when inside this executable
  bool in_counter = false;
};

/// addr2line over every distinct address of the executable: address -> frames (innermost first).
std::map<std::uintptr_t, std::vector<Frame>> symbolize(const std::vector<std::uintptr_t>& offsets) {
  std::map<std::uintptr_t, std::vector<Frame>> out;
  if (offsets.empty()) return out;
  char list[] = "/tmp/suhmo_alloc_trace_XXXXXX";
  int fd = mkstemp(list);
  if (fd < 0) return out;
  std::string text;
  for (std::uintptr_t o : offsets) text += "0x" + [&] {
      char b[32];
      std::snprintf(b, sizeof b, "%lx", static_cast<unsigned long>(o));
      return std::string(b);
    }() + "\n";
  if (write(fd, text.data(), text.size()) < 0) text.clear();
  close(fd);
  char exe[4096];
  ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return out;
  exe[n] = 0;
  std::string cmd = std::string("addr2line -a -C -f -i -e '") + exe + "' < " + list + " 2>/dev/null";
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char line[8192];
    std::uintptr_t current = 0;
    std::string function;
    bool have_function = false;
    while (std::fgets(line, sizeof line, p)) {
      std::string s(line);
      while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
      if (s.rfind("0x", 0) == 0 && !have_function) {
        current = static_cast<std::uintptr_t>(std::strtoull(s.c_str(), nullptr, 16));
        continue;
      }
      if (!have_function) {
        function = s;
        have_function = true;
        continue;
      }
      have_function = false;
      std::string file_line = s;
      const std::string root = std::string(SUHMO_SOURCE_DIR) + "/";
      if (!root.empty() && root != "/" && file_line.rfind(root, 0) == 0) file_line = file_line.substr(root.size());
      auto disc = file_line.find(" (discriminator");
      if (disc != std::string::npos) file_line = file_line.substr(0, disc);
      Frame f;
      f.text = function.substr(0, 110) + "  at " + file_line;
      f.file_line = file_line;
      f.in_counter = file_line.find("alloc_counter.cpp") != std::string::npos;
      out[current].push_back(f);
    }
    pclose(p);
  }
  std::remove(list);
  return out;
}

bool project_file(const std::string& file_line) {
  for (const char* dir : {"io/", "autograd/", "nn/", "models/", "losses/", "data/", "raster/", "metrics/", "media/", "bench/", "tests/"})
    if (file_line.rfind(dir, 0) == 0) return file_line.find("alloc_counter") == std::string::npos;
  return false;
}

}  // namespace
#endif

void alloc_trace_print(std::FILE* out, int max_frames) {
#if SUHMO_ALLOC_COUNTER
  const std::size_t n = std::min(g_trace_next.load(), g_trace_limit.load());
  Dl_info self{};
  dladdr(reinterpret_cast<void*>(&alloc_trace_print), &self);
  // Group identical stacks.
  std::map<std::vector<void*>, int> groups;
  for (std::size_t i = 0; i < n; ++i)
    ++groups[std::vector<void*>(g_traces[i].frames, g_traces[i].frames + g_traces[i].depth)];
  std::vector<std::uintptr_t> offsets;
  for (const auto& [stack, count] : groups)
    for (void* a : stack) {
      Dl_info info{};
      if (dladdr(a, &info) && info.dli_fbase == self.dli_fbase)
        offsets.push_back(reinterpret_cast<std::uintptr_t>(a) - reinterpret_cast<std::uintptr_t>(info.dli_fbase) - 1);
    }
  std::sort(offsets.begin(), offsets.end());
  offsets.erase(std::unique(offsets.begin(), offsets.end()), offsets.end());
  auto symbols = symbolize(offsets);

  std::vector<std::pair<int, std::vector<void*>>> sorted;
  for (const auto& [stack, count] : groups) sorted.push_back({count, stack});
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::map<std::string, int> by_site;  // first project frame -> blocks
  std::fprintf(out, "%zu traced allocations in %zu distinct stacks\n", n, sorted.size());
  for (const auto& [count, stack] : sorted) {
    std::fprintf(out, "\n%d x\n", count);
    int printed = 0;
    std::string site;
    for (void* a : stack) {
      Dl_info info{};
      std::vector<Frame> frames;
      if (dladdr(a, &info) && info.dli_fbase == self.dli_fbase) {
        auto it = symbols.find(reinterpret_cast<std::uintptr_t>(a) - reinterpret_cast<std::uintptr_t>(info.dli_fbase) - 1);
        if (it != symbols.end()) frames = it->second;
      } else {
        char b[512];
        std::snprintf(b, sizeof b, "%s+0x%lx", info.dli_fname ? std::strrchr(info.dli_fname, '/') + 1 : "?",
                      static_cast<unsigned long>(reinterpret_cast<std::uintptr_t>(a) -
                                                 reinterpret_cast<std::uintptr_t>(info.dli_fbase)));
        Frame f;
        f.text = b;
        frames.push_back(f);
      }
      for (const Frame& f : frames) {
        if (f.in_counter) continue;
        if (site.empty() && project_file(f.file_line)) site = f.file_line;
        if (printed < max_frames) std::fprintf(out, "    %s\n", f.text.c_str());
        ++printed;
      }
    }
    by_site[site.empty() ? "(outside the project)" : site] += count;
  }
  std::vector<std::pair<int, std::string>> sites;
  for (const auto& [s, c] : by_site) sites.push_back({c, s});
  std::sort(sites.begin(), sites.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::fprintf(out, "\nby first project frame:\n");
  for (const auto& [c, s] : sites) std::fprintf(out, "  %6d  %s\n", c, s.c_str());
#else
  std::fprintf(out, "allocation counting is not available in this build\n");
#endif
}

}  // namespace suhmo::alloc_counter
