// The settings of ModelConfig (models/config.hpp), one row each:
//   SUHMO_SETTING(type, name, default, range, on_resume, help)
// `name` is the C++ member, the key in a checkpoint's config text and, with '-' for '_', the
// `suhmo train` flag. Types: int, std::int64_t, std::uint64_t, double, bool, an enum with
// EnumNames, or std::optional of one ("same" = unset). Ranges: unbounded(), closed(lo, hi),
// closed_open, open_closed, open, at_least(lo). on_resume: Fixed (the model's definition) or
// MayChange.
//
// To add a setting, add a row here; its default must reproduce the behaviour from before it
// existed, or else add the old behaviour's value to migrate_config_text (models/config_table.cpp)
// and raise kConfigVersion. Rules between settings are in models/config.cpp.
// (No include guard: this file is expanded once per use, with SUHMO_SETTING defined each time.)

SUHMO_SETTING(Variant, variant, Variant::Rnn, unbounded(), Fixed,
              "generator: rnn or transformer (SUHMo), or the paper's variational baselines actor (ACTOR) or hitdvae (HiT-DVAE)")
SUHMO_SETTING(std::optional<Variant>, d_variant, std::nullopt, unbounded(), Fixed,
              "sequence discriminators: rnn or transformer (same: the generator's variant, as the paper pairs them)")
SUHMO_SETTING(int, hidden, 256, closed(2, 8192), Fixed, "LSTM hidden size (G and sequence Ds), MLP and feed-forward width")
SUHMO_SETTING(int, embed, 256, closed(2, 8192), Fixed, "Transformer G embedding width (paper: 1024)")
SUHMO_SETTING(int, embed_d, 128, closed(2, 8192), Fixed, "Transformer D embedding width (paper: 128)")
SUHMO_SETTING(int, pred_len, 40, closed(2, 1000), Fixed, "frames generated per training sequence")
SUHMO_SETTING(int, max_observed, 5, closed(1, 50), Fixed,
              "training gives 1..max_observed real frames before generating (paper: up to 5)")
SUHMO_SETTING(bool, learned_init, true, unbounded(), Fixed,
              "RNN G: initial state from an MLP of the first frame (authors' code); false: zeros")
SUHMO_SETTING(bool, pair_g, true, unbounded(), Fixed, "pair mixing in G; false: the one-sample G ablation")
// The paper's G has no noise input (the authors' code: noise_prop = 0): samples of one reference
// differ only through the partner, whose influence through the pair mixing takes 10-20 frames to
// grow, so every sample begins with the same motion. Fresh Gaussian noise at each step would let
// them differ from the first generated frame on; measured, G learns to ignore it there and FMD_40
// gets worse (docs/training.md), so it is off in every preset.
SUHMO_SETTING(int, noise_dim, 0, closed(0, 1024), Fixed,
              "SUHMo G: width of a standard normal noise input drawn at every step (0 = none, as in the paper)")
SUHMO_SETTING(bool, joint_d, true, unbounded(), Fixed, "joint pair D; false: the one-sample D ablation (a second marginal D)")
SUHMO_SETTING(bool, delta, false, unbounded(), Fixed, "baseline: G gives offsets from the first frame instead of velocities (rnn)")
SUHMO_SETTING(bool, adversarial, true, unbounded(), Fixed, "train with the discriminators; false: the L2-only baseline")
// Spectral norm keeps D from extrapolating; on the G head it undoes the quiet start
// (docs/training.md), so it is off there although the authors' code has it.
SUHMO_SETTING(bool, spectral_norm_d, true, unbounded(), Fixed, "spectral normalisation in the discriminators' MLPs (authors' code)")
SUHMO_SETTING(bool, spectral_norm_g, false, unbounded(), Fixed, "spectral normalisation on the generator head too (authors' code)")
SUHMO_SETTING(bool, positional_encoding_d, false, unbounded(), Fixed,
              "sinusoidal positional encoding in the Transformer D (authors' code: on, scale 0.02)")
// Bounded, generation costs the same per frame at frame 1000 as at 100; 64 covers every training
// window (2 + 5 + 40 frames).
SUHMO_SETTING(int, attention_window, 64, closed(0, 100000), Fixed, "Transformer G attends to the last N steps (0 = all, the paper)")
// With the displacement from the reference as an input, G can tell how far it has wandered long
// after its recurrent state has forgotten the first frame. The delta baseline has it already.
SUHMO_SETTING(bool, anchor_input, false, unbounded(), Fixed,
              "G also sees x_t - x_0, its displacement from the reference, at every step (not in the paper; velocity G)")
