// Sub-commands of the `suhmo` program. Each lives in its own apps/cmd_<name>.cpp and registers
// itself with SUHMO_COMMAND, so adding a command touches one file.
//
// A command returns the process exit code. It reports user errors by throwing UsageError (bad
// flag / value: exit 2) or any std::exception (bad file, failed run: exit 1); main() prints
// "suhmo <command>: error: <message>" for both.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace suhmo::cli {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);  // argv[0] is "suhmo <name>"
};

bool register_command(const Command& c);
const std::vector<Command>& commands();
/// The registered command called `name`, or nullptr.
const Command* find_command(const char* name);
/// Runs `command` and turns its exceptions into the exit code and the message described above,
/// "<prog>: error: <message>".
int run_command(const Command& command, const char* prog, int argc, char** argv);

}  // namespace suhmo::cli

#define SUHMO_CLI_CONCAT_(a, b) a##b
#define SUHMO_CLI_CONCAT(a, b) SUHMO_CLI_CONCAT_(a, b)
#define SUHMO_COMMAND(name, summary, fn) \
  static const bool SUHMO_CLI_CONCAT(suhmo_command_, __COUNTER__) = ::suhmo::cli::register_command({name, summary, fn})
