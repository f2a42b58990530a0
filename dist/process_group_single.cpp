// ProcessGroup of a build without MPI (-DSUHMO_MPI=OFF): this process alone.
#include <cstdlib>

#include "dist/process_group.hpp"

SUHMO_BEGIN
namespace dist {

std::atomic<bool> ProcessGroup::waiting_{false};

bool ProcessGroup::available() { return false; }

ProcessGroup& ProcessGroup::world() {
  static ProcessGroup group;
  return group;
}

ProcessGroup::ProcessGroup() = default;
ProcessGroup::~ProcessGroup() = default;

void ProcessGroup::average(Real*, std::size_t) {}
void ProcessGroup::average(std::span<double>) {}
int ProcessGroup::largest(int value) { return value; }
std::string ProcessGroup::broadcast(const std::string& bytes) { return bytes; }
void ProcessGroup::abort(int code) { std::_Exit(code); }

}  // namespace dist
SUHMO_END
