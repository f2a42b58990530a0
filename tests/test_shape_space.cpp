// The pose + expression output space (models/shape_model.hpp, ModelConfig::output_space) and the
// discriminator augmentation (losses/d_augment.hpp): the shape model's algebra, both generators'
// gradients, generated frames staying inside the reference's shape span for hundreds of frames,
// checkpoints, and the augmentation applied to real and generated sequences alike.
#include <Eigen/QR>
#include <filesystem>
#include <sstream>
#include <unistd.h>

#include "data/synth.hpp"
#include "losses/d_augment.hpp"
#include "models/animator.hpp"
#include "models/shape_model.hpp"
#include "models/trainer.hpp"
#include "nn/checkpoint.hpp"
#include "tests/module_check.hpp"
#include "tests/tiny_model.hpp"

using namespace suhmo;
using namespace suhmo::ad;
using models::ModelConfig;

namespace {

std::vector<TrackMatrix> frames_of(const std::vector<Track>& tracks) {
  std::vector<TrackMatrix> f;
  for (const Track& t : tracks) f.push_back(t.frames);
  return f;
}

ModelConfig tiny_pose_expression(models::Variant v) {
  ModelConfig c = suhmo::testing::tiny_model_config(v);
  c.output_space = models::OutputSpace::PoseExpression;
  c.expression_modes = 3;
  return c;
}


/// Residual of x (136) outside the linear span of {S, S⊥, E_k, E_k⊥, 1_x, 1_y}, relative to
/// |x − centroid|: every e^s R(θ)(S + E c) + t lies in it (R S = cos θ S + sin θ S⊥, with
/// S⊥ = S rotated by 90°), so a frame of the pose + expression space leaves ~0 outside.
double outside_shape_span(const Eigen::RowVectorXd& x, const Eigen::RowVectorXd& reference, const Eigen::MatrixXd& basis) {
  auto perpendicular = [](const Eigen::VectorXd& u) {
    Eigen::VectorXd p(u.size());
    for (Eigen::Index i = 0; i < u.size() / 2; ++i) p[2 * i] = -u[2 * i + 1], p[2 * i + 1] = u[2 * i];
    return p;
  };
  const Eigen::Index K = basis.cols();
  Eigen::MatrixXd span(136, 4 + 2 * K);
  span.col(0) = reference.transpose();
  span.col(1) = perpendicular(reference.transpose());
  for (Eigen::Index k = 0; k < K; ++k) span.col(2 + 2 * k) = basis.col(k), span.col(3 + 2 * k) = perpendicular(basis.col(k));
  span.col(2 + 2 * K).setZero();
  span.col(3 + 2 * K).setZero();
  for (int i = 0; i < 68; ++i) span(2 * i, 2 + 2 * K) = 1, span(2 * i + 1, 3 + 2 * K) = 1;
  const Eigen::VectorXd y = x.transpose();
  const Eigen::VectorXd fitted = span * span.colPivHouseholderQr().solve(y);
  Eigen::VectorXd centred = y;
  for (int i = 0; i < 68; ++i) centred[2 * i] -= y(Eigen::seq(0, 134, 2)).mean(), centred[2 * i + 1] -= y(Eigen::seq(1, 135, 2)).mean();
  return (y - fitted).norm() / centred.norm();
}

/// Zeroes every weight of G's head and returns its output bias: a head that steps the state by
/// that bias alone, so a test can push one coordinate by a constant.
ad::Parameter constant_step_head(ad::ParamStore& store) {
  ad::Parameter bias;
  for (std::size_t i = 0; i < store.params().size(); ++i) {
    const std::string& name = store.params()[i].name;
    if (name.rfind("head", 0) != 0) continue;
    store.param(i).value().setZero();
    if (name.size() > 5 && name.compare(name.size() - 5, 5, ".bias") == 0) bias = store.param(i);
  }
  return bias;
}

}  // namespace

