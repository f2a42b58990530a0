// suhmo_bench: `suhmo bench` with the counting allocator and both precisions linked in.
//   suhmo_bench --hidden 256 --batch 32 --iters 10 --json out.jsonl [--precision]
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <cxxopts.hpp>

#include "apps/command.hpp"

namespace suhmo::cli {
namespace {
std::vector<Command>& registry() {
  static std::vector<Command> c;
  return c;
}
}  // namespace
bool register_command(const Command& c) {
  registry().push_back(c);
  return true;
}
const std::vector<Command>& commands() { return registry(); }
}  // namespace suhmo::cli

int main(int argc, char** argv) {
  using namespace suhmo::cli;
  for (const Command& c : commands()) {
    if (std::string(c.name) != "bench") continue;
    try {
      return c.run(argc, argv);
    } catch (const UsageError& e) {
      std::fprintf(stderr, "suhmo_bench: error: %s\n", e.what());
      return 2;
    } catch (const cxxopts::exceptions::exception& e) {
      std::fprintf(stderr, "suhmo_bench: error: %s\n", e.what());
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "suhmo_bench: error: %s\n", e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "suhmo_bench: the bench command is not linked in\n");
  return 1;
}
