// data::write_file_atomic is io::write_file_atomic (io/atomic_file.hpp), kept under this name
// for the callers that still include it from here.
#pragma once

#include "io/atomic_file.hpp"

namespace suhmo::data {
using io::write_file_atomic;
}  // namespace suhmo::data
