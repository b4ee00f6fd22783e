//! `cgpdm`: fit a coupled Gaussian process dynamical model to a recording, inspect it, and
//! generate motion from it with modulated couplings.
//!
//! ```text
//! cgpdm fit walk.bvh [--part upper=JOINTS… --part lower=JOINTS…] [--latent 3] [--order 2]
//!     [--iterations N] [--tolerance F --window W] [--dynamics-kernel rbf+linear+white]
//!     [--downsample K] [--inducing M|dense|auto] [--legacy] -o model.json
//! cgpdm inspect model.json
//! cgpdm evaluate walk.bvh … [fit's options] [--folds 4] [--horizon K] [-o table.csv|table.json]
//! cgpdm generate model.json --frames 600 [--coupling PRESET|m,r=weight] [--phase-shift part=frames]
//!     [--switch frame:PRESET|m,r=weight]
//!     [--seed S] [--stochastic] -o out.bvh|out.c3d|out.csv
//! cgpdm stability model.json [--setting SPEC]… [--phase-shift part=frames] [--frames N]
//!     [-o table.csv|table.json]
//! cgpdm fit RECORDING… --show-parts    # the default split, joint by joint (or marker by marker)
//! cgpdm extract model.json PART -o part.json
//! cgpdm compose upper.json lower.json [--fit-couplings CLIP… [--skip N] [--downsample K] …]
//!     -o composed.json
//! ```
//!
//! Every output path is checked before any work is done, and every file is written to a
//! temporary file beside it and renamed into place: an error or a killed run leaves existing
//! files as they were.
//!
//! Every error is one line on stderr and a non-zero exit status (1 for bad input, 2 for
//! arguments that do not parse).

mod drive;
mod evaluate;
mod fit;
mod generate;
mod input;
mod inspect;
mod modelfile;
mod output;
mod prepare;
mod primitives;
mod stability;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

/// An error for the user: one line, printed as `cgpdm: error: …`.
#[derive(Debug)]
pub struct CliError(String);

impl CliError {
    /// An error with this message.
    pub fn new(msg: impl Into<String>) -> Self {
        CliError(msg.into())
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // One line, whatever the source said.
        let one: Vec<&str> = self
            .0
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect();
        f.write_str(&one.join(" "))
    }
}

#[derive(Parser)]
#[command(
    name = "cgpdm",
    version,
    about = "Coupled Gaussian process dynamical models (Velychko et al. 2014): fit a model to a \
             recording, inspect it, generate motion with modulated couplings"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fit a CGPDM to one or more recordings (BVH, C3D or CSV) and save it as JSON.
    Fit(FitArgs),
    /// Print a model's parts, sizes, objective and relative coupling matrix.
    Inspect(InspectArgs),
    /// Generate frames from a model (BVH for BVH-trained models, C3D for marker-trained models,
    /// CSV for any).
    Generate(GenerateArgs),
    /// Cross-validate the model `fit` would learn against baselines (held-out errors and
    /// motion-quality measures, mean ± s.d. over folds).
    Evaluate(EvaluateArgs),
    /// The attractor of a model's mean dynamics under coupling settings (fixed point, limit
    /// cycle, torus, chaos, divergence), part by part, with the Lyapunov spectrum, the period,
    /// each part's amplitude and, with --phase-shift, the measured and predicted phase-lock
    /// time. Each setting: a spectrum of 3000 steps after a burn-in of 500 (10 blocks), and a
    /// mean roll-out of --frames frames from the start of training sequence 0.
    Stability(StabilityArgs),
    /// Write one part of a model as a primitive file: its observation GP, its own dynamics
    /// expert and coupling, its columns and the recording metadata, for `cgpdm compose`.
    Extract(ExtractArgs),
    /// Put a model together from primitive files: of one model on its own frames (cross
    /// experts cut), or of several models on a recording of the combination
    /// (--fit-couplings), whose frames their couplings are learned on.
    Compose(ComposeArgs),
}