TEST_CASE("shape model: a unit mean, orthogonal within-track directions, exact poses and fits", "[models][shape]") {
  const std::vector<TrackMatrix> tracks = frames_of(suhmo::testing::tiny_tracks());
  const models::ShapeModel m = models::estimate_shape_model(tracks, 6);
  REQUIRE(m.mean_shape.size() == 136);
  REQUIRE(m.basis.rows() == 136);
  REQUIRE(m.basis.cols() == 6);
  CHECK(std::abs(m.mean_shape.squaredNorm() / 68 - 1) < 1e-9);                       // unit RMS radius
  CHECK(std::abs(m.mean_shape(Eigen::seq(0, 134, 2)).mean()) < 1e-9);                // centred
  const Eigen::MatrixXd gram = m.basis.transpose() * m.basis;
  CHECK((gram - Eigen::MatrixXd(gram.diagonal().asDiagonal())).cwiseAbs().maxCoeff() < 1e-9 * gram.maxCoeff());
  for (int k = 1; k < 6; ++k) CHECK(gram(k, k) <= gram(k - 1, k - 1) + 1e-15);  // leading first
  CHECK(m.explained > 0);
  CHECK(m.log_scale_spread > 0);
  CHECK(m.angle_spread > 0);
  CHECK(m.explained <= 1 + 1e-12);

  // pose_of / shape_in_pose_frame / shape_from_pose_frame invert each other.
  const Eigen::RowVectorXd frame = tracks[1].row(7);
  const models::ShapePose pose = models::pose_of(frame, m.mean_shape);
  const Eigen::RowVectorXd unit = models::shape_in_pose_frame(frame, pose);
  CHECK(std::abs(unit.squaredNorm() / 68 - 1) < 1e-9);
  CHECK((models::shape_from_pose_frame(unit, pose) - frame).cwiseAbs().maxCoeff() < 1e-9 * frame.cwiseAbs().maxCoeff());

  // A frame made by the decoder is fitted back to its pose and coefficients.
  Eigen::VectorXd c(6);
  c << 0.8, -0.5, 0.3, 0.2, -0.1, 0.05;
  const models::ShapePose truth{std::log(120.0), 0.15, 310, 205};
  const Eigen::RowVectorXd made = models::shape_from_pose_frame(unit + (m.basis * c).transpose(), truth);
  const models::PoseExpression fit = models::fit_pose_expression(made, unit, m.basis, 30);
  INFO("coefficients " << fit.coefficients.transpose() << " vs " << c.transpose());
  CHECK((fit.coefficients - c).cwiseAbs().maxCoeff() < 1e-6);
  CHECK(std::abs(fit.pose.angle - truth.angle) < 1e-6);
  CHECK(std::abs(fit.pose.log_scale - truth.log_scale) < 1e-6);
  CHECK(outside_shape_span(made, unit, m.basis) < 1e-9);
  CHECK(outside_shape_span(tracks[2].row(50), unit, m.basis) > 1e-4);  // another frame is not (the check can fail)
}

TEST_CASE("pose + expression generators pass the gradient check", "[gradcheck][models][shape]") {
  const models::ShapeModel shapes = models::estimate_shape_model(frames_of(suhmo::testing::tiny_tracks()), 3);
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    // Bounded coefficients; unbounded with mean reversion and anchor; bounded with scaled steps;
    // bounded with reversion to the expected shape; a bounded state with mean reversion; a
    // bounded state within the data's coefficient range; a bounded state with the room to reach
    // the expected shape (a bound narrow enough that some targets lie beyond it), and that room
    // widened to the mean shape.
    for (int wiring = 0; wiring < 8; ++wiring) {
      ModelConfig c = tiny_pose_expression(variant);
      const bool room = wiring == 6 || wiring == 7;
      c.expression_bound = wiring == 1 ? 0.0 : room ? 0.05 : 3.0;
      c.mean_reversion = wiring == 1 ? 0.1 : wiring == 3 || room ? 0.2 : 0.0;
      c.anchor_input = wiring == 1;
      c.scaled_steps = wiring == 2;
      c.expected_shape_reversion = wiring == 3 || room;
      c.bounded_state = wiring == 4 || wiring == 5 || room;
      if (wiring == 4) c.mean_reversion = 0.1;
      c.expression_range = wiring == 5 ? 0.1 : 0.0;
      c.reversion_room = room;
      c.return_room = wiring == 7;
      nn::Rng rng(3);
      auto g = models::make_generator(c, rng);
      Mat spread(1, 2);
      spread << Real(shapes.log_scale_spread), Real(shapes.angle_spread);
      g->set_shape_model(shapes.mean_shape.cast<Real>(), shapes.basis.cast<Real>(), spread);
      if (c.scaled_steps) {
        Mat steps(1, 4 + c.expression_modes);
        steps << Real(0.01), Real(0.02), Real(0.005), Real(0.007), Real(0.3), Real(0.2), Real(0.4);
        g->set_step_spread(steps);
      }
      if (c.expected_shape_reversion) g->set_expression_share(models::expression_share(shapes).cast<Real>());
      if (c.expression_range > 0) {
        // Narrow enough that some references sit beyond one end (a side with the least room).
        Eigen::MatrixXd range = models::coefficient_range(frames_of(suhmo::testing::tiny_tracks()), shapes, 0.4);
        g->set_expression_range(range.cast<Real>());
      }
      // Faces in the unit square (the training coordinates), two observed frames.
      Mat x0(4, 136), x1(4, 136);
      const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
      for (int b = 0; b < 4; ++b) {
        data::NormalisedWindow w = data::normalise(tracks[static_cast<std::size_t>(b)].frames.topRows(2));
        x0.row(b) = w.frames.row(0).cast<Real>();
        x1.row(b) = w.frames.row(1).cast<Real>();
      }
      // The state of the observed frames is fitted to data (a constant), so the frames are
      // captured, not checked inputs; the weights are what G learns.
      test::check_module(std::string(models::to_string(variant)) + " pose + expression G", g->params(), {},
                         [&](const std::vector<Var>&) {
                           Var a = tape().constant(x0), b = tape().constant(x1);
                           models::Rollout r = models::rollout(*g, {a, b}, sub(b, a), 3);
                           std::vector<Var> out(r.positions.begin() + 2, r.positions.end());
                           out.insert(out.end(), r.reconstruction.begin(), r.reconstruction.end());
                           return concat_rows(out);
                         },
                         200);
    }
  }
}