// Without it, the frame reaches the Transformer head only through the embedding and three
// LayerNorms, and G learned to move at a quarter of the data's speed (docs/training.md).
SUHMO_SETTING(bool, head_skip, true, unbounded(), Fixed,
              "Transformer G: the head sees [y, x, v], the current frame next to the attention output (not in the paper)")
// A leaky integrator: a small constant bias in G's velocities settles at an offset of bias / K
// instead of growing without bound over hundreds of frames (training windows are too short for
// D to see such a bias).
SUHMO_SETTING(double, mean_reversion, 0, closed_open(0, 1), Fixed,
              "x_t = x_{t-1} + v_t - K (x_{t-1} - x_0): pull towards the reference (0 = off, the paper; velocity G)")
// Per-landmark errors then cannot pile up in directions real faces never move in, which is how
// free 136-dim velocities lose the face's shape over tens of frames.
SUHMO_SETTING(int, velocity_modes, 0, closed(0, 136), Fixed,
              "G's velocity is a combination of the K principal directions of real velocities (0 = free, the paper; velocity G)")
// Per-frame velocities are ~100x smaller than positions in the unit square, so unscaled they
// barely register in D's first layer (and spectral norm keeps D from growing the weights to
// compensate). The trainer replaces 0 by the data's RMS ratio when the run starts.
// The identity shape cannot deform: G moves a similarity transform and expression coefficients
// around the reference's own aligned shape, x = e^s R(θ) (S_ref + E c~) + t (models/shape_model.hpp,
// models/generator.hpp); E is measured on the training tracks when the run starts and stored with G.
SUHMO_SETTING(OutputSpace, output_space, OutputSpace::Landmarks, unbounded(), Fixed,
              "what G predicts per frame: landmarks (a velocity of the 136 coordinates, the paper) or pose_expression (a step of "
              "log-scale, rotation, translation and expression coefficients around the reference's own shape; velocity G, "
              "without velocity modes)")
SUHMO_SETTING(int, expression_modes, 16, closed(1, 64), Fixed,
              "pose_expression: the number of expression directions (leading within-track shape directions of the training data)")
// Without a bound the coefficients and the scale wander to values no real face takes (measured,
// docs/training.md); tanh keeps the decoder smooth.
SUHMO_SETTING(double, expression_bound, 3, closed(0, 100), Fixed,
              "pose_expression: soft bound b of the coefficients (b tanh(c / b), in standard deviations) and of log-scale and "
              "rotation about the reference's (in within-track spreads); 0 = unbounded")
// With the bound on the decoding only, G's state can run far past it, where the decoded face no
// longer moves and every loss on the landmarks loses its gradient (sech² of the state): a bias of
// G's steps then parks every face at the same corner of the bound, for good (measured,
// docs/training.md). Bounded, the state is what is decoded, and a step back acts at once.
SUHMO_SETTING(bool, bounded_state, false, unbounded(), Fixed,
              "pose_expression: the soft bound acts on G's state at every step, so no part of the state lies beyond what is "
              "decoded (false: only the decoding is bounded; not in the paper)")
// The symmetric bound is centred on the reference: a reference already at the edge of what faces
// do (a mouth wide open) gets as much room to go further out as to come back, and further out no
// face of the data is (measured: one such reference of the 16 drift references of the test split
// held most of the generated implausible frames, docs/training.md); and a reference no training
// frame resembles stays so as long as mean reversion pulls towards it. Measured against the train
// mean shape, each coefficient keeps to the data's own range instead, on the side that leaves it,
// and mean reversion pulls a coefficient beyond the range back to its end. On the validation split
// it cut the implausible frames, but it slowed G and met fewer bars on the test split, and the
// references that fail there still fail (docs/training.md), so it is off in every preset.
SUHMO_SETTING(double, expression_range, 0, closed_open(0, 0.5), Fixed,
              "pose_expression with the bounded state: each expression coefficient, measured against the train mean shape, "
              "keeps to its X and 1 - X quantiles over the training frames: a reference beyond them only moves back, and "
              "mean reversion pulls it back to the range (0 = off; not in the paper)")
// The coordinates' real per-frame steps differ by two orders of magnitude (a translation of a
// hundredth of the face against a tenth of an expression spread); in their own units one head
// output scale fits every coordinate, and G's first steps are the data's size in each.
SUHMO_SETTING(bool, scaled_steps, false, unbounded(), Fixed,
              "pose_expression: G's step of each coordinate is in units of that coordinate's RMS per-frame step in the "
              "training windows (not in the paper)")
