// Versioned, checksummed, atomically written training checkpoints.
//
// A checkpoint holds a model kind ("suhmo-gan", ...), an opaque config string, one snapshot per
// ParamStore (parameter values and, optionally, Adam's moments and step count) and opaque extra
// blobs (RNG state, iteration, CSV offset, ...). It is what a resumed run needs and nothing else.
//
// File layout (all integers little-endian):
//   header   "SUHMOCKP" | u32 format version | u32 reserved (0) | u64 body size
//   body     str kind | str config | u32 #stores
//            per store: str name | u8 has_adam | i64 adam step | u32 #params
//              per param: str name | i64 rows | i64 cols | u8 dtype (1 = f32, 2 = f64)
//                         | rows*cols values [| rows*cols adam_m | rows*cols adam_v]
//            u32 #extras | per extra: str key | str value
//   trailer  u32 CRC-32 (IEEE, as zlib) of header + body
//   where str = u64 length + bytes.
// Values are stored in the Real of the build that wrote them, tagged, and converted on load, so
// a float64 run's checkpoint loads into a float32 build and vice versa.
//
// Loading validates everything before anything is used: magic, version, size, checksum, then
// every length against the bytes that remain (a corrupt length can never cause a huge
// allocation). restore_store() checks every name and shape against the model before it copies
// a single value, so a mismatch leaves the model untouched. All errors are CheckpointError with
// a message that names the file (and the parameter, when one is at fault).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "autograd/params.hpp"
#include "nn/optim.hpp"

SUHMO_BEGIN
namespace nn {

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::uint32_t kCheckpointVersion = 1;

enum class DType : std::uint8_t { f32 = 1, f64 = 2 };
/// The dtype of this build's Real.
constexpr DType native_dtype() { return sizeof(Real) == 4 ? DType::f32 : DType::f64; }

/// One parameter: its values and, when the snapshot has Adam state, both moments (same size).
struct ParamRecord {
  std::string name;
  Index rows = 0, cols = 0;
  std::vector<Real> value, adam_m, adam_v;
};

struct StoreSnapshot {
  std::string name;  ///< which store ("generator", "discriminator", ...)
  std::vector<ParamRecord> params;
  bool has_adam = false;
  std::int64_t adam_step = 0;
  /// dtype to write (save) or dtype found in the file (load); the data above is always Real.
  DType dtype = native_dtype();
};

struct Checkpoint {
  std::string kind;    ///< model kind; the caller checks it is the one it expects
  std::string config;  ///< opaque to this module (the model's key=value / JSON config)
  std::vector<StoreSnapshot> stores;
  std::map<std::string, std::string> extra;  ///< opaque blobs (RNG state, iteration, ...)

  /// The store snapshot called `name`; throws CheckpointError listing the ones present.
  const StoreSnapshot& store(const std::string& name) const;
};

/// Copies a store's values (and, with `adam`, its moments and step count) into a snapshot.
StoreSnapshot snapshot_store(const std::string& name, const ad::ParamStore& store, const Adam* adam = nullptr);

/// Copies a snapshot into `store` after checking that both hold exactly the same parameter names
/// and shapes (in the same order); on a mismatch it throws naming the parameter and loads nothing.
/// Adam moments are restored when the snapshot has them and zeroed otherwise (a fresh optimiser),
/// and `adam`'s step count likewise. Gradients are zeroed.
void restore_store(const StoreSnapshot& snapshot, ad::ParamStore& store, Adam* adam = nullptr);

/// The checkpoint as file bytes (header, body, checksum).
std::string serialize_checkpoint(const Checkpoint& checkpoint);
/// Parses and validates file bytes; `name` (the path) is used in error messages. The fuzzing
/// entry point: any input either parses or throws CheckpointError.
Checkpoint parse_checkpoint(const std::uint8_t* data, std::size_t size, const std::string& name);

/// Writes atomically (io/atomic_file.hpp): a unique temporary file, fsync, rename over `path`,
/// fsync the directory. On any failure
/// (e.g. "No space left on device") it throws naming the path, removes the temporary file and
/// leaves an existing `path` as it was.
void save_checkpoint(const std::string& path, const Checkpoint& checkpoint);
/// Reads and validates `path` (see parse_checkpoint).
Checkpoint load_checkpoint(const std::string& path);

}  // namespace nn
SUHMO_END