TEST_CASE("pose + expression step spread: the RMS per-frame step of each coordinate, and the trainer sets it", "[models][shape]") {
  const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
  const models::ShapeModel m = models::estimate_shape_model(frames_of(tracks), 3);
  const Eigen::RowVectorXd unit = models::shape_in_pose_frame(tracks[0].frames.row(0), models::pose_of(tracks[0].frames.row(0), m.mean_shape));
  // Windows that step back and forth by exactly `step` in every coordinate: the RMS step is |step|.
  Eigen::RowVectorXd step(7);
  step << 0.01, -0.02, 0.5, 0.25, 0.3, -0.2, 0.1;
  std::vector<TrackMatrix> windows;
  for (int w = 0; w < 3; ++w) {
    TrackMatrix window(12, 136);
    for (int t = 0; t < 12; ++t) {
      const Eigen::RowVectorXd p = (t % 2 == 1 ? 1.0 : 0.0) * step;
      const models::ShapePose pose{std::log(40.0 + w) + p[0], 0.1 * w + p[1], 100 + p[2], 80 + p[3]};
      window.row(t) = models::shape_from_pose_frame(unit + (m.basis * p.tail(3).transpose()).transpose(), pose);
    }
    windows.push_back(window);
  }
  const Eigen::RowVectorXd spread = models::pose_expression_step_spread(windows, m.mean_shape, m.basis);
  INFO("spread " << spread << " against " << step.cwiseAbs());
  CHECK((spread - step.cwiseAbs()).cwiseAbs().maxCoeff() < 1e-4 * step.cwiseAbs().maxCoeff());
  // A coordinate that never moves gets a floor, not zero; windows that do not move are refused.
  std::vector<TrackMatrix> still(2, TrackMatrix(windows[0].row(0).replicate(5, 1)));
  CHECK_THROWS_AS(models::pose_expression_step_spread(still, m.mean_shape, m.basis), std::invalid_argument);

  ModelConfig c = tiny_pose_expression(models::Variant::Rnn);
  c.scaled_steps = true;
  models::Trainer trainer(c, suhmo::testing::tiny_training_config(), tracks);
  const Mat set = trainer.generator().params().find("step_spread").value();
  CHECK(set.cols() == 4 + c.expression_modes);
  CHECK(set.minCoeff() > 0);
  for (int i = 0; i < 3; ++i) REQUIRE(trainer.step().finite());
  ModelConfig landmarks = suhmo::testing::tiny_model_config(models::Variant::Rnn);
  landmarks.scaled_steps = true;
  CHECK_THROWS_AS(landmarks.validate(), std::invalid_argument);
}

