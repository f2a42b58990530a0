#include "metrics/selection.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "io/atomic_file.hpp"

namespace suhmo::metrics {

namespace {

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) out.push_back(field);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

std::string header_for(const SnapshotScore& s) {
  std::string h = "iteration";
  for (const auto& [name, value] : s.metrics) {
    if (name.find_first_of(",\n\"") != std::string::npos) throw std::invalid_argument("metric name '" + name + "' is not a CSV column");
    h += "," + name;
  }
  return h + ",selection,best,note";
}

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

bool better_snapshot(double candidate, std::optional<double> incumbent) {
  if (!std::isfinite(candidate)) return false;
  return !incumbent || candidate < *incumbent;
}

SelectionLog::SelectionLog(std::string path, std::int64_t keep_through) : path_(std::move(path)) {
  std::ifstream in(path_);
  if (!in) return;
  std::string line;
  bool dropped = false;
  int selection_column = -1;
  while (std::getline(in, line)) {
    if (in.eof()) {  // no '\n': cut short
      dropped = true;
      break;
    }
    if (header_.empty()) {
      const std::vector<std::string> columns = split_commas(line);
      for (std::size_t i = 0; i < columns.size(); ++i)
        if (columns[i] == "selection") selection_column = static_cast<int>(i);
      if (columns.empty() || columns[0] != "iteration" || selection_column < 0)
        throw std::runtime_error(path_ + ": not a validation log (its header has no 'iteration' and 'selection' columns)");
      header_ = line;
      continue;
    }
    const std::vector<std::string> fields = split_commas(line);
    const std::int64_t iteration = std::atoll(line.c_str());
    if (iteration > keep_through || static_cast<int>(fields.size()) <= selection_column) {
      dropped = true;
      continue;
    }
    const double score = std::strtod(fields[static_cast<std::size_t>(selection_column)].c_str(), nullptr);
    if (better_snapshot(score, best_score_)) best_score_ = score, best_iteration_ = iteration;
    rows_.push_back(line);
  }
  if (dropped) write();
}

bool SelectionLog::add(std::int64_t iteration, const SnapshotScore& score) {
  const std::string header = header_for(score);
  if (!header_.empty() && header != header_)
    throw std::runtime_error(path_ + ": its columns (" + header_ + ") differ from this run's validation metrics (" + header +
                             "); `suhmo select --model RUNDIR --apply` scores the run's snapshots again with this binary");
  header_ = header;
  const bool best = better_snapshot(score.selection, best_score_);
  std::string row = std::to_string(iteration);
  for (const auto& [name, value] : score.metrics) row.append(",").append(number(value));
  std::string note = score.note;  // free text in one CSV field
  for (char& c : note)
    if (c == ',' || c == '\n' || c == '"') c = ';';
  row.append(",").append(number(score.selection)).append(best ? ",1," : ",0,").append(note);
  rows_.push_back(row);
  try {
    write();
  } catch (...) {
    rows_.pop_back();
    throw;
  }
  if (best) best_score_ = score.selection, best_iteration_ = iteration;
  return best;
}

void SelectionLog::write() const {
  std::string text = header_.empty() ? "" : header_ + "\n";
  for (const std::string& r : rows_) text += r + "\n";
  if (text.empty()) {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
    return;
  }
  io::write_file_atomic(path_, text);
}

}  // namespace suhmo::metrics
