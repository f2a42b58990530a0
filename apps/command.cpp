// The command registry and the error handling every entry point (suhmo, suhmo_bench) shares.
#include "apps/command.hpp"

#include <cxxopts.hpp>
#include <cstdio>
#include <cstring>
#include <exception>

#include "io/atomic_file.hpp"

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

const Command* find_command(const char* name) {
  for (const Command& c : commands())
    if (std::strcmp(c.name, name) == 0) return &c;
  return nullptr;
}

int run_command(const Command& command, const char* prog, int argc, char** argv) {
  // A Ctrl-C, kill or closed terminal must not leave half-written temporary files behind.
  io::remove_temporary_files_on_signals();
  try {
    return command.run(argc, argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog, e.what());
    return 2;
  } catch (const cxxopts::exceptions::exception& e) {
    std::fprintf(stderr, "%s: error: %s (see --help)\n", prog, e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog, e.what());
    return 1;
  }
}

}  // namespace suhmo::cli
