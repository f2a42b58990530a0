// Uses the installed (or add_subdirectory'd) suhmo library: synthetic data, an untrained
// generator driven from one reference pose, one autodiff gradient, and a PNG of the result.
// Prints "consumer: ok" and exits 0 when every step worked.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "autograd/ops.hpp"
#include "data/synth.hpp"
#include "media/image_io.hpp"
#include "raster/raster.hpp"
#include "models/animator.hpp"
#include "models/generator.hpp"

int run(int argc, char** argv) {
  using namespace suhmo;
  // Data: one short synthetic clip.
  data::SynthOptions so;
  so.clips = 2;
  so.frames = 60;
  const std::vector<Track> clips = data::synthesise(so);
  const Eigen::RowVectorXd reference = clips.at(0).frames.row(0);

  // Model: a small untrained RNN generator, 8 frames from the reference.
  models::ModelConfig cfg;
  cfg.hidden = 16;
  nn::Rng rng(1);
  auto generator = models::make_generator(cfg, rng);
  models::AnimatorOptions ao;
  ao.samples = 2;
  const std::vector<TrackMatrix> motion = models::animate(*generator, reference, 8, ao);
  if (motion.size() != 2 || motion[0].rows() != 9 || !motion[0].allFinite()) {
    std::fprintf(stderr, "consumer: unexpected generated motion\n");
    return 1;
  }

  // Autodiff: d/dx sum(x^2) = 2x.
  ad::Var x = ad::tape().variable(Mat::Constant(2, 3, 1.5));
  ad::Var loss = ad::sum_all(ad::square(x));
  ad::tape().backward(loss);
  const double g = static_cast<double>(x.grad()(0, 0));
  if (std::abs(g - 3.0) > 1e-5) {
    std::fprintf(stderr, "consumer: gradient %g, expected 3\n", g);
    return 1;
  }

  // Media: the last generated frame drawn into a PNG.
  media::Image img(128, 128, media::kWhite);
  const media::Viewport vp = media::fit_viewport(media::bounding_box({motion[0].row(8).data(), 136}), 128, 128);
  media::draw_face(img, {motion[0].row(8).data(), 136}, vp);
  const std::string out = argc > 1 ? argv[1] : "consumer.png";
  media::write_png(out, img);
  std::printf("consumer: ok (%d-frame motion, gradient %.1f, wrote %s)\n", static_cast<int>(motion[0].rows()), g, out.c_str());
  return 0;
}

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: error: %s\n", e.what());
    return 1;
  }
}
