//! Errors of the motion-data conversions.

/// Why a conversion between BVH and [`MotionData`](super::MotionData) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// The skeleton has no joints or the root lacks the three position channels.
    #[error("root joint `{0}` needs Xposition, Yposition and Zposition channels")]
    RootWithoutTranslation(String),
    /// A joint's channels cannot be represented (position channels below the root, or a number
    /// of rotation channels other than 0 or 3).
    #[error("joint `{joint}`: {message}")]
    UnsupportedChannels {
        /// Joint name.
        joint: String,
        /// What is unsupported.
        message: String,
    },
    /// A column name that names no joint component of the skeleton.
    #[error("column `{0}` matches no joint of the skeleton")]
    UnknownColumn(String),
    /// A column the conversion needs is missing.
    #[error("missing column `{0}`")]
    MissingColumn(String),
    /// Values do not fill `frames × columns`, or names and columns disagree.
    #[error("{values} values do not fill whole frames of {columns} columns")]
    Shape {
        /// Number of values.
        values: usize,
        /// Number of columns.
        columns: usize,
    },
    /// A NaN or infinite value, or a non-positive frame time.
    #[error("{0}")]
    NotFinite(String),
    /// A column index out of range.
    #[error("column index {index} out of range ({columns} columns)")]
    ColumnIndex {
        /// The index.
        index: usize,
        /// Number of columns.
        columns: usize,
    },
    /// Building the BVH failed.
    #[error(transparent)]
    Bvh(#[from] crate::bvh::BvhBuildError),
}
