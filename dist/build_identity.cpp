#include "data/split.hpp"
#include "dist/process_group.hpp"

SUHMO_BEGIN
namespace dist {

std::string build_identity() {
  // The executable's bytes: two processes of one run must compute alike to the last bit (each
  // applies the averaged gradient to its own copy of the weights), which a binary built for
  // another CPU or from other sources does not promise.
  return "suhmo executable " + data::file_fingerprint("/proc/self/exe");
}

}  // namespace dist
SUHMO_END
