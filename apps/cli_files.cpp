#include "apps/cli_files.hpp"

#include <stdexcept>

#include "io/paths.hpp"

namespace suhmo::cli {

void require_files(const std::vector<FlagPath>& outputs, const std::vector<FlagPath>& inputs) {
  for (const FlagPath& in : inputs)
    if (!in.path.empty()) io::require_input_file(in.path, in.flag);
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const FlagPath& out = outputs[i];
    if (out.path.empty()) continue;
    io::require_output(out.path, out.flag);
    for (const FlagPath& in : inputs)
      if (!in.path.empty()) io::require_distinct(out.path, out.flag, in.path, in.flag);
    for (std::size_t j = 0; j < i; ++j)
      if (!outputs[j].path.empty() && (outputs[j].path == out.path || io::same_file(outputs[j].path, out.path)))
        throw std::runtime_error(out.flag + " " + out.path + " is the same file as " + outputs[j].flag + " " + outputs[j].path);
  }
}

}  // namespace suhmo::cli