TEST_CASE("expected shape reversion: a still G settles on the reference without its expected expression", "[models][shape]") {
  const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
  const models::ShapeModel m = models::estimate_shape_model(frames_of(tracks), 3);
  REQUIRE(m.identity_spread.size() == 3);
  CHECK(m.identity_spread.minCoeff() > 0);
  const Eigen::RowVectorXd share = models::expression_share(m);
  CHECK((share - (1.0 + m.identity_spread.array().square()).inverse().matrix()).cwiseAbs().maxCoeff() < 1e-15);
  // expression_coefficients inverts E c.
  Eigen::RowVectorXd c(3);
  c << 0.7, -1.2, 0.4;
  CHECK((models::expression_coefficients(c * m.basis.transpose(), m.basis) - c).cwiseAbs().maxCoeff() < 1e-9);

  const Eigen::RowVectorXd reference = tracks[3].frames.row(0);
  for (bool expected : {false, true}) {
    ModelConfig config = tiny_pose_expression(models::Variant::Rnn);
    config.mean_reversion = 0.1;
    config.expected_shape_reversion = expected;
    models::Trainer trainer(config, suhmo::testing::tiny_training_config(), tracks);
    // A head with zero weights steps by nothing: the state follows the mean reversion alone.
    ad::ParamStore& store = trainer.generator().params();
    constant_step_head(store);  // its bias is zero too: G steps by nothing
    const Mat mean = store.find("mean_shape").value();
    const Eigen::MatrixXd basis = store.find("expression_basis").value().cast<double>();
    models::AnimatorOptions o;
    o.samples = 2;
    const TrackMatrix last = models::animate(trainer.generator(), reference, 300, o)[0].bottomRows(1);
    const Eigen::RowVectorXd own = models::shape_in_pose_frame(reference, models::pose_of(reference, mean.cast<double>()));
    Eigen::RowVectorXd settled = own;
    if (expected) {
      const Eigen::RowVectorXd moved = -share.cwiseProduct(models::expression_coefficients(own - mean.cast<double>(), basis));
      REQUIRE(moved.cwiseAbs().maxCoeff() < 0.9 * config.expression_bound);  // inside the bound: no clamp
      settled += moved * basis.transpose();
    }
    const Eigen::RowVectorXd shape = models::shape_in_pose_frame(last, models::pose_of(last, mean.cast<double>()));
    INFO((expected ? "expected shape" : "reference") << ": last frame off by " << (shape - settled).cwiseAbs().maxCoeff());
    CHECK((shape - settled).cwiseAbs().maxCoeff() < 1e-3 * settled.cwiseAbs().maxCoeff());
    if (expected) CHECK((shape - own).cwiseAbs().maxCoeff() > 1e-2 * own.cwiseAbs().maxCoeff());  // it did move
    tape().clear();
  }
  ModelConfig still = tiny_pose_expression(models::Variant::Rnn);
  still.expected_shape_reversion = true;
  CHECK_THROWS_WITH(still.validate(), Catch::Contains("expected_shape_reversion"));
}

TEST_CASE("reversion room: a still G reaches an expected shape that lies beyond the bound", "[models][shape]") {
  const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
  const models::ShapeModel m = models::estimate_shape_model(frames_of(tracks), 3);
  const Eigen::RowVectorXd share = models::expression_share(m);
  const Eigen::RowVectorXd reference = tracks[3].frames.row(0);
  const double bound = 0.05, reversion = 0.1;
  enum Room { kClamped, kToTarget, kToMean };
  // The last frame's coefficients (against the reference's own shape) after 300 frames of a G
  // whose head steps by nothing; `coefficients` gets the reference's against the mean shape.
  Eigen::RowVectorXd coefficients;
  auto settle = [&](Room room) {
    ModelConfig config = tiny_pose_expression(models::Variant::Rnn);
    config.expression_bound = bound;
    config.mean_reversion = reversion;
    config.bounded_state = true;
    config.expected_shape_reversion = true;
    config.reversion_room = room != kClamped;
    config.return_room = room == kToMean;
    models::Trainer trainer(config, suhmo::testing::tiny_training_config(), tracks);
    ad::ParamStore& store = trainer.generator().params();
    constant_step_head(store);  // its bias is zero too: G steps by nothing
    const Mat mean = store.find("mean_shape").value();
    const Eigen::MatrixXd basis = store.find("expression_basis").value().cast<double>();
    const Eigen::RowVectorXd own = models::shape_in_pose_frame(reference, models::pose_of(reference, mean.cast<double>()));
    coefficients = models::expression_coefficients(own - mean.cast<double>(), basis);
    models::AnimatorOptions o;
    o.samples = 2;
    const TrackMatrix last = models::animate(trainer.generator(), reference, 300, o)[0].bottomRows(1);
    tape().clear();
    return Eigen::RowVectorXd(models::fit_pose_expression(last, own, basis).coefficients.transpose());
  };
  const Eigen::RowVectorXd clamped = settle(kClamped), reached = settle(kToTarget), to_mean = settle(kToMean);
  const Eigen::RowVectorXd target = -share.cwiseProduct(coefficients);
  INFO("target " << target << "; settled without the room " << clamped << ", with it " << reached << ", with the room to the mean "
                 << to_mean);
  REQUIRE(target.cwiseAbs().maxCoeff() > 2 * bound);  // the case the room is for
  // The bounded state's fixed point q = a tanh(((1 - K) q + K t) / a), a the room on t's side.
  auto fixed_point = [&](double t, double a) {
    double q = 0;
    for (int i = 0; i < 2000; ++i) q = a * std::tanh(((1 - reversion) * q + reversion * t) / a);
    return q;
  };
  for (Eigen::Index k = 0; k < target.size(); ++k) {
    // The room: the bound plus |t| towards the target, or plus the whole distance |c| to the
    // mean shape with the room to the mean; the bound without (where t is clamped to 0.9 of it).
    const double t = target[k], a = bound + std::abs(t), a_mean = bound + std::abs(coefficients[k]);
    CHECK(std::abs(reached[k] - fixed_point(t, a)) < 1e-3 * a);
    CHECK(std::abs(to_mean[k] - fixed_point(t, a_mean)) < 1e-3 * a_mean);
    CHECK(std::abs(clamped[k]) < bound);
    if (std::abs(t) > 2 * bound) CHECK(std::abs(reached[k]) > 2 * bound);  // past where the clamp stops
  }
  // Where the share is small, the room to the mean is much wider, and the face settles closer to its target.
  Eigen::Index widest = 0;
  target.cwiseAbs().maxCoeff(&widest);
  CHECK(std::abs(to_mean[widest] - target[widest]) < std::abs(reached[widest] - target[widest]));
  ModelConfig unbounded_state = tiny_pose_expression(models::Variant::Rnn);
  unbounded_state.mean_reversion = reversion;
  unbounded_state.expected_shape_reversion = true;
  unbounded_state.reversion_room = true;
  CHECK_THROWS_WITH(unbounded_state.validate(), Catch::Contains("reversion_room"));
  ModelConfig no_room = tiny_pose_expression(models::Variant::Rnn);
  no_room.return_room = true;
  CHECK_THROWS_WITH(no_room.validate(), Catch::Contains("return_room"));
}

