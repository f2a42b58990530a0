// `suhmo synth`: writes a procedural talking-head landmark dataset (data/synth.hpp) in the same
// format as the real data (float32 [T,68,2] .npy files + manifest.csv), split by identity.
#include <cxxopts.hpp>
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "apps/command.hpp"
#include "apps/run_dir.hpp"
#include "data/synth.hpp"

namespace {

int run_synth(int argc, char** argv) {
  cxxopts::Options cli(argv[0], "Write a procedural talking-head landmark dataset (25 fps, iBUG 68 points)");
  cli.add_options()
      ("out", "output folder (must be empty or absent unless --force)", cxxopts::value<std::string>())
      ("clips", "number of clips", cxxopts::value<int>()->default_value("24"))
      ("frames", "frames per clip", cxxopts::value<int>()->default_value("750"))
      ("seed", "random seed (same seed, same bytes)", cxxopts::value<std::uint64_t>()->default_value("1"))
      ("width", "frame width in pixels", cxxopts::value<double>()->default_value("512"))
      ("height", "frame height in pixels", cxxopts::value<double>()->default_value("512"))
      ("test-clips", "clips in the test split (default 20% of --clips)", cxxopts::value<int>())
      ("force", "write into a non-empty output folder")
      ("h,help", "show this help");
  const auto args = suhmo::cli::parse_strict(cli, argc, argv);
  if (args.count("help")) {
    std::cout << cli.help() << "\n";
    return 0;
  }
  if (!args.count("out")) throw suhmo::cli::UsageError("--out DIR is required");

  suhmo::data::SynthOptions o;
  o.clips = args["clips"].as<int>();
  o.frames = args["frames"].as<int>();
  o.seed = args["seed"].as<std::uint64_t>();
  o.width = args["width"].as<double>();
  o.height = args["height"].as<double>();
  if (args.count("test-clips")) {
    o.test_clips = args["test-clips"].as<int>();  // -1 inside means "the default share": not a value to give
    suhmo::cli::require_range("test-clips", o.test_clips, 0, o.clips);
  }
  try {
    suhmo::data::validate(o);
  } catch (const std::invalid_argument& e) {
    throw suhmo::cli::UsageError(e.what());
  }

  const std::string out = args["out"].as<std::string>();
  const auto s = suhmo::data::write_synthetic_dataset(out, o, args.count("force") > 0);
  std::printf("wrote %s: %d clips x %d frames (train %d clips / %d identities, test %d clips / %d identities), "
              "mean IOD %.1f px, mean speed/IOD %.4f per frame\n",
              out.c_str(), s.clips, s.frames, s.train_clips, s.train_identities, s.test_clips, s.test_identities,
              s.mean_iod, s.mean_speed_per_iod);
  return 0;
}

}  // namespace

SUHMO_COMMAND("synth", "write a procedural talking-head landmark dataset", run_synth);
