// suhmo: one binary, several sub-commands (see apps/command.hpp).
#include <cxxopts.hpp>
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "apps/command.hpp"

namespace suhmo::cli {

namespace {
std::vector<Command>& registry() {
  static std::vector<Command> c;
  return c;
}

void print_help() {
  std::printf("suhmo: autoregressive GAN for unconditional head motion (SUHMo), on a from-scratch autodiff engine\n\n"
              "usage: suhmo <command> [options]      (suhmo <command> --help for its options)\n\ncommands:\n");
  std::vector<Command> sorted = registry();
  std::sort(sorted.begin(), sorted.end(), [](const Command& a, const Command& b) { return std::strcmp(a.name, b.name) < 0; });
  for (const Command& c : sorted) std::printf("  %-10s %s\n", c.name, c.summary);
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
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    print_help();
    return argc < 2 ? 2 : 0;
  }
  const Command* cmd = nullptr;
  for (const Command& c : commands())
    if (std::strcmp(c.name, argv[1]) == 0) cmd = &c;
  if (cmd == nullptr) {
    std::fprintf(stderr, "suhmo: error: unknown command '%s' (run 'suhmo --help' for the list)\n", argv[1]);
    return 2;
  }
  std::string prog = std::string("suhmo ") + cmd->name;
  std::vector<char*> args(argv + 1, argv + argc);
  args[0] = prog.data();
  try {
    return cmd->run(static_cast<int>(args.size()), args.data());
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), e.what());
    return 2;
  } catch (const cxxopts::exceptions::exception& e) {
    std::fprintf(stderr, "%s: error: %s (see --help)\n", prog.c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), e.what());
    return 1;
  }
}