TEST_CASE("bounded state: a face G pushed to the bound comes back as soon as G steps back", "[models][shape]") {
  const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
  const Eigen::RowVectorXd reference = tracks[3].frames.row(0);
  // Frames until the first expression coefficient, pushed towards +bound for 100 frames, is
  // below zero once the push is reversed; and the largest coefficient decoded meanwhile.
  auto frames_to_return = [&](bool bounded, double& largest) {
    ModelConfig config = tiny_pose_expression(models::Variant::Rnn);
    config.expression_bound = 1;
    config.mean_reversion = 0.05;
    config.bounded_state = bounded;
    models::Trainer trainer(config, suhmo::testing::tiny_training_config(), tracks);
    ad::ParamStore& store = trainer.generator().params();
    ad::Parameter push = constant_step_head(store);
    REQUIRE(push.defined());
    REQUIRE(push.cols() == 4 + config.expression_modes);
    const Mat mean = store.find("mean_shape").value();
    const Eigen::MatrixXd basis = store.find("expression_basis").value().cast<double>();
    const Eigen::RowVectorXd own = models::shape_in_pose_frame(reference, models::pose_of(reference, mean.cast<double>()));
    models::AnimatorOptions o;
    o.samples = 1;
    models::FaceAnimator animator(trainer.generator(), o);
    animator.reset(reference);
    largest = 0;
    for (int t = 0; t < 200; ++t) {
      push.value()(0, 4) = Real(t < 100 ? 0.5 : -0.5);
      const Eigen::RowVectorXd frame = animator.next().row(0);
      const double c = models::fit_pose_expression(frame, own, basis).coefficients[0];
      largest = std::max(largest, std::abs(c));
      if (t >= 100 && c < 0) return t - 99;
    }
    return 1000;
  };
  double largest_unbounded = 0, largest_bounded = 0;
  const int unbounded = frames_to_return(false, largest_unbounded);
  const int bounded = frames_to_return(true, largest_bounded);
  INFO("frames back: unbounded state " << unbounded << ", bounded state " << bounded);
  // Unbounded, the state ran to about 0.5 / 0.05 = 10 bounds deep and needs ln 2 / 0.05 = 14 frames.
  CHECK(unbounded > 10);
  CHECK(bounded <= 3);
  CHECK(largest_unbounded > 0.99);  // the unbounded state decodes at the bound
  // Bounded, the push settles where q = tanh(0.95 q + 0.5): at 0.87, inside the bound.
  CHECK(largest_bounded > 0.85);
  CHECK(largest_bounded < 0.9);

  ModelConfig landmarks = suhmo::testing::tiny_model_config(models::Variant::Rnn);
  landmarks.bounded_state = true;
  CHECK_THROWS_WITH(landmarks.validate(), Catch::Contains("bounded_state"));
  ModelConfig unbounded_expression = tiny_pose_expression(models::Variant::Rnn);
  unbounded_expression.expression_bound = 0;
  unbounded_expression.bounded_state = true;
  CHECK_THROWS_WITH(unbounded_expression.validate(), Catch::Contains("bounded_state"));
}

