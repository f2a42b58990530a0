// .npy parsing and encoding. The format (numpy/lib/format.py): the magic "\x93NUMPY", a major and
// minor version byte, a little-endian header length (2 bytes in v1.0, 4 bytes in v2.0/3.0), an
// ASCII Python dict literal {'descr': ..., 'fortran_order': ..., 'shape': (...), } padded with
// spaces and ended by '\n', then the raw array bytes.
#include "data/npy.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <fstream>
#include <iterator>

#include "io/atomic_file.hpp"
#include "io/paths.hpp"

namespace suhmo::data {

static_assert(std::endian::native == std::endian::little,
              "the .npy code copies little-endian data directly; a big-endian host needs byte swaps");

namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;

[[noreturn]] void fail(const std::string& name, const std::string& problem) {
  throw NpyError("invalid .npy file '" + name + "': " + problem);
}

std::uint32_t read_le(const std::uint8_t* p, int bytes) {
  std::uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

struct Header {
  std::string descr;
  bool fortran_order = false;
  std::vector<std::size_t> shape;
};

// A recursive-descent parser for the tiny subset of Python literal syntax a .npy header uses.
class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& name) : s_(text), name_(name) {}

  Header parse() {
    Header h;
    bool have_descr = false, have_order = false, have_shape = false;
    expect('{', "the header is not a Python dict (no opening '{')");
    while (!peek('}')) {
      const std::string key = parse_string();
      expect(':', "expected ':' after key '" + key + "'");
      if (key == "descr") {
        duplicate_check(have_descr, key);
        h.descr = parse_string();
      } else if (key == "fortran_order") {
        duplicate_check(have_order, key);
        h.fortran_order = parse_bool();
      } else if (key == "shape") {
        duplicate_check(have_shape, key);
        h.shape = parse_shape();
      } else {
        bad("unexpected header key '" + key + "' (allowed: descr, fortran_order, shape)");
      }
      if (!peek('}')) expect(',', "expected ',' or '}' after the value of '" + key + "'");
    }
    ++pos_;  // the '}'
    skip_space();
    if (pos_ != s_.size()) bad("unexpected text after the closing '}' of the header dict");
    if (!have_descr) bad("header dict lacks the key 'descr'");
    if (!have_order) bad("header dict lacks the key 'fortran_order'");
    if (!have_shape) bad("header dict lacks the key 'shape'");
    return h;
  }

 private:
  [[noreturn]] void bad(const std::string& problem) { fail(name_, "malformed header: " + problem); }

  void duplicate_check(bool& seen, const std::string& key) {
    if (seen) bad("duplicate key '" + key + "'");
    seen = true;
  }

  void skip_space() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n')) ++pos_;
  }

  bool peek(char c) {
    skip_space();
    return pos_ < s_.size() && s_[pos_] == c;
  }

  void expect(char c, const std::string& problem) {
    if (!peek(c)) bad(problem);
    ++pos_;
  }

  std::string parse_string() {
    skip_space();
    if (pos_ >= s_.size() || (s_[pos_] != '\'' && s_[pos_] != '"')) bad("expected a quoted string");
    const char quote = s_[pos_++];
    const std::size_t end = s_.find(quote, pos_);
    if (end == std::string_view::npos) bad("unterminated string");
    std::string out(s_.substr(pos_, end - pos_));
    pos_ = end + 1;
    return out;
  }

  bool parse_bool() {
    skip_space();
    for (const auto& [word, value] : {std::pair{"True", true}, std::pair{"False", false}}) {
      const std::size_t n = std::strlen(word);
      if (s_.substr(pos_, n) == word) {
        pos_ += n;
        return value;
      }
    }
    bad("'fortran_order' must be True or False");
  }

  // A Python tuple of non-negative ints: (), (n,), (n, m), (n, m, k,) ...
  std::vector<std::size_t> parse_shape() {
    std::vector<std::size_t> dims;
    expect('(', "'shape' must be a tuple, e.g. (750, 68, 2)");
    bool trailing_comma = false;
    while (!peek(')')) {
      dims.push_back(parse_dim());
      trailing_comma = peek(',');
      if (trailing_comma) ++pos_;
      else if (!peek(')')) bad("'shape' tuple: expected ',' or ')' after a dimension");
    }
    ++pos_;
    // In Python "(5)" is the int 5, not a tuple: numpy always writes "(5,)".
    if (dims.size() == 1 && !trailing_comma) bad("'shape' (n) is not a tuple; a 1-d shape is written (n,)");
    return dims;
  }

  std::size_t parse_dim() {
    skip_space();
    const std::size_t start = pos_;
    std::uint64_t v = 0;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') {
      v = v * 10 + static_cast<std::uint64_t>(s_[pos_++] - '0');
      if (v > kNpyMaxElements) bad("'shape' dimension too large (more than 2^31)");
    }
    if (pos_ == start) bad("'shape' tuple holds something other than a non-negative integer");
    return static_cast<std::size_t>(v);
  }

  std::string_view s_;
  const std::string& name_;
  std::size_t pos_ = 0;
};

