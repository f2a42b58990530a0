// Manifest (manifest.csv) reading, validation and writing.
#include "data/manifest.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <stdexcept>

#include "io/atomic_file.hpp"

namespace suhmo::data {

namespace fs = std::filesystem;

namespace {

/// A field as quoted in a message: long ones (a corrupt or binary file) shortened, so an
/// error stays one readable line.
std::string excerpt(const std::string& field) {
  constexpr std::size_t kMax = 80;
  std::string out;
  for (char c : field.substr(0, kMax)) out += static_cast<unsigned char>(c) < 0x20 ? '?' : c;
  if (field.size() > kMax) out += "... (" + std::to_string(field.size()) + " bytes)";
  return out;
}

[[noreturn]] void fail(const std::string& name, std::size_t line, const std::string& problem) {
  throw std::runtime_error("manifest '" + name + "' line " + std::to_string(line) + ": " + problem);
}

double parse_positive(const std::string& text, const std::string& column, const std::string& name,
                      std::size_t line) {
  double v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(v))
    fail(name, line, "column '" + excerpt(column) + "': '" + excerpt(text) + "' is not a number");
  if (v <= 0) fail(name, line, "column '" + excerpt(column) + "' must be positive, got " + excerpt(text));
  return v;
}

std::string quote_if_needed(const std::string& field) {
  if (field.find_first_of(",\"\r\n") == std::string::npos) return field;
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

// The typed columns, in the order write_manifest emits them.
const std::vector<std::string> kKnownColumns{"file", "identity", "fps", "split", "width", "height"};

ManifestRow make_row(const std::vector<std::string>& header, const std::vector<std::string>& fields,
                     const std::string& name, std::size_t line) {
  if (fields.size() != header.size())
    fail(name, line, "has " + std::to_string(fields.size()) + " fields, the header has " + std::to_string(header.size()));
  ManifestRow row;
  row.line = line;
  for (std::size_t i = 0; i < header.size(); ++i) {
    const std::string& col = header[i];
    const std::string& v = fields[i];
    if (col == "file") row.file = v;
    else if (col == "identity") row.identity = v;
    else if (col == "split") row.split = v;
    else if (col == "fps") row.fps = parse_positive(v, col, name, line);
    else if (col == "width") row.width = v.empty() ? 0 : parse_positive(v, col, name, line);
    else if (col == "height") row.height = v.empty() ? 0 : parse_positive(v, col, name, line);
    else row.extra.emplace_back(col, v);
  }
  if (row.file.empty()) fail(name, line, "empty 'file' field");
  return row;
}

void check_header(const std::vector<std::string>& header, const std::string& name) {
  std::set<std::string> seen;
  for (const std::string& col : header)
    if (!seen.insert(col).second) fail(name, 1, "duplicate column '" + excerpt(col) + "'");
  if (!seen.count("file")) fail(name, 1, "header lacks the required column 'file'");
}

}  // namespace

const std::string& ManifestRow::get(const std::string& column) const {
  static const std::string empty;
  for (const auto& [key, value] : extra)
    if (key == column) return value;
  return empty;
}

std::vector<std::vector<std::string>> parse_csv(const std::string& text, const std::string& name,
                                                std::vector<std::size_t>* first_line) {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  bool quoted = false, field_was_quoted = false;
  std::size_t line = 1, record_line = 1;

  const auto end_record = [&] {
    record.push_back(std::move(field));
    field.clear();
    field_was_quoted = false;
    // A blank line is not a record (it would be one empty field); skipping it tolerates a
    // trailing blank line.
    if (!(record.size() == 1 && record[0].empty())) {
      records.push_back(std::move(record));
      if (first_line) first_line->push_back(record_line);
    }
    record.clear();
  };

  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') field += text[++i];
      else if (c == '"') quoted = false;
      else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"') {
      if (!field.empty() || field_was_quoted) fail(name, line, "stray '\"' inside an unquoted field");
      quoted = field_was_quoted = true;
    } else if (c == ',') {
      record.push_back(std::move(field));
      field.clear();
      field_was_quoted = false;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      end_record();
      record_line = ++line;
    } else {
      if (field_was_quoted) fail(name, line, "text after the closing '\"' of a quoted field");
      field += c;
    }
  }
  if (quoted) fail(name, record_line, "unterminated quoted field");
  if (!field.empty() || field_was_quoted || !record.empty()) end_record();
  return records;
}

Manifest read_manifest(const std::string& path, bool check_files) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open manifest '" + path + "'");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Spreadsheet programs save CSV with a UTF-8 byte-order mark; it is not part of the first column's name.
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);

  std::vector<std::size_t> lines;
  const auto records = parse_csv(text, path, &lines);
  if (records.empty()) fail(path, 1, "empty manifest (no header)");
  const std::vector<std::string>& header = records[0];
  check_header(header, path);

  Manifest m{path, {}};
  const fs::path dir = fs::path(path).parent_path();
  std::set<std::string> files;
  for (std::size_t r = 1; r < records.size(); ++r) {
    ManifestRow row = make_row(header, records[r], path, lines[r]);
    if (!files.insert(fs::path(row.file).lexically_normal().string()).second)
      fail(path, row.line, "file '" + excerpt(row.file) + "' is listed twice");
    if (check_files && !fs::is_regular_file(dir / row.file)) {
      std::error_code ec;
      fail(path, row.line, "listed file '" + excerpt((dir / row.file).string()) + "' " +
                               (fs::exists(dir / row.file, ec) ? "is not a regular file" : "does not exist"));
    }
    m.rows.push_back(std::move(row));
  }
  return m;
}

void write_manifest(const std::string& path, const std::vector<ManifestRow>& rows) {
  std::vector<std::string> extra_columns;
  for (const ManifestRow& row : rows)
    for (const auto& [key, value] : row.extra)
      if (std::find(extra_columns.begin(), extra_columns.end(), key) == extra_columns.end())
        extra_columns.push_back(key);

  const auto number = [](double v) {
    if (v == 0) return std::string();  // unknown frame size is written as an empty field
    char buf[32];
    const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, ptr);
  };
  const auto write_record = [](std::string& out, const std::vector<std::string>& fields) {
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (i) out += ',';
      out += quote_if_needed(fields[i]);
    }
    out += '\n';
  };

  std::string out;
  std::vector<std::string> header = kKnownColumns;
  header.insert(header.end(), extra_columns.begin(), extra_columns.end());
  write_record(out, header);
  for (const ManifestRow& row : rows) {
    std::vector<std::string> fields{row.file, row.identity, number(row.fps), row.split, number(row.width), number(row.height)};
    for (const std::string& col : extra_columns) fields.push_back(row.get(col));
    write_record(out, fields);
  }
  io::write_file_atomic(path, out);
}

}  // namespace suhmo::data