TEST_CASE("expression range: the data's quantiles, and a reference beyond them only moves back", "[models][shape]") {
  const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
  const models::ShapeModel shapes = models::estimate_shape_model(frames_of(tracks), 3);
  const Eigen::MatrixXd range = models::coefficient_range(frames_of(tracks), shapes, 0.1);
  const Eigen::MatrixXd wider = models::coefficient_range(frames_of(tracks), shapes, 0.01);
  for (Eigen::Index k = 0; k < 3; ++k) {
    CHECK(range(0, k) < range(1, k));
    CHECK(wider(0, k) <= range(0, k));
    CHECK(wider(1, k) >= range(1, k));
  }
  CHECK_THROWS_WITH(models::coefficient_range(frames_of(tracks), shapes, 0.5), Catch::Contains("quantile"));

  const Eigen::RowVectorXd reference = tracks[3].frames.row(0);
  // The largest, the smallest and the last first coefficient (about the reference) of 100 frames
  // that G pushes up by `push_size`, then of 100 it pushes down, with the range's high end at
  // `high_end` standard deviations from the reference (negative: the reference is beyond it) and
  // the low end far.
  auto extremes = [&](double high_end, double push_size, double& largest, double& smallest, double& last) {
    ModelConfig config = tiny_pose_expression(models::Variant::Rnn);
    config.expression_bound = 1;
    config.mean_reversion = 0.05;
    config.bounded_state = true;
    config.expression_range = 0.1;
    models::Trainer trainer(config, suhmo::testing::tiny_training_config(), tracks);
    ad::ParamStore& store = trainer.generator().params();
    // The trainer measured the range on its tracks.
    const Eigen::MatrixXd measured = store.find("expression_range").value().cast<double>();
    CHECK((measured - models::coefficient_range(frames_of(tracks), models::estimate_shape_model(frames_of(tracks), 3), 0.1))
              .cwiseAbs()
              .maxCoeff() < 1e-4);
    ad::Parameter push = constant_step_head(store);
    REQUIRE(push.defined());
    const Mat mean = store.find("mean_shape").value();
    const Eigen::MatrixXd basis = store.find("expression_basis").value().cast<double>();
    const Eigen::RowVectorXd own = models::shape_in_pose_frame(reference, models::pose_of(reference, mean.cast<double>()));
    const double g = models::expression_coefficients(own - mean.cast<double>(), basis)[0];
    ad::Parameter limits = store.find("expression_range");
    limits.value()(0, 0) = Real(g - 10);
    limits.value()(1, 0) = Real(g + high_end);
    models::AnimatorOptions o;
    o.samples = 1;
    models::FaceAnimator animator(trainer.generator(), o);
    animator.reset(reference);
    largest = smallest = 0;
    for (int t = 0; t < 200; ++t) {
      push.value()(0, 4) = Real(t < 100 ? push_size : -push_size);
      last = models::fit_pose_expression(animator.next().row(0), own, basis).coefficients[0];
      largest = std::max(largest, last), smallest = std::min(smallest, last);
    }
  };
  double inside_high = 0, inside_low = 0, beyond_high = 0, beyond_low = 0, last = 0;
  extremes(5, 0.5, inside_high, inside_low, last);   // the range is wider than the bound: the symmetric bound
  extremes(-1, 0.5, beyond_high, beyond_low, last);  // the reference is past the high end
  INFO("inside: " << inside_low << " .. " << inside_high << "; beyond the high end: " << beyond_low << " .. " << beyond_high);
  // Inside, the push settles at 0.87 of the bound both ways (the bounded-state test's fixed point).
  CHECK(inside_high > 0.85);
  CHECK(inside_low < -0.85);
  // Beyond the high end, the room upwards is a fifth of the bound; downwards it is the whole bound.
  CHECK(beyond_high > 0.1);
  CHECK(beyond_high < 0.2);
  CHECK(beyond_low < -0.85);
  // A still G: mean reversion keeps a reference inside the range where it is, and moves one 0.5
  // past the high end back towards the end. The bounded state contracts every step, so it settles
  // where q = tanh(0.95 q + 0.05 (-0.5)), at -0.30, not at the end itself.
  double still_high = 0, still_low = 0;
  extremes(0.5, 0.0, still_high, still_low, last);
  CHECK(std::abs(last) < 1e-4);
  extremes(-0.5, 0.0, still_high, still_low, last);
  double settled = 0;
  for (int i = 0; i < 1000; ++i) settled = std::tanh(0.95 * settled - 0.025);
  INFO("a still G from 0.5 past the high end ends at " << last << ", the fixed point is " << settled);
  CHECK(settled < -0.25);
  CHECK(std::abs(last - settled) < 0.01);
  CHECK(still_high < 1e-4);

  ModelConfig free_state = tiny_pose_expression(models::Variant::Rnn);
  free_state.expression_range = 0.1;
  CHECK_THROWS_WITH(free_state.validate(), Catch::Contains("expression_range"));
  ModelConfig both_targets = tiny_pose_expression(models::Variant::Rnn);
  both_targets.bounded_state = true;
  both_targets.mean_reversion = 0.05;
  both_targets.expected_shape_reversion = true;
  both_targets.expression_range = 0.1;
  CHECK_THROWS_WITH(both_targets.validate(), Catch::Contains("expression_range"));
}

