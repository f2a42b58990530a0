// The settings of TrainConfig (models/trainer.hpp), one row each, in the form of
// models/model_settings.inc (read its header: what a row holds, and how to add one).
// (No include guard: this file is expanded once per use, with SUHMO_SETTING defined each time.)

SUHMO_SETTING(int, batch, 32, closed(2, 4096), Fixed, "sequences per step (even: B/2 pairs)")
SUHMO_SETTING(std::int64_t, iters, 2000, closed(1, 1e15), MayChange, "total iterations")
SUHMO_SETTING(double, lr_g, 2e-4, open(0, 1), Fixed, "generator learning rate")
SUHMO_SETTING(double, lr_d, 1e-4, open(0, 1), Fixed, "discriminator learning rate")
SUHMO_SETTING(double, beta1, 0.5, closed_open(0, 1), Fixed, "Adam beta1")
SUHMO_SETTING(double, beta2, 0.999, closed_open(0, 1), Fixed, "Adam beta2")
// The D/G step ratio of WGAN and BigGAN practice: a D that is behind G gives it a moving target;
// each D step draws its own batch, windows and G rollout.
SUHMO_SETTING(int, d_steps, 1, closed(1, 16), Fixed,
              "discriminator steps per generator step (1 = the paper; each D step draws its own batch)")
SUHMO_SETTING(std::int64_t, lr_step, 0, closed(0, 1e15), Fixed, "decay both learning rates every N iterations (0 = never)")
SUHMO_SETTING(double, lr_gamma, 0.1, open_closed(0, 1), Fixed, "learning-rate decay factor")
SUHMO_SETTING(double, clip, 1.0, at_least(0), Fixed, "global gradient-norm clip for G and D (authors' code: 1; 0 = off)")
SUHMO_SETTING(double, lambda_l2, 1e-2, at_least(0), Fixed, "weight of the L2 term to the real continuation (the paper's lambda)")
SUHMO_SETTING(double, lambda_rec, 0, at_least(0), Fixed,
              "weight of the reconstruction L2 on teacher-forced observed frames (authors' code: 1e-3)")
// losses/velocity_moments.hpp: the target moments are measured once, from training windows,
// when the run starts.
SUHMO_SETTING(double, lambda_speed, 0, at_least(0), Fixed,
              "weight of the velocity moment-matching term: the mean and second moment of G's velocities along the data's "
              "principal directions are pulled to the data's (not in the paper; 0 = off)")
// The same moments for displacements over `travel_lag` frames, x_{t+L} - x_t: matched per-frame
// velocities alone are met by motion that goes back and forth (measured: generated 40-frame windows
// move at the real speed yet travel half as far), the lagged ones ask for motion that travels.
// Measured: better on the validation split, fewer bars on the test split (docs/training.md); off
// in every preset.
SUHMO_SETTING(double, lambda_travel, 0, at_least(0), Fixed,
              "weight of the travel term: velocity moment matching applied to displacements over travel_lag frames (not in "
              "the paper; 0 = off)")
SUHMO_SETTING(int, travel_lag, 10, closed(2, 1000), Fixed, "frames between the two ends of the travel term's displacements")
// losses/velocity_moments.hpp, continuation_spread_shortfall: a noise input alone is ignored
// (measured: samples of one reference alike for 10 frames); this asks two rollouts of one start
// with different noise to differ. It costs a second G rollout per G step.
SUHMO_SETTING(double, lambda_spread, 0, at_least(0), Fixed,
              "weight of the continuation spread term: two rollouts of one start with different noise must differ along the "
              "data's principal directions at least as much as real frames differ from their window's first (needs "
              "noise_dim > 0; not in the paper; 0 = off)")
// losses/velocity_moments.hpp, displacement_mean_matching: G moves every reference by one common
// offset, which neither D nor the velocity term penalises. At weight 1 the term lowered the
// implausible share on the validation split; the offset itself stays (docs/training.md).
SUHMO_SETTING(double, lambda_offset, 0, at_least(0), Fixed,
              "weight of the batch-mean displacement term: the mean over the batch of G's displacements from the reference "
              "along the data's principal directions is pulled to zero, in units of the data's RMS displacement (against "
              "one offset shared by every reference; not in the paper; 0 = off)")
// A pretraining schedule: G first learns plausible average dynamics by regression, then the
// adversarial loss adds the motion.
SUHMO_SETTING(std::int64_t, warmup_iters, 0, closed(0, 1e15), Fixed,
              "the first N iterations train G by the L2 term alone (D trains meanwhile; 0 = the paper)")
// G is then trained on the far-from-reference states it drifts into when it generates hundreds
// of frames (training windows hold only ~45). Such steps have no L2 term: no real continuation
// exists that far out.
SUHMO_SETTING(int, burn_in, 0, closed(0, 100000), Fixed,
              "anti-drift: in a share of the steps G first free-runs 2..N frames without gradients and D judges the frames "
              "that follow (0 = off, the paper)")
