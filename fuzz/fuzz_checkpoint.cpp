// libFuzzer target: nn::parse_checkpoint, and the model / training configs a checkpoint carries.
//
// A checkpoint ends in a CRC-32, so random mutations almost never get past the checksum. The
// first input byte therefore picks the mode:
//   even: the rest of the input is the whole file, as is (exercises magic/version/size/CRC);
//   odd:  the rest is the *body*; the target wraps it in a valid header and checksum, so the
//         fuzzer explores the body parser (lengths, counts, shapes, dtypes, duplicates).
// Any input must either parse or throw CheckpointError. A parsed checkpoint is serialised and
// parsed again (must give the same contents), and its config strings go through
// ModelConfig::parse / TrainConfig::parse, which must either succeed or throw
// std::invalid_argument.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "models/config.hpp"
#include "models/trainer.hpp"
#include "nn/checkpoint.hpp"

using namespace suhmo;

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_checkpoint: invariant violated: %s\n", what);
    std::abort();
  }
}

std::uint32_t crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xFFFFFFFFu;
}

std::string wrap_body(const std::uint8_t* body, std::size_t n) {
  std::string f("SUHMOCKP", 8);
  const std::uint32_t version = nn::kCheckpointVersion, reserved = 0;
  const std::uint64_t size = n;
  f.append(reinterpret_cast<const char*>(&version), 4);
  f.append(reinterpret_cast<const char*>(&reserved), 4);
  f.append(reinterpret_cast<const char*>(&size), 8);
  f.append(reinterpret_cast<const char*>(body), n);
  const std::uint32_t crc = crc32(reinterpret_cast<const std::uint8_t*>(f.data()), f.size());
  f.append(reinterpret_cast<const char*>(&crc), 4);
  return f;
}

bool same(const nn::Checkpoint& a, const nn::Checkpoint& b) {
  if (a.kind != b.kind || a.config != b.config || a.extra != b.extra || a.stores.size() != b.stores.size()) return false;
  for (std::size_t i = 0; i < a.stores.size(); ++i) {
    const auto &s = a.stores[i], &t = b.stores[i];
    if (s.name != t.name || s.has_adam != t.has_adam || s.adam_step != t.adam_step || s.dtype != t.dtype ||
        s.params.size() != t.params.size())
      return false;
    for (std::size_t j = 0; j < s.params.size(); ++j) {
      const auto &p = s.params[j], &q = t.params[j];
      if (p.name != q.name || p.rows != q.rows || p.cols != q.cols || p.value.size() != q.value.size() ||
          std::memcmp(p.value.data(), q.value.data(), p.value.size() * sizeof(Real)) != 0 ||
          p.adam_m.size() != q.adam_m.size() || p.adam_v.size() != q.adam_v.size())
        return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::string wrapped;
  const std::uint8_t* bytes = data + 1;
  std::size_t n = size - 1;
  if (data[0] & 1) {
    wrapped = wrap_body(data + 1, size - 1);
    bytes = reinterpret_cast<const std::uint8_t*>(wrapped.data());
    n = wrapped.size();
  }
  nn::Checkpoint ck;
  try {
    ck = nn::parse_checkpoint(bytes, n, "fuzz.ckpt");
  } catch (const nn::CheckpointError&) {
    return 0;
  }
  const std::string again = nn::serialize_checkpoint(ck);
  const nn::Checkpoint back = nn::parse_checkpoint(reinterpret_cast<const std::uint8_t*>(again.data()), again.size(), "again");
  check(same(ck, back), "serialise + parse changed the checkpoint");

  try {
    (void)models::ModelConfig::parse(ck.config);
  } catch (const std::invalid_argument&) {
  }
  auto it = ck.extra.find("train_config");
  if (it != ck.extra.end()) {
    try {
      (void)models::TrainConfig::parse(it->second);
    } catch (const std::invalid_argument&) {
    }
  }
  return 0;
}
