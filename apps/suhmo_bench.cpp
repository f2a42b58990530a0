// suhmo_bench: `suhmo bench` with the counting allocator and both precisions linked in (see
// bench/CMakeLists.txt).
//   suhmo_bench --hidden 256 --batch 32 --iters 10 --json out.jsonl [--precision]
#include <cstdio>

#include "apps/command.hpp"

int main(int argc, char** argv) {
  const suhmo::cli::Command* bench = suhmo::cli::find_command("bench");
  if (bench == nullptr) {
    std::fprintf(stderr, "suhmo_bench: the bench command is not linked in\n");
    return 1;
  }
  return suhmo::cli::run_command(*bench, "suhmo_bench", argc, argv);
}