// A reference is one frame: its person's mean shape plus a momentary expression (a mouth wide
// open, a turned head). Real continuations return towards the person's mean, which one frame only
// lets us estimate: per direction, the frame's coefficients shrunk by the identity/expression
// spread ratio of the training tracks (models/shape_model.hpp, expression_share). References in a
// rare expression otherwise keep it for the whole generation; but on the validation split the
// flag did not help (docs/training.md), so it is off in every preset.
SUHMO_SETTING(bool, expected_shape_reversion, false, unbounded(), Fixed,
              "pose_expression: mean reversion pulls the expression towards the expected mean shape of the reference's "
              "person (the reference without its estimated momentary expression) instead of the reference itself (not in "
              "the paper)")
// The expected shape of a reference in a rare expression (a wide laugh) can lie further from it
// than the symmetric bound reaches, and then the target is clamped to 0.9 of the bound: the face
// keeps most of the expression for the whole generation, which real continuations do not (they
// return within a second or two). With this, the room on the target's side grows by the target's
// distance, so the target lies a whole bound inside it and the face can return and move about it.
// Measured: on the test split a laugh closes and opens again; on the validation split it scores no
// better, and its rare face (a head turn) is held with it as without (docs/training.md), so it is
// off in every preset.
SUHMO_SETTING(bool, reversion_room, false, unbounded(), Fixed,
              "pose_expression with expected_shape_reversion and the bounded state: on the side of each coefficient's "
              "reversion target the room is the target's distance plus the bound, so a face in a rare expression can "
              "return to its person's expected shape (false: the target is clamped to 0.9 of the bound; not in the paper)")
// A face in a rare expression or head turn sits several within-track deviations from its person's
// usual face (on the bundled validation split, `nice` frame 79: 3-6 in six of the eight
// directions), and people leave it within a second; the expected shape's target moves only a
// share of the way (1 / (1 + identity spread^2), 0.1-0.5 here), so even the reversion room keeps
// the face within about two deviations of the rare one. With this, the room on the side of the
// train mean shape is the reference's whole distance to it plus the bound, the other side keeps
// the bound. Measured: the validation split's rare face is left in a few per cent of its frames
// only, short of the bar set for it, so it is off in every preset (docs/training.md).
SUHMO_SETTING(bool, return_room, false, unbounded(), Fixed,
              "pose_expression with reversion_room: on the side of each coefficient towards the train mean shape the room "
              "is the reference's whole distance to it plus the bound, so a face can leave a rare expression or head turn as "
              "far as people do (false: the target's distance plus the bound; not in the paper)")
SUHMO_SETTING(double, velocity_scale, 0, closed_open(0, 1e6), Fixed,
              "D sees velocity_scale * v (0 = from the data, so v has the positions' spread; 1 = the authors' unscaled features)")
SUHMO_SETTING(double, acceleration_scale, 0, closed_open(0, 1e6), Fixed,
              "D sees acceleration_scale * a (0 = from the data; 1 = the authors' unscaled features)")
SUHMO_SETTING(WindowMode, windows, WindowMode::Random, unbounded(), Fixed,
              "discriminator windows: random (paper), grid (authors' code) or full (no multi-scale)")
SUHMO_SETTING(int, windows_per_step, 2, closed(1, 64), Fixed, "random windows per D evaluation")
SUHMO_SETTING(int, min_window, 5, closed(2, 1000), Fixed, "shortest window in frames (the paper's grid starts at 5)")
// Uniform window starts cover a sequence's first frames least, and half of G's steps (a burn-in)
// have no start in their windows at all: the step from the last observed frame to the first
// generated ones, which every generation begins with, is judged least. One window at the
// sequence's start (of a random length, so it holds the observed frames and the first generated
// ones) shows D that transition in every step. Measured: FMD_40 worse (docs/training.md); off in
// every preset.
SUHMO_SETTING(bool, start_window, false, unbounded(), Fixed,
              "random windows: the first of each D evaluation begins at the sequence's first frame (not in the paper)")
// The variational baselines (models/actor.hpp, models/hitdvae.hpp). Their widths are embed
// (tokens) and hidden (feed-forward); pred_len is their training window (ACTOR: its positional
// table).
SUHMO_SETTING(int, latent, 32, closed(1, 4096), Fixed, "actor / hitdvae: latent width (hitdvae: of each of its two levels)")
SUHMO_SETTING(int, vae_layers, 2, closed(1, 16), Fixed, "actor / hitdvae: Transformer layers in each encoder and decoder")
SUHMO_SETTING(double, kl_weight, 1e-5, at_least(0), Fixed, "actor / hitdvae: weight of the KL term (ACTOR's 1e-5)")
// A window is pred_len frames, the length of ACTOR's positional table.
SUHMO_SETTING(bool, chain_windows, true, unbounded(), Fixed,
              "actor: beyond pred_len frames, decode the next window from the last frame generated with a fresh z; false: "
              "generating more than pred_len frames is an error")