// Returns the element size, refusing every dtype but little-endian float32/float64.
std::size_t element_size(const std::string& descr, const std::string& name) {
  if (descr == "<f4") return 4;
  if (descr == "<f8") return 8;
  if (descr == ">f4" || descr == ">f8") fail(name, "big-endian dtype '" + descr + "' is not supported (use '<f4' or '<f8')");
  fail(name, "unsupported dtype '" + descr + "' (only little-endian float32 '<f4' and float64 '<f8')");
}

std::uint64_t element_count(const std::vector<std::size_t>& shape, const std::string& name) {
  std::uint64_t n = 1;
  for (std::size_t d : shape) {
    if (d != 0 && n > kNpyMaxElements / d) fail(name, "declared shape has more than 2^31 elements");
    n *= d;
  }
  if (n > kNpyMaxElements) fail(name, "declared shape has more than 2^31 elements");
  return n;
}

template <typename Stored>
std::vector<double> convert(const std::uint8_t* p, std::uint64_t n) {
  std::vector<double> out(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    Stored v;
    std::memcpy(&v, p + i * sizeof(Stored), sizeof(Stored));
    out[i] = static_cast<double>(v);
  }
  return out;
}

std::string encode_header(const std::vector<std::size_t>& shape, const char* descr) {
  std::string dict = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (";
  for (std::size_t d : shape) {
    dict += std::to_string(d) + ",";
    if (shape.size() > 1) dict += " ";
  }
  if (shape.size() > 1) dict.resize(dict.size() - 2);  // "(a, b)" rather than "(a, b, )"
  dict += "), }";
  // Pad so the data starts on a 64-byte boundary, as numpy does (lets readers mmap aligned data).
  const bool v1 = dict.size() + 1 + 64 <= 65535;  // the padded header must fit v1.0's 2-byte length
  const std::size_t prefix = kMagicSize + 2 + (v1 ? 2 : 4);
  const std::size_t total = (prefix + dict.size() + 1 + 63) / 64 * 64;
  dict.append(total - prefix - dict.size() - 1, ' ');
  dict += '\n';

  std::string out(kMagic, kMagicSize);
  out += static_cast<char>(v1 ? 1 : 2);
  out += '\0';
  const std::size_t len = dict.size();
  for (int i = 0; i < (v1 ? 2 : 4); ++i) out += static_cast<char>((len >> (8 * i)) & 0xff);
  out += dict;
  return out;
}

template <typename T>
std::string encode(const std::vector<std::size_t>& shape, const T* data, const char* descr) {
  std::string out = encode_header(shape, descr);
  std::uint64_t n = 1;
  for (std::size_t d : shape) n *= d;
  out.append(reinterpret_cast<const char*>(data), n * sizeof(T));
  return out;
}

}  // namespace

