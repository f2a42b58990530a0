// Checkpoint serialisation, validation and atomic file output (format: see checkpoint.hpp).
#include "nn/checkpoint.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>

#include "io/atomic_file.hpp"

SUHMO_BEGIN
namespace nn {

// Values are written with memcpy of their native bytes; the format is little-endian.
static_assert(std::endian::native == std::endian::little, "checkpoint I/O assumes a little-endian host");

namespace {

constexpr char kMagic[8] = {'S', 'U', 'H', 'M', 'O', 'C', 'K', 'P'};
constexpr std::size_t kHeaderSize = 8 + 4 + 4 + 8;
constexpr std::size_t kTrailerSize = 4;
// Sanity bound on a single dimension; far beyond any model here, far below overflow of rows*cols.
constexpr std::int64_t kMaxDim = std::int64_t(1) << 31;

// ---------------------------------------------------------------------------------------------
// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320): detects every single-bit flip.
// ---------------------------------------------------------------------------------------------
constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

std::uint32_t crc32(const std::uint8_t* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = kCrcTable[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::size_t dtype_size(DType d) { return d == DType::f32 ? 4 : 8; }

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------
class Writer {
 public:
  template <class T>
  void put(T x) {
    static_assert(std::is_trivially_copyable_v<T>);
    char b[sizeof(T)];
    std::memcpy(b, &x, sizeof(T));
    out_.append(b, sizeof(T));
  }
  void put_str(const std::string& s) {
    put<std::uint64_t>(s.size());
    out_.append(s);
  }
  /// Real values converted to the file's dtype.
  void put_reals(const std::vector<Real>& v, DType d) {
    if (d == DType::f32) {
      for (Real x : v) put<float>(static_cast<float>(x));
    } else {
      for (Real x : v) put<double>(static_cast<double>(x));
    }
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

void write_param(Writer& w, const ParamRecord& p, const StoreSnapshot& s) {
  const std::size_t n = static_cast<std::size_t>(p.rows * p.cols);
  auto check = [&](const std::vector<Real>& v, const char* what) {
    if (v.size() != n)
      throw CheckpointError("serialize_checkpoint: store '" + s.name + "' parameter '" + p.name + "' has " +
                            std::to_string(v.size()) + " " + what + " for shape " + ad::shape_str(p.rows, p.cols));
  };
  check(p.value, "values");
  if (s.has_adam) {
    check(p.adam_m, "adam_m values");
    check(p.adam_v, "adam_v values");
  }
  w.put_str(p.name);
  w.put<std::int64_t>(p.rows);
  w.put<std::int64_t>(p.cols);
  w.put<std::uint8_t>(static_cast<std::uint8_t>(s.dtype));
  w.put_reals(p.value, s.dtype);
  if (s.has_adam) {
    w.put_reals(p.adam_m, s.dtype);
    w.put_reals(p.adam_v, s.dtype);
  }
}

// ---------------------------------------------------------------------------------------------
// Reading: every read is bounds-checked, every length is checked against what remains.
// ---------------------------------------------------------------------------------------------
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size, const std::string& name) : p_(data), end_(data + size), name_(name) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw CheckpointError("checkpoint '" + name_ + "': " + what);
  }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  void need(std::size_t n, const char* what) const {
    if (n > remaining())
      fail(std::string("corrupt: ") + what + " needs " + std::to_string(n) + " bytes, only " +
           std::to_string(remaining()) + " remain");
  }
  template <class T>
  T get(const char* what) {
    need(sizeof(T), what);
    T x;
    std::memcpy(&x, p_, sizeof(T));
    p_ += sizeof(T);
    return x;
  }
  std::string get_str(const char* what) {
    const std::uint64_t n = get<std::uint64_t>(what);
    need(n, what);  // a corrupt length fails here instead of allocating
    std::string s(reinterpret_cast<const char*>(p_), static_cast<std::size_t>(n));
    p_ += n;
    return s;
  }
  std::vector<Real> get_reals(std::size_t n, DType d, const char* what) {
    need(n * dtype_size(d), what);
    std::vector<Real> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = d == DType::f32 ? static_cast<Real>(get<float>(what)) : static_cast<Real>(get<double>(what));
    return v;
  }
  /// A count of entries that each take at least `min_bytes`, so an absurd count is caught early.
  std::uint32_t get_count(std::size_t min_bytes, const char* what) {
    const std::uint32_t n = get<std::uint32_t>(what);
    if (static_cast<std::uint64_t>(n) * min_bytes > remaining())
      fail("corrupt: " + std::to_string(n) + " " + what + " cannot fit in the " + std::to_string(remaining()) +
           " bytes that remain");
    return n;
  }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  const std::string& name_;
};

ParamRecord read_param(Reader& r, StoreSnapshot& s, bool first) {
  ParamRecord p;
  p.name = r.get_str("parameter name");
  const std::string where = "store '" + s.name + "' parameter '" + p.name + "'";
  const std::int64_t rows = r.get<std::int64_t>("parameter rows");
  const std::int64_t cols = r.get<std::int64_t>("parameter cols");
  if (rows <= 0 || cols <= 0 || rows > kMaxDim || cols > kMaxDim)
    r.fail("corrupt: " + where + " has an impossible shape " + std::to_string(rows) + "x" + std::to_string(cols));
  const auto dtype = static_cast<DType>(r.get<std::uint8_t>("parameter dtype"));
  if (dtype != DType::f32 && dtype != DType::f64)
    r.fail("corrupt: " + where + " has unknown dtype tag " + std::to_string(static_cast<int>(dtype)));
  // One dtype per store, so the snapshot's tag describes all of it.
  if (first) s.dtype = dtype;
  else if (dtype != s.dtype) r.fail("corrupt: " + where + " has a different dtype from the rest of its store");
  p.rows = rows;
  p.cols = cols;
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  const std::size_t arrays = s.has_adam ? 3 : 1;
  if (n > r.remaining() / (dtype_size(dtype) * arrays))
    r.fail("corrupt or truncated: " + where + " of shape " + ad::shape_str(rows, cols) + " needs more bytes than remain");
  p.value = r.get_reals(n, dtype, "parameter values");
  if (s.has_adam) {
    p.adam_m = r.get_reals(n, dtype, "adam_m values");
    p.adam_v = r.get_reals(n, dtype, "adam_v values");
  }
  return p;
}

StoreSnapshot read_store(Reader& r) {
  StoreSnapshot s;
  s.name = r.get_str("store name");
  const std::uint8_t has_adam = r.get<std::uint8_t>("store adam flag");
  if (has_adam > 1) r.fail("corrupt: store '" + s.name + "' has adam flag " + std::to_string(has_adam));
  s.has_adam = has_adam == 1;
  s.adam_step = r.get<std::int64_t>("store adam step");
  if (s.adam_step < 0) r.fail("corrupt: store '" + s.name + "' has negative adam step " + std::to_string(s.adam_step));
  // A parameter record is at least: name length (8) + rows + cols (16) + dtype (1) + one value (4).
  const std::uint32_t count = r.get_count(29, "parameters");
  std::set<std::string> seen;
  for (std::uint32_t i = 0; i < count; ++i) {
    ParamRecord p = read_param(r, s, i == 0);
    if (!seen.insert(p.name).second) r.fail("corrupt: store '" + s.name + "' lists parameter '" + p.name + "' twice");
    s.params.push_back(std::move(p));
  }
  return s;
}

void check_header(const std::uint8_t* data, std::size_t size, const std::string& name) {
  auto fail = [&](const std::string& what) { throw CheckpointError("checkpoint '" + name + "': " + what); };
  if (size < sizeof kMagic || std::memcmp(data, kMagic, sizeof kMagic) != 0)
    fail("not a suhmo checkpoint (bad magic)");
  if (size < kHeaderSize + kTrailerSize)
    fail("truncated: " + std::to_string(size) + " bytes is shorter than an empty checkpoint");
  std::uint32_t version;
  std::memcpy(&version, data + 8, 4);
  if (version != kCheckpointVersion)
    fail("format version " + std::to_string(version) + ", but this build reads version " +
         std::to_string(kCheckpointVersion));
  std::uint64_t body;
  std::memcpy(&body, data + 16, 8);
  const std::size_t available = size - kHeaderSize - kTrailerSize;
  if (body > available)
    fail("truncated: the header announces " + std::to_string(body + kHeaderSize + kTrailerSize) + " bytes, the file has " +
         std::to_string(size));
  if (body < available)
    fail("corrupt: " + std::to_string(available - body) + " unexpected bytes after the end of the checkpoint");
  std::uint32_t stored;
  std::memcpy(&stored, data + kHeaderSize + body, 4);
  const std::uint32_t actual = crc32(data, kHeaderSize + body);
  if (stored != actual) fail("checksum mismatch (the file is corrupted)");
}

std::string errno_text(int err) { return std::strerror(err); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------------

const StoreSnapshot& Checkpoint::store(const std::string& name) const {
  std::string present;
  for (const StoreSnapshot& s : stores) {
    if (s.name == name) return s;
    present += (present.empty() ? "'" : ", '") + s.name + "'";
  }
  throw CheckpointError("checkpoint has no store '" + name + "' (it has " + (present.empty() ? "none" : present) + ")");
}

StoreSnapshot snapshot_store(const std::string& name, const ad::ParamStore& store, const Adam* adam) {
  if (adam != nullptr && &adam->store() != &store)
    throw std::invalid_argument("snapshot_store: the Adam optimiser given for store '" + name + "' updates another store");
  StoreSnapshot s;
  s.name = name;
  s.has_adam = adam != nullptr;
  s.adam_step = adam != nullptr ? adam->step_count() : 0;
  for (const ad::ParamInfo& info : store.params()) {
    ParamRecord p;
    p.name = info.name;
    p.rows = info.rows;
    p.cols = info.cols;
    const std::size_t n = static_cast<std::size_t>(info.rows * info.cols);
    auto slice = [&](const Real* base) { return std::vector<Real>(base + info.offset, base + info.offset + n); };
    p.value = slice(store.values());
    if (adam != nullptr) {
      p.adam_m = slice(store.adam_m());
      p.adam_v = slice(store.adam_v());
    }
    s.params.push_back(std::move(p));
  }
  return s;
}

void restore_store(const StoreSnapshot& snap, ad::ParamStore& store, Adam* adam) {
  if (adam != nullptr && &adam->store() != &store)
    throw std::invalid_argument("restore_store: the Adam optimiser given for store '" + snap.name + "' updates another store");
  const std::vector<ad::ParamInfo>& model = store.params();
  const std::string where = "restoring store '" + snap.name + "': ";
  // Phase 1: validate everything, so that a mismatch leaves the model exactly as it was.
  for (std::size_t i = 0; i < std::max(model.size(), snap.params.size()); ++i) {
    if (i >= snap.params.size())
      throw CheckpointError(where + "the checkpoint has no parameter '" + model[i].name + "' (it has " +
                            std::to_string(snap.params.size()) + " parameters, the model " + std::to_string(model.size()) + ")");
    const ParamRecord& p = snap.params[i];
    if (i >= model.size())
      throw CheckpointError(where + "the checkpoint has parameter '" + p.name + "', which the model does not have");
    if (p.name != model[i].name)
      throw CheckpointError(where + "parameter #" + std::to_string(i) + " is '" + p.name + "' in the checkpoint but '" +
                            model[i].name + "' in the model");
    if (p.rows != model[i].rows || p.cols != model[i].cols)
      throw CheckpointError(where + "parameter '" + p.name + "' has shape " + ad::shape_str(p.rows, p.cols) +
                            " in the checkpoint but " + ad::shape_str(model[i].rows, model[i].cols) + " in the model");
    const std::size_t n = static_cast<std::size_t>(p.rows * p.cols);
    if (p.value.size() != n || (snap.has_adam && (p.adam_m.size() != n || p.adam_v.size() != n)))
      throw CheckpointError(where + "parameter '" + p.name + "' has data of the wrong length");
  }
  // Phase 2: copy.
  for (std::size_t i = 0; i < model.size(); ++i) {
    const ParamRecord& p = snap.params[i];
    const std::size_t off = model[i].offset;
    std::copy(p.value.begin(), p.value.end(), store.values() + off);
    if (snap.has_adam) {
      std::copy(p.adam_m.begin(), p.adam_m.end(), store.adam_m() + off);
      std::copy(p.adam_v.begin(), p.adam_v.end(), store.adam_v() + off);
    }
  }
  if (!snap.has_adam) {
    std::fill(store.adam_m(), store.adam_m() + store.size(), Real(0));
    std::fill(store.adam_v(), store.adam_v() + store.size(), Real(0));
  }
  if (adam != nullptr) adam->set_step_count(snap.has_adam ? snap.adam_step : 0);
  store.zero_grad();
}

std::string serialize_checkpoint(const Checkpoint& ck) {
  Writer w;
  w.bytes().append(kMagic, sizeof kMagic);
  w.put<std::uint32_t>(kCheckpointVersion);
  w.put<std::uint32_t>(0);
  w.put<std::uint64_t>(0);  // body size, patched below
  w.put_str(ck.kind);
  w.put_str(ck.config);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(ck.stores.size()));
  for (const StoreSnapshot& s : ck.stores) {
    w.put_str(s.name);
    w.put<std::uint8_t>(s.has_adam ? 1 : 0);
    w.put<std::int64_t>(s.adam_step);
    w.put<std::uint32_t>(static_cast<std::uint32_t>(s.params.size()));
    for (const ParamRecord& p : s.params) write_param(w, p, s);
  }
  w.put<std::uint32_t>(static_cast<std::uint32_t>(ck.extra.size()));
  for (const auto& [key, value] : ck.extra) {
    w.put_str(key);
    w.put_str(value);
  }
  std::string& out = w.bytes();
  const std::uint64_t body = out.size() - kHeaderSize;
  std::memcpy(out.data() + 16, &body, 8);
  w.put<std::uint32_t>(crc32(reinterpret_cast<const std::uint8_t*>(out.data()), out.size()));
  return std::move(out);
}

Checkpoint parse_checkpoint(const std::uint8_t* data, std::size_t size, const std::string& name) {
  if (data == nullptr && size != 0) throw CheckpointError("checkpoint '" + name + "': null data");
  static const std::uint8_t kEmpty = 0;
  check_header(data != nullptr ? data : &kEmpty, size, name);
  std::uint64_t body;
  std::memcpy(&body, data + 16, 8);
  Reader r(data + kHeaderSize, static_cast<std::size_t>(body), name);
  Checkpoint ck;
  ck.kind = r.get_str("model kind");
  ck.config = r.get_str("config");
  // A store record is at least: name length (8) + adam flag (1) + step (8) + count (4).
  const std::uint32_t stores = r.get_count(21, "stores");
  std::set<std::string> seen;
  for (std::uint32_t i = 0; i < stores; ++i) {
    StoreSnapshot s = read_store(r);
    if (!seen.insert(s.name).second) r.fail("corrupt: store '" + s.name + "' appears twice");
    ck.stores.push_back(std::move(s));
  }
  const std::uint32_t extras = r.get_count(16, "extra entries");
  for (std::uint32_t i = 0; i < extras; ++i) {
    std::string key = r.get_str("extra key");
    std::string value = r.get_str("extra value");
    if (!ck.extra.emplace(key, std::move(value)).second) r.fail("corrupt: extra entry '" + key + "' appears twice");
  }
  if (r.remaining() != 0) r.fail("corrupt: " + std::to_string(r.remaining()) + " unparsed bytes at the end of the body");
  return ck;
}

void save_checkpoint(const std::string& path, const Checkpoint& ck) {
  const std::string bytes = serialize_checkpoint(ck);
  std::optional<io::AtomicFile> file;
  try {
    file.emplace(path);
    file->write(bytes);
    file->commit();
  } catch (const std::runtime_error& e) {
    if (file && file->committed()) throw CheckpointError(std::string("save_checkpoint: ") + e.what());
    throw CheckpointError(std::string("save_checkpoint: ") + e.what() + " (the previous '" + path + "', if any, is unchanged)");
  }
}

Checkpoint load_checkpoint(const std::string& path) {
  std::error_code ec;
  // An ifstream "opens" a directory and then reads nothing, which would read as a bad magic.
  if (std::filesystem::is_directory(path, ec)) throw CheckpointError("cannot load checkpoint '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("cannot open checkpoint '" + path + "': " + errno_text(errno));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw CheckpointError("cannot read checkpoint '" + path + "': " + errno_text(errno));
  return parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), path);
}

}  // namespace nn
SUHMO_END