/// What to learn from: the recordings, how they are read and how they are split into parts
/// (shared by `fit` and every command that fits models).
#[derive(Args, Clone)]
pub struct DataArgs {
    /// Recordings: .bvh, .c3d or .csv files, all of one kind; each file (and each value of the
    /// CSV sequence column) is one training sequence.
    #[arg(required = true, value_name = "RECORDING")]
    pub recordings: Vec<PathBuf>,
    /// A part of the model: NAME=J1,J2,… with joint names (BVH, C3D angles), marker names
    /// (C3D markers; `PELVIS` or `CENTROID` is the root) or column names (CSV); a trailing `*`
    /// matches a prefix (`upper=Left*`). Repeat for each part. Without --part, BVH recordings
    /// are split into upper and lower body by the skeleton's structure (legs and pelvis; spine
    /// and everything above it), C3D markers by marker-set conventions (else by height) and
    /// C3D angles by Plug-in Gait names; --show-parts prints the split.
    #[arg(long = "part", value_name = "NAME=JOINTS")]
    pub parts: Vec<String>,
    /// How the recordings are read.
    #[command(flatten)]
    pub read: ReadArgs,
    /// Leave out (hold at their mean) columns whose standard deviation over the training frames
    /// is below this; constant channels (joints that never move) make the likelihood degenerate.
    #[arg(long, default_value_t = 1e-6, value_name = "S")]
    pub min_std: f64,
}

/// How recordings are read (shared by `fit`, every command that fits models, and `compose`'s
/// clip).
#[derive(Args, Clone)]
pub struct ReadArgs {
    /// Keep every K-th frame (120 fps motion capture: 4 gives 30 fps).
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub downsample: usize,
    /// Drop the first N frames of every recording (or CSV sequence) before down-sampling; CMU
    /// BVH files of the cgspeed conversion start with a rest-pose frame: use --skip 1 (fit
    /// reports such glitch frames and suggests the skip).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub skip: usize,
    /// BVH: drop the glitch frames found (frames that jump far from their neighbours and come
    /// back, such as a rest pose at the start); without it they are only reported.
    #[arg(long)]
    pub drop_glitches: bool,
    /// BVH: a motion block with more or fewer frames than `Frames:` declares is an error
    /// (without it the frames present are read, with a note).
    #[arg(long)]
    pub strict: bool,
    /// BVH: leave out the translation columns of position channels below the root (exports
    /// with six channels on every joint); generated BVH then writes each joint's OFFSET there.
    /// Without it, varying translations are modelled and constant ones left out as constant
    /// columns.
    #[arg(long)]
    pub no_translations: bool,
    /// C3D: learn from the Plug-in Gait angle outputs or from the marker trajectories
    /// (positions relative to the pelvis, gaps up to 0.1 s interpolated). auto: the angles when
    /// the file has them, else the markers.
    #[arg(long, value_enum, default_value_t = C3dArg::Auto, value_name = "auto|angles|markers")]
    pub c3d: C3dArg,
    /// CSV: the column that names the sequence of each row (rows of a sequence contiguous).
    #[arg(long, value_name = "NAME")]
    pub sequence_column: Option<String>,
    /// CSV: seconds per input frame (before down-sampling).
    #[arg(long, default_value_t = 1.0 / 30.0, value_name = "SECONDS")]
    pub frame_time: f64,
}

/// `--c3d`: which content of a C3D file is learned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum C3dArg {
    /// Angle outputs when present, else markers.
    Auto,
    /// Plug-in Gait angle outputs.
    Angles,
    /// Marker trajectories.
    Markers,
}

