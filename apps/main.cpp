// suhmo: one binary, several sub-commands (see apps/command.hpp).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>

#include "apps/command.hpp"

namespace suhmo::cli {

namespace {
void print_help() {
  std::printf("suhmo: autoregressive GAN for unconditional head motion (SUHMo), on a from-scratch autodiff engine\n\n"
              "usage: suhmo <command> [options]      (suhmo <command> --help for its options)\n\ncommands:\n");
  std::vector<Command> sorted = commands();
  std::sort(sorted.begin(), sorted.end(), [](const Command& a, const Command& b) { return std::strcmp(a.name, b.name) < 0; });
  for (const Command& c : sorted) std::printf("  %-10s %s\n", c.name, c.summary);
}
}  // namespace

}  // namespace suhmo::cli

int main(int argc, char** argv) {
  using namespace suhmo::cli;
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    print_help();
    return argc < 2 ? 2 : 0;
  }
  const Command* cmd = find_command(argv[1]);
  if (cmd == nullptr) {
    std::fprintf(stderr, "suhmo: error: unknown command '%s' (run 'suhmo --help' for the list)\n", argv[1]);
    return 2;
  }
  std::string prog = std::string("suhmo ") + cmd->name;
  std::vector<char*> args(argv + 1, argv + argc);
  args[0] = prog.data();
  return run_command(*cmd, prog.c_str(), static_cast<int>(args.size()), args.data());
}
