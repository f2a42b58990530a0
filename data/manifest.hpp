// The dataset manifest: manifest.csv, one row per track file, next to the files it lists.
//
// CSV as in RFC 4180: comma-separated, fields may be double-quoted (then they may hold commas,
// newlines and doubled quotes ""), CRLF or LF line ends. The first record is the header.
// Column `file` is required (path relative to the manifest's folder); `identity`, `fps`,
// `split`, `width`, `height` are read when present; all other columns are kept verbatim in
// `extra` so a manifest can be rewritten without losing information.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "data/landmarks.hpp"

namespace suhmo::data {

struct ManifestRow {
  std::string file;  // relative to the manifest's folder
  std::string identity;
  std::string split;
  double fps = kFps;
  double width = 0, height = 0;  // 0 = unknown (column absent or field empty)
  std::vector<std::pair<std::string, std::string>> extra;  // other columns, in file order
  std::size_t line = 0;  // line of the record in the manifest (1 = header), for error messages

  /// Value of an extra column, or "" when the row has no such column.
  const std::string& get(const std::string& column) const;
};

struct Manifest {
  std::string path;
  std::vector<ManifestRow> rows;
};

/// Reads and validates a manifest: header present, `file` column present, every record with
/// the header's field count, fps/width/height positive numbers, no file listed twice and, when
/// `check_files`, every listed file existing. Errors (std::runtime_error) name path and line.
Manifest read_manifest(const std::string& path, bool check_files = true);

/// Splits CSV text into records of fields; `first_line[i]` receives the line each record starts
/// on. Exposed for tests.
std::vector<std::vector<std::string>> parse_csv(const std::string& text, const std::string& name,
                                                std::vector<std::size_t>* first_line = nullptr);

/// Writes a manifest atomically with columns file,identity,fps,split,width,height followed by
/// every extra column seen (first-seen order); a row lacking an extra column gets "".
void write_manifest(const std::string& path, const std::vector<ManifestRow>& rows);

}  // namespace suhmo::data
