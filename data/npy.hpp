// A strict reader and writer for NumPy .npy files (format versions 1.0, 2.0 and 3.0), written by
// hand so the data pipeline needs no Python or third-party library.
//
// Only what the landmark data needs is accepted: little-endian float32 ('<f4') or float64
// ('<f8'), C order. Anything else (other dtypes, big-endian, Fortran order, malformed headers,
// truncated or over-long files) is refused with an NpyError naming the file and the problem,
// because silently misreading a landmark file would corrupt training without any visible sign.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace suhmo::data {

class NpyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct NpyArray {
  std::vector<std::size_t> shape;  // empty for a 0-d array (one element)
  std::vector<double> data;        // C order, converted to double whatever the stored dtype
};

/// Largest element count accepted: beyond it a header is far more likely corrupt than real.
constexpr std::uint64_t kNpyMaxElements = std::uint64_t{1} << 31;

/// Parses a whole .npy file held in memory; `name` is used in error messages. Separate from
/// read_npy so the parser can be tested (and fuzzed) without touching the file system.
NpyArray parse_npy(const std::uint8_t* bytes, std::size_t size, const std::string& name);

NpyArray read_npy(const std::string& path);

/// The bytes of a .npy file ('<f4' or '<f8', C order, format 1.0 unless the header needs 2.0).
std::string encode_npy(const std::vector<std::size_t>& shape, const float* data);
std::string encode_npy(const std::vector<std::size_t>& shape, const double* data);

/// The header alone (magic to padding) of the file encode_npy writes for `shape` and float32
/// data, for writers that stream the data after it; its size is a multiple of 64.
std::string encode_npy_header_f32(const std::vector<std::size_t>& shape);

/// Writes a .npy file atomically (see io/atomic_file.hpp); throws std::runtime_error naming `path`.
void write_npy(const std::string& path, const std::vector<std::size_t>& shape, const float* data);
void write_npy(const std::string& path, const std::vector<std::size_t>& shape, const double* data);

}  // namespace suhmo::data