TEST_CASE("pose + expression: 300 generated frames stay in the reference's shape span, and a checkpoint reloads them", "[models][shape]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    ModelConfig c = tiny_pose_expression(variant);
    c.pred_len = 8;
    c.spectral_norm_d = true;
    const std::vector<Track> tracks = suhmo::testing::tiny_tracks();
    models::Trainer trainer(c, suhmo::testing::tiny_training_config(), tracks);
    for (int i = 0; i < 20; ++i) REQUIRE(trainer.step().finite());
    const Mat mean = trainer.generator().params().find("mean_shape").value();
    const Mat basis = trainer.generator().params().find("expression_basis").value();
    CHECK(mean.norm() > 0);
    CHECK(basis.norm() > 0);

    const Eigen::RowVectorXd reference = tracks[3].frames.row(0);
    models::AnimatorOptions o;
    o.samples = 2;
    const std::vector<TrackMatrix> seqs = models::animate(trainer.generator(), reference, 300, o);
    const models::ShapePose pose = models::pose_of(reference, mean.cast<double>());
    const Eigen::RowVectorXd own_shape = models::shape_in_pose_frame(reference, pose);
    double worst = 0, moved = 0;
    for (const TrackMatrix& s : seqs) {
      REQUIRE(s.allFinite());
      for (Eigen::Index t = 1; t < s.rows(); ++t) {
        worst = std::max(worst, outside_shape_span(s.row(t), own_shape, basis.cast<double>()));
        moved = std::max(moved, (s.row(t) - reference).cwiseAbs().maxCoeff());
      }
    }
    INFO(models::to_string(variant) << ": largest share outside the span " << worst << ", largest displacement " << moved << " px");
    CHECK(worst < 1e-6);
    CHECK(moved > 0);

    // Saved and loaded (the shape model travels with G), the generator makes the same frames.
    const std::string path = "/tmp/suhmo_shape_space_" + std::to_string(::getpid()) + ".bin";
    nn::save_checkpoint(path, trainer.checkpoint());
    models::LoadedGenerator loaded = models::load_generator(path);
    std::filesystem::remove(path);
    CHECK(loaded.config.output_space == models::OutputSpace::PoseExpression);
    const std::vector<TrackMatrix> again = models::animate(*loaded.generator, reference, 300, o);
    CHECK((again[0] - seqs[0]).cwiseAbs().maxCoeff() == 0.0);
    tape().clear();
  }
}

TEST_CASE("output space settings: texts from before them load as the paper's, pose + expression round-trips and is validated", "[models][shape]") {
  ModelConfig paper;
  std::string old;  // a version 2 text: no output space keys
  std::istringstream lines(paper.to_text());
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("output_space=", 0) != 0 && line.rfind("expression_", 0) != 0)
      old += (line.rfind("config_version=", 0) == 0 ? std::string("config_version=2") : line) + "\n";
  const ModelConfig migrated = ModelConfig::parse(old);
  CHECK(migrated.output_space == models::OutputSpace::Landmarks);
  CHECK(migrated.to_text() == paper.to_text());
  models::TrainConfig train;
  std::string old_train;
  std::istringstream train_lines(train.to_text());
  for (std::string line; std::getline(train_lines, line);)
    if (line.rfind("d_augment", 0) != 0) old_train += (line.rfind("config_version=", 0) == 0 ? std::string("config_version=2") : line) + "\n";
  CHECK(models::TrainConfig::parse(old_train).d_augment == 0);

  ModelConfig c = tiny_pose_expression(models::Variant::Rnn);
  c.expression_bound = 2.5;
  const ModelConfig back = ModelConfig::parse(c.to_text());
  CHECK(back.output_space == models::OutputSpace::PoseExpression);
  CHECK(back.expression_modes == 3);
  CHECK(back.expression_bound == 2.5);
  CHECK(back.to_text() == c.to_text());
  c.velocity_modes = 4;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("velocity_modes"));
  c.velocity_modes = 0;
  c.delta = true;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("delta"));
  c.delta = false;
  c.expression_modes = 0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("expression_modes"));
}

