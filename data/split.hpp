// The validation split and the fingerprint of a dataset, both parts of a training run's
// configuration.
//
// Snapshots are selected on a validation split made of whole training identities: windows of a
// person seen in training would reward a generator that memorised that person's motion, and the
// test split must stay unseen by every choice made while training. Which identities are held out
// depends only on their names (a hash), not on file order or the training seed, so runs of one
// configuration with different seeds are selected on the same people.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "data/landmarks.hpp"

namespace suhmo::data {

/// The default share of training identities held out (data/split.cpp: at least one identity).
inline constexpr double kDefaultValidationShare = 0.2;

struct ValidationSplit {
  std::vector<Track> train, validation;
  std::vector<std::string> validation_identities;  ///< sorted by name
  int train_identities = 0;                        ///< identities left to train on
};

/// How many of `identities` identities a share holds out: round(share * identities), at least 1
/// when share > 0. Throws std::invalid_argument unless 0 <= share < 1.
int validation_identity_count(double share, int identities);

/// The identities held out: the `validation_identity_count` first ones in the order of a 64-bit
/// FNV-1a hash of their names (ties by name). `identities` may hold repeats.
std::vector<std::string> choose_validation_identities(const std::vector<std::string>& identities, double share);

/// Splits `tracks` (one split of a dataset) into training and validation tracks by identity.
/// share 0: everything trains. Errors, naming `source` (the dataset folder): a track without an
/// identity when share > 0 (std::runtime_error: the manifest has no `identity` column or an empty
/// field), and a share that leaves no identity to train on (std::invalid_argument).
ValidationSplit split_validation(std::vector<Track> tracks, double share, const std::string& source);

/// Splits with a list of held-out identities recorded by an earlier run (`--resume`): every one
/// must still exist in `tracks` (std::runtime_error naming `source` otherwise).
ValidationSplit split_validation(std::vector<Track> tracks, const std::vector<std::string>& validation_identities,
                                 const std::string& source);

/// "a,b,c" <-> {"a","b","c"}; identities are manifest fields, so a comma inside one is refused.
std::string join_identities(const std::vector<std::string>& identities);
std::vector<std::string> parse_identities(const std::string& text);

/// A 64-bit FNV-1a hash (16 hex digits) of a dataset folder's content: manifest.csv's bytes (when
/// there is one) and the bytes of every file it lists, in manifest order, each preceded by its
/// name; without a manifest, every *.npy of the folder in name order. Two folders with the same
/// fingerprint hold the same tracks. Throws std::runtime_error naming an unreadable file.
std::string dataset_fingerprint(const std::string& dir);
/// The same hash of one file's bytes.
std::string file_fingerprint(const std::string& path);

}  // namespace suhmo::data
