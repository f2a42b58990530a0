#include "data/split.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>

#include "data/manifest.hpp"

namespace suhmo::data {

namespace fs = std::filesystem;

namespace {

constexpr std::uint64_t kFnvOffset = 14695981039346656037ull, kFnvPrime = 1099511628211ull;

std::uint64_t fnv1a(std::uint64_t h, const char* bytes, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(bytes[i]);
    h *= kFnvPrime;
  }
  return h;
}

std::uint64_t fnv1a(std::uint64_t h, const std::string& s) { return fnv1a(h, s.data(), s.size() + 1); }  // with its '\0'

std::uint64_t hash_file(std::uint64_t h, const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string() + " to fingerprint it");
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    h = fnv1a(h, buffer.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw std::runtime_error("cannot read " + path.string() + " to fingerprint it");
  return h;
}

std::string hex16(std::uint64_t h) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

ValidationSplit partition(std::vector<Track> tracks, std::vector<std::string> held_out) {
  std::sort(held_out.begin(), held_out.end());
  held_out.erase(std::unique(held_out.begin(), held_out.end()), held_out.end());
  ValidationSplit s;
  std::set<std::string> training;
  for (Track& t : tracks) {
    if (std::binary_search(held_out.begin(), held_out.end(), t.identity)) {
      s.validation.push_back(std::move(t));
    } else {
      training.insert(t.identity);
      s.train.push_back(std::move(t));
    }
  }
  s.validation_identities = std::move(held_out);
  s.train_identities = static_cast<int>(training.size());
  return s;
}

}  // namespace

int validation_identity_count(double share, int identities) {
  if (!(share >= 0 && share < 1))
    throw std::invalid_argument("--validation-share must be in [0, 1), got " + std::to_string(share));
  if (share == 0 || identities == 0) return 0;
  return std::max(1, static_cast<int>(std::lround(share * identities)));
}

std::vector<std::string> choose_validation_identities(const std::vector<std::string>& identities, double share) {
  std::vector<std::string> names(identities);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  const int n = validation_identity_count(share, static_cast<int>(names.size()));
  std::vector<std::pair<std::uint64_t, std::string>> order;
  for (const std::string& name : names) order.emplace_back(fnv1a(kFnvOffset, name), name);
  std::sort(order.begin(), order.end());
  std::vector<std::string> chosen;
  for (int i = 0; i < n; ++i) chosen.push_back(order[static_cast<std::size_t>(i)].second);
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

ValidationSplit split_validation(std::vector<Track> tracks, double share, const std::string& source) {
  validation_identity_count(share, 1);  // range check first: a bad flag is reported as such
  if (share == 0) return partition(std::move(tracks), {});
  std::vector<std::string> identities;
  for (const Track& t : tracks) {
    if (t.identity.empty())
      throw std::runtime_error("dataset '" + source + "': track '" + t.file + "' has no identity (manifest.csv needs an 'identity' " +
                               "column for a validation split; --validation-share 0 trains without one)");
    identities.push_back(t.identity);
  }
  std::vector<std::string> held_out = choose_validation_identities(identities, share);
  ValidationSplit s = partition(std::move(tracks), held_out);
  if (s.train_identities == 0) {
    char share_text[32];
    std::snprintf(share_text, sizeof share_text, "%g", share);
    throw std::invalid_argument("--validation-share " + std::string(share_text) + " holds out all " +
                                std::to_string(s.validation_identities.size()) + " training identities of '" + source +
                                "', leaving none to train on");
  }
  return s;
}

ValidationSplit split_validation(std::vector<Track> tracks, const std::vector<std::string>& validation_identities,
                                 const std::string& source) {
  std::set<std::string> present;
  for (const Track& t : tracks) present.insert(t.identity);
  for (const std::string& id : validation_identities)
    if (!present.count(id))
      throw std::runtime_error("dataset '" + source + "' has no identity '" + id + "', which the run holds out for validation");
  ValidationSplit s = partition(std::move(tracks), validation_identities);
  if (s.train_identities == 0 && !s.validation_identities.empty())
    throw std::runtime_error("dataset '" + source + "': the run's validation identities leave none to train on");
  return s;
}

std::string join_identities(const std::vector<std::string>& identities) {
  std::string out;
  for (const std::string& id : identities) {
    if (id.find(',') != std::string::npos) throw std::invalid_argument("identity '" + id + "' holds a comma");
    out += (out.empty() ? "" : ",") + id;
  }
  return out;
}

std::vector<std::string> parse_identities(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    if (end > start) out.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

std::string dataset_fingerprint(const std::string& dir) {
  const fs::path root(dir);
  std::uint64_t h = kFnvOffset;
  const fs::path manifest = root / "manifest.csv";
  if (fs::exists(manifest)) {
    h = hash_file(fnv1a(h, "manifest.csv"), manifest);
    for (const ManifestRow& row : read_manifest(manifest.string()).rows) h = hash_file(fnv1a(h, row.file), root / row.file);
  } else {
    std::vector<std::string> files;
    for (const fs::directory_entry& e : fs::directory_iterator(root))
      if (e.is_regular_file() && e.path().extension() == ".npy") files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) h = hash_file(fnv1a(h, f), root / f);
  }
  return hex16(h);
}

std::string file_fingerprint(const std::string& path) { return hex16(hash_file(kFnvOffset, path)); }

}  // namespace suhmo::data