SUHMO_SETTING(double, burn_in_share, 0.5, closed(0, 1), Fixed, "share of the steps with a burn-in")
// Generation from one pose starts at rest (FaceAnimator: v0 = 0); trained only from moving
// first frames, G met that start nowhere in training and began slowly.
SUHMO_SETTING(bool, start_at_rest, false, unbounded(), Fixed,
              "G is given velocity 0 at the first observed frame, as when it generates from one pose (not in the paper; "
              "false: the real velocity)")
// The GAN practice of ProGAN/BigGAN: ema = ema_decay ema + (1 - ema_decay) w after every G step.
// Training uses the raw G.
SUHMO_SETTING(double, ema_decay, 0, closed_open(0, 1), Fixed,
              "keep an exponential moving average of G's weights with this decay, saved with the checkpoint and used by "
              "generate/eval (not in the paper; 0 = off)")
// GAN quality swings between checkpoints, so a run keeps snapshots to select from.
SUHMO_SETTING(std::int64_t, keep_every, 0, closed(0, 1e9), MayChange,
              "also keep a snapshot every N iterations in RUNDIR/snapshots/ITER, a run directory each, scored on the "
              "validation split into RUNDIR/validation.csv; the best is copied to RUNDIR/best (0 = none)")
// The choice among snapshots must not be the scorer's own sampling noise: with 4 sequences per
// reference, scoring the same snapshots with other generation seeds changed KMD_40 by 6-21 %
// and the RNN's choice in every run measured; with 16, KMD_40 by 3-8 % (docs/training.md).
SUHMO_SETTING(int, validation_samples, 16, closed(2, 1000), Fixed,
              "sequences generated per validation reference to score a snapshot (more: a choice less of the scorer's own "
              "sampling noise, and a slower score)")
// The pace a snapshot's motion is judged against. The validation references are a few windows
// of a few people: on the bundled split they move at 1.34x the pace of the training people (one
// window at 3x), and a generator's pace hardly depends on its reference, so their own
// continuations let through motion far faster than people's (docs/training.md).
SUHMO_SETTING(bool, speed_against_train, true, unbounded(), Fixed,
              "the validation scorer's speed ratio divides by the pace of the training tracks (false: of the "
              "validation references' own continuations)")
// Snapshots are selected on people training never saw, and never on the test split
// (data/split.hpp: which identities, by a hash of their names). The identities held out are
// recorded in the checkpoint next to this share.
SUHMO_SETTING(double, validation_share, 0.2, closed_open(0, 1), Fixed,
              "share of the train split's identities held out, whole, as the validation split snapshots are scored on "
              "(at least one identity; 0 = none; by default only when the data has 2 or more identities)")
// DiffAugment / ADA: discriminators overfit on small data; augmenting real and generated
// sequences alike (losses/d_augment.hpp) does not teach G to produce augmented data.
SUHMO_SETTING(double, d_augment, 0, closed(0, 1), Fixed,
              "probability that a pair of sequences, real or generated, reaches every discriminator through a random "
              "similarity (all frames and both members alike; D and G steps; not in the paper; 0 = off)")
SUHMO_SETTING(double, d_augment_noise, 0, closed(0, 0.1), Fixed,
              "standard deviation of per-frame noise added to the augmented sequences (unit-square units; 0 = none)")
// R1 (Mescheder et al. 2018): a zero-centred gradient penalty on real data keeps D from growing
// steep around the training frames; estimated by a finite difference (losses/gradient_penalty.hpp),
// since the engine has no second-order gradients.
SUHMO_SETTING(double, r1_gamma, 0, closed(0, 1000), Fixed,
              "weight gamma of the R1 penalty gamma/2 E||grad D(real)||^2 in every discriminator's loss, estimated along "
              "one random direction per real window (not in the paper; 0 = off)")
SUHMO_SETTING(double, r1_step, 1e-3, open_closed(0, 0.1), Fixed,
              "finite-difference step of the R1 estimate, in D's input units (unit-square positions)")
SUHMO_SETTING(bool, same_track_pairs, false, unbounded(), Fixed, "pairs are two windows of the same track (false: random pairs)")
SUHMO_SETTING(bool, augment, true, unbounded(), Fixed, "rescale/translation/mirror augmentation")
SUHMO_SETTING(bool, centre_frames, false, unbounded(), Fixed,
              "VoxCeleb2-style per-frame centring instead of per-window normalisation (removes head translation)")
SUHMO_SETTING(int, smoothing, 2, closed(1, 10), Fixed, "positions are a moving average over N frames before normalisation (1 = off)")
SUHMO_SETTING(std::uint64_t, seed, 1, unbounded(), Fixed, "random seed")
