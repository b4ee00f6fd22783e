//! The error type of the crate.

use thiserror::Error;

/// Everything that can go wrong when building, fitting, modulating, running or loading a CGPDM.
///
/// Every variant says what was wrong and where (which part, which pair, which field).
#[derive(Debug, Error)]
pub enum CgpdmError {
    /// The model needs at least one part.
    #[error("a CGPDM needs at least one part")]
    NoParts,
    /// A part's specification is unusable (no columns, a column out of range, a latent
    /// dimension of 0 or larger than the part's data dimension, ...).
    #[error("part {part} (`{name}`): {reason}")]
    InvalidPart {
        /// Index of the part.
        part: usize,
        /// Name of the part.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A data column belongs to two parts.
    #[error("data column {column} is used by part {first} and by part {second}")]
    OverlappingParts {
        /// The shared column.
        column: usize,
        /// The first part using it.
        first: usize,
        /// The second part using it.
        second: usize,
    },
    /// A non-finite value in the observations.
    #[error("observation row {row}, column {column} is not finite ({value})")]
    NonFiniteData {
        /// Row (frame) index.
        row: usize,
        /// Column index.
        column: usize,
        /// The value.
        value: f64,
    },
    /// The dynamics order is not 1 or 2.
    #[error("dynamics order must be 1 or 2, got {0}")]
    InvalidOrder(usize),
    /// A part index out of range.
    #[error("part index {index} out of range: the model has {n_parts} parts")]
    PartIndex {
        /// The index given.
        index: usize,
        /// Number of parts.
        n_parts: usize,
    },
    /// A coupling variance that is not positive (∞ is allowed and cuts the expert).
    #[error(
        "coupling variance of expert {m} -> part {r} must be positive (or infinite to cut it), got {value}"
    )]
    InvalidCoupling {
        /// Driving part (row).
        m: usize,
        /// Driven part (column).
        r: usize,
        /// The value.
        value: f64,
    },
    /// Every expert of a part would be cut (σ²_{m,r} = ∞ for all m).
    #[error("every expert of part {r} is cut: at least one coupling into a part must stay finite")]
    AllExpertsCut {
        /// The part left without dynamics.
        r: usize,
    },
    /// A relative coupling σ²_{r,r}/σ²_{m,r} was asked for a pair where it is not defined.
    #[error("relative coupling {m} -> {r}: {reason}")]
    InvalidRelativeCoupling {
        /// Driving part.
        m: usize,
        /// Driven part.
        r: usize,
        /// Why not.
        reason: String,
    },
    /// An initial state for a roll-out that does not fit the model.
    #[error("initial state of part {part}: {reason}")]
    InvalidInitialState {
        /// The part.
        part: usize,
        /// What is wrong.
        reason: String,
    },
    /// A parameter vector of the wrong length.
    #[error("parameter vector has length {got}, expected {expected}")]
    ParamLength {
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A kernel could not be built or evaluated.
    #[error("kernel {place}: {source}")]
    Kernel {
        /// Which kernel (for example `dynamics 0 -> 1`).
        place: String,
        /// The kernel's error.
        #[source]
        source: gp_kernels::KernelError,
    },
    /// A Gaussian term failed (a matrix not positive definite even with the largest jitter).
    #[error("{place}: {source}")]
    Gaussian {
        /// Which term (for example `observation term of part 1`).
        place: String,
        /// The Gaussian term's error.
        #[source]
        source: gplvm::GaussianError,
    },
    /// A Gaussian term (dense or sparse) or its inducing inputs could not be set up or
    /// evaluated for a reason other than a kernel or a factorisation (an inducing count of 0 or
    /// above the term's inputs, inducing inputs of the wrong shape, a kernel without the white
    /// part a sparse term needs as its noise).
    #[error("{place}: {source}")]
    Term {
        /// Which term (for example `dynamics term of part 1`).
        place: String,
        /// The term's error.
        #[source]
        source: gplvm::GplvmError,
    },
    /// The model was stored compactly, without its training data (see
    /// [`crate::Cgpdm::to_saved_compact`]), and the operation needs them.
    #[error("{0} needs the training data, which a compact model does not keep")]
    Compact(String),
    /// Latent inference for new observations failed (see [`crate::Cgpdm::infer_latents`]).
    #[error("latent inference for part {part}: {source}")]
    Inference {
        /// The part.
        part: usize,
        /// The GPLVM's error.
        #[source]
        source: gplvm::GplvmError,
    },
    /// Sequence lengths that do not fit the data (from `gpdm`).
    #[error("sequences: {0}")]
    Sequences(#[from] gpdm::GpdmError),
    /// The optimiser refused to start.
    #[error("optimiser: {0}")]
    Optim(#[from] gp_optim::OptimError),
    /// A non-finite objective value or gradient where a finite one is needed.
    #[error("the objective is not finite at {0}")]
    NonFiniteObjective(String),
    /// A non-finite entry in a parameter vector handed to [`crate::Cgpdm::set_params`].
    #[error("parameter {index} is not finite ({value})")]
    NonFiniteParam {
        /// Index in the full parameter vector (see [`crate::layout`]).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A roll-out that generated a non-finite latent point.
    #[error("the roll-out generated a non-finite latent point for part {part} at frame {frame}")]
    NonFiniteRollout {
        /// The part.
        part: usize,
        /// The frame of the roll-out.
        frame: usize,
    },
    /// A coupling schedule that cannot be followed (see [`crate::Cgpdm::rollout_mean_switched`]):
    /// a switch at or beyond the last frame of the roll-out, switches not in strictly increasing
    /// frame order, or couplings for a different number of parts.
    #[error("coupling switch {index} (at frame {frame}): {reason}")]
    InvalidSwitch {
        /// Position of the switch in the schedule (from 0).
        index: usize,
        /// The frame it was to apply from.
        frame: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A driven part of a conditional roll-out ([`crate::Cgpdm::rollout_mean_driven`]) that the
    /// model does not have, or whose latent path does not fit.
    #[error("driven part {part}: {reason}")]
    InvalidDrive {
        /// The part index given.
        part: usize,
        /// What is wrong.
        reason: String,
    },
    /// Primitives that cannot be composed (see [`crate::compose`]): of different models
    /// without a joint recording, with settings that differ, or with columns a recording lacks.
    #[error("primitive `{primitive}`, {field}: {reason}")]
    InvalidComposition {
        /// The primitive's (part's) name.
        primitive: String,
        /// The field of the primitive at fault (`source`, `order`, `columns`, …).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A setting outside its allowed range or of the wrong shape (a dynamics weight, a prior,
    /// a coupling or per-pair kernel matrix that is not M×M, a threshold).
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Which setting (for example `priors.initial_variance`, `couplings`).
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A back-constraint that cannot be used (see [`crate::BackConstraint`]).
    #[error("back-constraint: {0}")]
    InvalidBackConstraint(String),
    /// A saved model whose shapes or values do not fit together (see [`crate::save`]).
    #[error("saved model: {0}")]
    BadSavedModel(String),
    /// A saved model of a format version this library does not read.
    #[error("saved model has format version {found}; this library reads versions 1 to {supported}")]
    UnknownFormatVersion {
        /// Version in the file.
        found: u32,
        /// Version this library reads.
        supported: u32,
    },
    /// Column names or means that do not fit the training matrix (see [`crate::columns`]).
    #[error("columns: {0}")]
    BadColumns(String),
    /// Every column of a part is constant (see [`crate::drop_constant_columns`]).
    #[error("part {part}: every column is constant (standard deviation below {min_std:e})")]
    ConstantPart {
        /// The part.
        part: usize,
        /// The threshold.
        min_std: f64,
    },
    /// A part name the model does not have.
    #[error("unknown part `{name}` (the model's parts: {})", parts.join(", "))]
    UnknownPart {
        /// The name asked for.
        name: String,
        /// The model's part names.
        parts: Vec<String>,
    },
    /// A roll-out whose parts or shapes are not those of the model it is put back with.
    #[error("roll-out does not fit the model: {0}")]
    RolloutMismatch(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A JSON error while saving or loading.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
}

impl CgpdmError {
    /// [`CgpdmError::InvalidSetting`] for setting `name`.
    pub(crate) fn setting(name: &'static str, reason: String) -> Self {
        Self::InvalidSetting { name, reason }
    }
}

impl CgpdmError {
    /// The error of a Gaussian term at `place`: kernel and factorisation failures keep their
    /// own variants ([`CgpdmError::Kernel`], [`CgpdmError::Gaussian`]), the rest is
    /// [`CgpdmError::Term`].
    pub(crate) fn term(place: impl Into<String>) -> impl FnOnce(gplvm::GplvmError) -> Self {
        let place = place.into();
        move |e| match e {
            gplvm::GplvmError::Kernel(source) => CgpdmError::Kernel { place, source },
            gplvm::GplvmError::Gaussian(source) => CgpdmError::Gaussian { place, source },
            source => CgpdmError::Term { place, source },
        }
    }
}
