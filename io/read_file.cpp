#include "io/read_file.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace suhmo::io {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) throw std::runtime_error("cannot read " + path);
  return ss.str();
}

}  // namespace suhmo::io