/// The model and how it is learned (shared by `fit` and every command that fits models).
#[derive(Args, Clone)]
pub struct ModelArgs {
    /// Latent dimension of every part. Default: 3 for BVH and C3D recordings (the paper's); for
    /// CSV, each part's own from the PCA spectrum of its columns: the smallest q whose leading
    /// q components explain 95 % of the part's variance, at most (columns − 1).
    #[arg(long)]
    pub latent: Option<usize>,
    /// Dynamics order (1 or 2).
    #[arg(long, default_value_t = 2)]
    pub order: usize,
    /// Iteration cap of the optimiser (SCG). Default: 5000 (200 with --legacy); a fit normally
    /// stops earlier, by the convergence rule (--tolerance, --window).
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Convergence rule: stop when the objective fell by at most this fraction of its
    /// magnitude over the last --window iterations (0: run to the iteration cap).
    #[arg(long, default_value_t = 1e-4, value_name = "FRACTION")]
    pub tolerance: f64,
    /// Window of the convergence rule, in iterations.
    #[arg(long, default_value_t = 100, value_name = "ITERATIONS")]
    pub window: usize,
    /// Dynamics kernel k_mr of every pair of parts: terms joined by `+`, from rbf, linear,
    /// white, bias, matern32, matern52 (the paper: rbf+linear+white for walking, rbf+linear
    /// for the toy examples).
    #[arg(long, default_value = "rbf+linear+white", value_name = "TERMS")]
    pub dynamics_kernel: String,
    /// Learn the dynamics kernels' hyperparameters too. By default they stay fixed at their
    /// initial values (unit variances and length-scale, white 0.01), in the manner of Wang,
    /// Fleet & Hertzmann (2008), and only the latents, observation kernels and couplings are
    /// learned (learned dynamics hyperparameters let the dynamics noise collapse in long fits).
    #[arg(long)]
    pub learn_dynamics: bool,
    /// Weight of each part's dynamics term: `unit`, `balanced` (D/q, Wang et al.'s balanced
    /// GPDM) or a positive number.
    #[arg(long, default_value = "unit", value_name = "WEIGHT")]
    pub dynamics_weight: String,
    /// Floor ρ on each part's dynamics noise, relative to the variance of its latents
    /// (0: none). Default: the library's (`cgpdm::Priors::default`).
    #[arg(long, value_name = "RHO")]
    pub noise_floor: Option<f64>,
    /// Strength κ of the prior that keeps each part's latent variance near 1 (0: none).
    /// Default: the library's.
    #[arg(long, value_name = "KAPPA")]
    pub scale_prior: Option<f64>,
    /// Strength b of the inverse-gamma prior b·v/s on the coupling and dynamics noise variances
    /// s, scaled to the latent variance v (0: none). Default: the library's.
    #[arg(long, value_name = "B")]
    pub noise_prior: Option<f64>,
    /// Precision τ of a log-normal prior on the coupling variances, median 1 (the initial
    /// coupling): τ/2 (ln σ²)² each (0: none). Default: the library's (1; 0 with --legacy).
    #[arg(long, value_name = "TAU")]
    pub coupling_prior: Option<f64>,
    /// Wang et al.'s hyperprior p(α) ∝ 1/α on the kernel hyperparameters and couplings: `on`
    /// or `off`. Default: the library's.
    #[arg(long, value_name = "on|off")]
    pub hyperprior: Option<String>,
    /// Anneal the dynamics weight: fit at each of these weights in turn (for example
    /// `0.1,0.3`), then at the model's own weight (each stage with the same cap and rule).
    #[arg(long, value_delimiter = ',', value_name = "W,W,…")]
    pub anneal: Vec<f64>,
    /// Learn each part's latents as a smooth function of its data: `none`, `linear` (an affine
    /// map of the part's centred data) or `rbf` / `rbf:SCALE` (an RBF network on the training
    /// frames, length-scale SCALE × the median distance between frames; default 1).
    /// Default: linear (none with --legacy).
    #[arg(long, value_name = "none|linear|rbf[:SCALE]")]
    pub back_constraint: Option<String>,
    /// Dense or sparse Gaussian terms: `auto` (dense up to 300 frames, above every term sparse
    /// with 128 inducing inputs), `dense`, or a number M: every part's observation and
    /// dynamics term sparse with M inducing inputs (learned; linear in the number of frames).
    #[arg(long, default_value = "auto", value_name = "M|dense|auto")]
    pub inducing: String,
    /// How the parts are trained: `joint` (every part and coupling together, the paper),
    /// `separate` (each part's own dynamics alone, cross experts cut) or `couplings-only`
    /// (separate, then only the couplings learned with the parts held). Default: joint.
    #[arg(long, value_name = "joint|separate|couplings-only")]
    pub mode: Option<String>,
    /// Each part's dynamics gain a_r, which scales all experts into it so that the couplings
    /// need not double as the experts' amplitude: `learned` or `fixed` (a_r = 1, the paper's
    /// model). Default: learned (fixed with --legacy).
    #[arg(long, value_name = "learned|fixed")]
    pub dynamics_gain: Option<String>,
    /// The settings of the first releases: learned dynamics hyperparameters, Wang's hyperprior,
    /// no scale, coupling or noise prior, no noise floor, fixed dynamics gains, free latents (no back-constraint), no
    /// convergence rule (the fit runs to --iterations, default 200). Later options still apply.
    #[arg(long)]
    pub legacy: bool,
}