namespace {

/// What the header says: where the data starts and how many bytes it must have.
struct NpyLayout {
  std::vector<std::size_t> shape;
  std::size_t element_size = 0;
  std::uint64_t count = 0, data_offset = 0;
};

/// Parses the header from the first `size` bytes (at least the whole header), checking the
/// magic, version, dict, dtype and shape without needing the data.
NpyLayout parse_layout(const std::uint8_t* bytes, std::size_t size, const std::string& name) {
  if (size < kMagicSize + 2 || std::memcmp(bytes, kMagic, kMagicSize) != 0)
    fail(name, "bad magic (not a .npy file)");
  const int major = bytes[kMagicSize], minor = bytes[kMagicSize + 1];
  if (major < 1 || major > 3 || minor != 0)
    fail(name, "unsupported format version " + std::to_string(major) + "." + std::to_string(minor) +
                   " (supported: 1.0, 2.0, 3.0)");
  const int len_bytes = major == 1 ? 2 : 4;
  const std::size_t prefix = kMagicSize + 2 + len_bytes;
  if (size < prefix) fail(name, "truncated header length field");
  const std::uint64_t header_len = read_le(bytes + kMagicSize + 2, len_bytes);
  if (header_len > size - prefix) fail(name, "truncated header (declares " + std::to_string(header_len) + " bytes)");
  const std::string_view text(reinterpret_cast<const char*>(bytes + prefix), header_len);
  if (text.empty() || text.back() != '\n') fail(name, "malformed header: does not end with a newline");

  const Header h = HeaderParser(text, name).parse();
  NpyLayout l;
  l.element_size = element_size(h.descr, name);
  if (h.fortran_order) fail(name, "fortran_order True is not supported (C order only)");
  l.count = element_count(h.shape, name);
  l.shape = h.shape;
  l.data_offset = prefix + header_len;
  return l;
}

void check_data_size(const NpyLayout& l, std::uint64_t total, const std::string& name) {
  const std::uint64_t available = total - l.data_offset;
  const std::uint64_t needed = l.count * l.element_size;
  if (available < needed)
    fail(name, "truncated data: the shape needs " + std::to_string(needed) + " bytes but only " +
                   std::to_string(available) + " follow the header");
  if (available > needed)
    fail(name, "trailing garbage: " + std::to_string(available - needed) + " bytes after the array data");
}

NpyArray convert_data(const NpyLayout& l, const std::uint8_t* data) {
  return {l.shape, l.element_size == 4 ? convert<float>(data, l.count) : convert<double>(data, l.count)};
}

/// Headers numpy writes are a few hundred bytes; a longer one is read only as far as declared.
constexpr std::size_t kHeaderProbe = 4096;

}  // namespace

NpyArray parse_npy(const std::uint8_t* bytes, std::size_t size, const std::string& name) {
  const NpyLayout l = parse_layout(bytes, size, name);
  check_data_size(l, size, name);
  return convert_data(l, bytes + l.data_offset);
}

// The header is read and checked before the body: a large file that is not a .npy, or whose
// size does not match its header, is refused after a few kilobytes instead of after reading it.
NpyArray read_npy(const std::string& path) {
  try {
    io::require_input_file(path, ".npy file");
  } catch (const std::runtime_error& e) {
    throw NpyError(e.what());
  }
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw NpyError("cannot open .npy file '" + path + "'");
  const std::uint64_t size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  std::string head(static_cast<std::size_t>(std::min<std::uint64_t>(size, kHeaderProbe)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  if (!in) throw NpyError("cannot read .npy file '" + path + "'");
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(head.data());
  // A header longer than the probe: read exactly as much as its length field declares.
  if (head.size() >= kMagicSize + 10 && std::memcmp(bytes, kMagic, kMagicSize) == 0) {
    const int len_bytes = bytes[kMagicSize] == 1 ? 2 : 4;
    const std::uint64_t declared = kMagicSize + 2 + len_bytes + read_le(bytes + kMagicSize + 2, len_bytes);
    if (declared > head.size() && declared <= size) {
      const std::size_t have = head.size();
      head.resize(static_cast<std::size_t>(declared));
      in.read(head.data() + have, static_cast<std::streamsize>(declared - have));
      if (!in) throw NpyError("cannot read .npy file '" + path + "'");
      bytes = reinterpret_cast<const std::uint8_t*>(head.data());
    }
  }
  const NpyLayout l = parse_layout(bytes, head.size(), path);
  check_data_size(l, size, path);
  std::string body(static_cast<std::size_t>(l.count * l.element_size), '\0');
  in.seekg(static_cast<std::streamoff>(l.data_offset));
  in.read(body.data(), static_cast<std::streamsize>(body.size()));
  if (!in) throw NpyError("cannot read .npy file '" + path + "'");
  return convert_data(l, reinterpret_cast<const std::uint8_t*>(body.data()));
}

std::string encode_npy_header_f32(const std::vector<std::size_t>& shape) { return encode_header(shape, "<f4"); }

std::string encode_npy(const std::vector<std::size_t>& shape, const float* data) { return encode(shape, data, "<f4"); }
std::string encode_npy(const std::vector<std::size_t>& shape, const double* data) { return encode(shape, data, "<f8"); }

void write_npy(const std::string& path, const std::vector<std::size_t>& shape, const float* data) {
  io::write_file_atomic(path, encode_npy(shape, data));
}
void write_npy(const std::string& path, const std::vector<std::size_t>& shape, const double* data) {
  io::write_file_atomic(path, encode_npy(shape, data));
}

}  // namespace suhmo::data