// ---------------------------------------------------------------------------------------------
// Discriminator augmentation
// ---------------------------------------------------------------------------------------------
namespace {
std::vector<Mat> sequence_batch(int frames, int batch, std::mt19937_64& rng) {
  std::vector<Mat> f;
  Mat base = test::uniform(batch, 136, rng, 0.3, 0.7);
  for (int t = 0; t < frames; ++t) f.push_back(base + test::randn(batch, 136, rng, 0.01));
  return f;
}
std::vector<Var> constants(const std::vector<Mat>& m) {
  std::vector<Var> v;
  for (const Mat& x : m) v.push_back(tape().constant(x));
  return v;
}
}  // namespace

TEST_CASE("discriminator augmentation: off draws nothing; on, one similarity per pair for all its frames", "[models][augment]") {
  std::mt19937_64 rng(11);
  const std::vector<Mat> batch = sequence_batch(5, 6, rng);
  tape().clear();
  std::vector<Var> x = constants(batch);
  data::Rng draws(4);
  const data::Rng before = draws;
  losses::Augmented off = losses::augment_for_discriminators(x, {}, draws);
  CHECK(off.transformed == 0);
  CHECK(draws == before);
  for (std::size_t t = 0; t < x.size(); ++t) CHECK(off.positions[t].node() == x[t].node());

  losses::DiscriminatorAugment on;
  on.probability = 1;
  losses::Augmented a = losses::augment_for_discriminators(x, on, draws);
  CHECK(a.transformed == 6);
  // y_t − y_u = e^s R(θ) (x_t − x_u): for one sequence the ratio of displacement norms is the same
  // e^s for every pair of frames, and for its partner too; and the sequence did change.
  for (Index pair = 0; pair < 3; ++pair) {
    const double ratio = (a.positions[1].val().row(2 * pair) - a.positions[0].val().row(2 * pair)).norm() /
                         (batch[1].row(2 * pair) - batch[0].row(2 * pair)).norm();
    for (Index m = 0; m < 2; ++m)
      for (std::size_t t = 1; t < x.size(); ++t) {
        const Index row = 2 * pair + m;
        const double r = (a.positions[t].val().row(row) - a.positions[0].val().row(row)).norm() / (batch[t].row(row) - batch[0].row(row)).norm();
        CHECK(std::abs(r - ratio) < 1e-9);
      }
    const double across = (a.positions[2].val().row(2 * pair) - a.positions[2].val().row(2 * pair + 1)).norm() /
                          (batch[2].row(2 * pair) - batch[2].row(2 * pair + 1)).norm();
    CHECK(std::abs(across - ratio) < 1e-9);  // the pair's relation is kept
    CHECK((a.positions[3].val().row(2 * pair) - batch[3].row(2 * pair)).cwiseAbs().maxCoeff() > 1e-4);
  }
  tape().clear();
}

TEST_CASE("discriminator augmentation passes the gradient check (similarity and noise)", "[gradcheck][models][augment]") {
  std::mt19937_64 rng(12);
  losses::DiscriminatorAugment o;
  o.probability = 0.7;
  o.noise = 0.01;
  REQUIRE_GRADCHECK("augment_for_discriminators",
                    [&](const std::vector<Var>& x) {
                      data::Rng draws(5);  // the same draws on every evaluation
                      return concat_rows(losses::augment_for_discriminators(x, o, draws).positions);
                    },
                    sequence_batch(3, 4, rng));
}

TEST_CASE("the trainer augments real and generated sequences alike, in the D and the G step", "[models][augment]") {
  ModelConfig c = tiny_pose_expression(models::Variant::Rnn);
  c.output_space = models::OutputSpace::Landmarks;
  for (double p : {0.0, 1.0, 0.5}) {
    models::TrainConfig t = suhmo::testing::tiny_training_config();
    t.batch = 8;
    t.d_augment = p;
    t.d_augment_noise = p > 0 ? 0.002 : 0.0;
    models::Trainer trainer(c, t, suhmo::testing::tiny_tracks());
    long real = 0, fake = 0, g = 0;
    const int steps = 40;
    for (int i = 0; i < steps; ++i) {
      const models::StepStats s = trainer.step();
      REQUIRE(s.finite());
      real += s.augmented_real, fake += s.augmented_fake, g += s.augmented_g;
    }
    const double sequences = steps * t.batch;
    INFO("p " << p << ": real " << real << ", generated (D step) " << fake << ", generated (G step) " << g << " of " << sequences);
    if (p == 0.0) CHECK(real + fake + g == 0);
    if (p == 1.0) CHECK((real == sequences && fake == sequences && g == sequences));
    if (p == 0.5) {  // each of the three is a Binomial(160 pairs, 0.5) count of pairs: 2 x (80 +- 19 at 3 sd)
      for (long n : {real, fake, g}) CHECK(std::abs(n / sequences - 0.5) < 0.12);
    }
  }
}
