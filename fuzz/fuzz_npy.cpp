// libFuzzer target: data::parse_npy. Any input must either parse into a consistent array or throw
// NpyError; anything else (a crash, a sanitizer report, another exception type, a huge
// allocation, a hang) is a finding. A parsed array is re-encoded and parsed again, which must
// give the same shape and values (the encoder and the parser agree).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <numeric>

#include "data/npy.hpp"

using suhmo::data::NpyArray;
using suhmo::data::NpyError;

namespace {
void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_npy: invariant violated: %s\n", what);
    std::abort();
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  NpyArray a;
  try {
    a = suhmo::data::parse_npy(data, size, "fuzz.npy");
  } catch (const NpyError&) {
    return 0;
  }
  std::uint64_t n = 1;
  for (std::size_t d : a.shape) n *= d;
  check(n == a.data.size(), "element count differs from the shape");
  check(n <= suhmo::data::kNpyMaxElements, "more elements than kNpyMaxElements");

  const std::string again = suhmo::data::encode_npy(a.shape, a.data.data());
  NpyArray b = suhmo::data::parse_npy(reinterpret_cast<const std::uint8_t*>(again.data()), again.size(), "again.npy");
  check(b.shape == a.shape, "re-encoded shape differs");
  for (std::size_t i = 0; i < a.data.size(); ++i)
    check(std::memcmp(&a.data[i], &b.data[i], sizeof(double)) == 0 || (std::isnan(a.data[i]) && std::isnan(b.data[i])),
          "re-encoded value differs");
  return 0;
}