/// Arguments of `cgpdm fit`.
#[derive(Args)]
pub struct FitArgs {
    /// The recordings and parts.
    #[command(flatten)]
    pub data: DataArgs,
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Write the model compactly, without the training data: the sufficient statistics of its
    /// sparse terms instead (it can generate, modulate and infer latents, not be refitted;
    /// every term must be sparse, see --inducing).
    #[arg(long)]
    pub compact: bool,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the parts joint by joint (marker by marker, column by column) with the reason for
    /// each placement, and stop without fitting.
    #[arg(long)]
    pub show_parts: bool,
    /// Where to write the model (JSON).
    #[arg(
        short,
        long,
        value_name = "MODEL.json",
        required_unless_present = "show_parts"
    )]
    pub output: Option<PathBuf>,
}

/// Arguments of `cgpdm evaluate`.
#[derive(Args)]
pub struct EvaluateArgs {
    /// The recordings and parts.
    #[command(flatten)]
    pub data: DataArgs,
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Contiguous folds of a single sequence (with two or more sequences, each is left out in
    /// turn).
    #[arg(long, default_value_t = 4, value_name = "K")]
    pub folds: usize,
    /// Horizon in frames of the K-step-ahead error and of mse@K (default: one second).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub horizon: Option<i64>,
    /// An extra column group measured like a part: NAME=JOINTS (as --part); repeatable.
    #[arg(long = "group", value_name = "NAME=JOINTS")]
    pub groups: Vec<String>,
    /// A primitive file (`cgpdm extract`) of a model learned elsewhere; repeat for each part.
    /// Adds the row `composed`: in each fold the primitives are composed on the training
    /// frames (their columns found by name) and their couplings learned. The parts
    /// of every row are then the primitives' (names, columns, latent sizes, order; no --part).
    #[arg(long = "compose", value_name = "PRIMITIVE.json")]
    pub compose: Vec<PathBuf>,
    /// With --compose: the fold's latents `learned` with the couplings or `inferred` and held
    /// (as `compose --clip-latents`).
    #[arg(long, default_value = "learned", value_name = "learned|inferred")]
    pub clip_latents: String,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also write the table: .csv (mean and s.d. per column) or .json (every fold).
    #[arg(short, long, value_name = "TABLE.csv|TABLE.json")]
    pub output: Option<PathBuf>,
}

/// Arguments of `cgpdm stability`.
#[derive(Args)]
pub struct StabilityArgs {
    /// A model written by `cgpdm fit`.
    #[arg(value_name = "MODEL.json")]
    pub model: PathBuf,
    /// One coupling setting, in `generate --coupling`'s grammar (`learned`, `decoupled`,
    /// `A-drives-B`, `scale=X`, `M,R=W`, steps joined by `;`); repeat for several. Without it:
    /// learned, decoupled, every A-drives-B and scale= at 12 log-spaced points 0.01 … 100.
    #[arg(long = "setting", value_name = "SPEC", allow_hyphen_values = true)]
    pub settings: Vec<String>,
    /// Start part PART FRAMES frames later in training sequence 0 than the others
    /// (`upper=20`, as `generate` does), and measure how soon the parts lock back into their
    /// learned phase relation (tolerance 0.1π), against the time the spectrum predicts.
    #[arg(long, value_name = "PART=FRAMES")]
    pub phase_shift: Vec<String>,
    /// Frames of the mean roll-out the amplitudes, period, rest and phase lock are measured
    /// on (the amplitude ratio and period over its last quarter, as `evaluate` measures them,
    /// so periods up to N/8 frames are found).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub frames: usize,
    /// Also write the table: .csv (one row per setting) or .json (a list of objects with
    /// `setting`, `attractor`, `part_attractor`, `period_frames`, `amplitude`, `lyapunov`,
    /// `lock_frames_measured`, `lock_frames_predicted`, …).
    #[arg(short, long, value_name = "TABLE.csv|TABLE.json")]
    pub output: Option<PathBuf>,
}

/// Arguments of `cgpdm extract`.
#[derive(Args)]
pub struct ExtractArgs {
    /// A model written by `cgpdm fit` (not a compact one).
    #[arg(value_name = "MODEL.json")]
    pub model: PathBuf,
    /// The part to extract (name, as `inspect` shows, or index).
    #[arg(value_name = "PART")]
    pub part: String,
    /// Where to write the primitive (JSON).
    #[arg(short, long, value_name = "PRIMITIVE.json")]
    pub output: PathBuf,
}

/// Arguments of `cgpdm compose`.
#[derive(Args)]
pub struct ComposeArgs {
    /// Primitive files written by `cgpdm extract`, one per part of the new model, in order.
    #[arg(required = true, value_name = "PRIMITIVE.json")]
    pub primitives: Vec<PathBuf>,
    /// A recording of the combination (BVH, C3D or CSV; it may be short) that holds every
    /// primitive's columns by name: the parts' latents for its frames are inferred through
    /// their own observation GPs, and the couplings (every σ²_mr and gain, the cross experts
    /// new) are learned on it, the primitives' kernels held. Needed when the primitives come from different models; without it
    /// primitives of one model are put together on that model's frames, cross experts cut.
    #[arg(long = "fit-couplings", value_name = "CLIP", num_args = 1..)]
    pub fit_couplings: Vec<PathBuf>,
    /// How the clip is read (as `fit` reads its recordings; the frame rate must come out as
    /// the primitives').
    #[command(flatten)]
    pub read: ReadArgs,
    /// The clip's latents: `learned` (re-estimated with the couplings under the composition's
    /// dynamics, as an affine map of each part's clip data, starting from the inferred ones;
    /// the primitives' kernels held) or `inferred` (read frame by frame through each
    /// primitive's observation GP and held: only the couplings and gains learned).
    #[arg(long, default_value = "learned", value_name = "learned|inferred")]
    pub clip_latents: String,
    /// Iteration cap of the couplings fit (SCG).
    #[arg(long, default_value_t = cgpdm::DEFAULT_MAX_ITERATIONS)]
    pub iterations: usize,
    /// Convergence rule of the couplings fit (as `fit`; 0: run to the cap).
    #[arg(long, default_value_t = 1e-4, value_name = "FRACTION")]
    pub tolerance: f64,
    /// Window of the convergence rule, in iterations.
    #[arg(long, default_value_t = 100, value_name = "ITERATIONS")]
    pub window: usize,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
    /// Where to write the composed model (JSON, a model file as `fit` writes).
    #[arg(short, long, value_name = "MODEL.json")]
    pub output: PathBuf,
}

/// Arguments of `cgpdm inspect`.
#[derive(Args)]
pub struct InspectArgs {
    /// A model written by `cgpdm fit`.
    #[arg(value_name = "MODEL.json")]
    pub model: PathBuf,
}

/// Arguments of `cgpdm generate`.
#[derive(Args)]
pub struct GenerateArgs {
    /// A model written by `cgpdm fit`.
    #[arg(value_name = "MODEL.json")]
    pub model: PathBuf,
    /// Number of frames to write (including the initial `order` frames).
    #[arg(long, default_value_t = 600)]
    pub frames: usize,
    /// Couplings: a preset (`learned`, `decoupled`, `A-drives-B`, `scale=X`) or relative
    /// couplings `M,R=W` (σ²_RR/σ²_MR of expert M into part R; 0 cuts it), several separated
    /// by `;` or by repeating the option; applied in order.
    #[arg(long, value_name = "PRESET|M,R=W", allow_hyphen_values = true)]
    pub coupling: Vec<String>,
    /// Change the couplings during the roll-out: from frame FRAME on, the setting SPEC (in
    /// `--coupling`'s grammar, applied on top of the setting before it), e.g.
    /// `--switch 200:decoupled --switch 400:scale=10`; repeatable, frames increasing and below
    /// `--frames`.
    #[arg(long, value_name = "FRAME:SPEC", allow_hyphen_values = true)]
    pub switch: Vec<String>,
    /// Start part PART FRAMES frames later in the training sequence than the others
    /// (`upper=20`); repeat for several parts.
    #[arg(long, value_name = "PART=FRAMES")]
    pub phase_shift: Vec<String>,
    /// Training sequence to start from (index, or name as shown by `inspect`).
    #[arg(long, default_value = "0")]
    pub sequence: String,
    /// Drive part PART by a recording (conditional generation): its latents are inferred
    /// frame by frame from the recording through the part's observation GP, and the other
    /// parts are generated from them (`lower=walk.bvh`); repeatable. The recording is read as
    /// the training data were (the model's down-sampling) and must hold the part's columns (by
    /// name) at the model's frame rate; the roll-out is at most as long as the shortest drive.
    /// Not with --stochastic or --switch.
    #[arg(long, value_name = "PART=RECORDING")]
    pub drive: Vec<String>,
    /// Frames skipped at the start of every --drive recording (as fit's --skip; before the
    /// down-sampling).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub drive_skip: usize,
    /// Where the generated parts start in a driven roll-out: `recording` (the latents of the
    /// first drive recording's first frames, for every part whose columns it has; the others
    /// from the training sequence) or `training` (as without --drive).
    #[arg(long, default_value = "recording", value_name = "recording|training")]
    pub drive_start: String,
    /// Draw each step from the predictive distribution instead of taking its mean.
    #[arg(long)]
    pub stochastic: bool,
    /// Seed of the random numbers (--stochastic).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write the latent trajectories of every part as CSV.
    #[arg(long, value_name = "LATENTS.csv")]
    pub latents: Option<PathBuf>,
    /// Where to write the motion: .bvh (models fitted on BVH), .c3d (marker positions, models
    /// fitted on C3D markers) or .csv (any model: its columns).
    #[arg(short, long, value_name = "OUT.bvh|OUT.c3d|OUT.csv")]
    pub output: PathBuf,
}

fn main() -> ExitCode {
    // A safety net: a bug must still end in one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let place = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "cgpdm: internal error (please report): {}{place}",
            msg.replace('\n', " ")
        );
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                e.exit();
            }
            // clap's message is several lines (usage, tips): keep its first line.
            let text = e.render().to_string();
            // The first paragraph (e.g. "the following required arguments were not provided:"
            // and the indented names under it), joined into one line.
            let first: Vec<&str> = text
                .lines()
                .map(str::trim)
                .skip_while(|l| l.is_empty())
                .take_while(|l| !l.is_empty() && !l.starts_with("Usage:"))
                .collect();
            let first = first.join(" ");
            let first = first.strip_prefix("error: ").unwrap_or(&first);
            eprintln!("cgpdm: error: {first} (see `cgpdm --help`)");
            return ExitCode::from(2);
        }
    };
    let result = std::panic::catch_unwind(|| match cli.command {
        Command::Fit(a) => fit::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Generate(a) => generate::run(&a),
        Command::Evaluate(a) => evaluate::run(&a),
        Command::Stability(a) => stability::run(&a),
        Command::Extract(a) => primitives::run_extract(&a),
        Command::Compose(a) => primitives::run_compose(&a),
    });
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("cgpdm: error: {e}");
            ExitCode::FAILURE
        }
        Err(_) => ExitCode::from(101),
    }
}

/// Resolves a part given by name ([`cgpdm::Cgpdm::part_index`]) or index.
pub fn part_index(model: &cgpdm::Cgpdm, s: &str) -> Result<usize, CliError> {
    let s = s.trim();
    model.part_index(s).or_else(|e| match s.parse::<usize>() {
        Ok(i) if i < model.n_parts() => Ok(i),
        _ => Err(CliError::new(e.to_string())),
    })
}
