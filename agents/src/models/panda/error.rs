//! Errors of building a Panda model at set-up. Nothing on the control path returns one.

use std::path::PathBuf;

/// Why a Panda model could not be built from a URDF.
#[derive(Debug, thiserror::Error)]
pub enum PandaModelError {
    /// The URDF file could not be read or parsed.
    #[error("cannot parse URDF {source_name}: {detail}")]
    Urdf {
        /// File path or `"<string>"`.
        source_name: String,
        /// The parser's message.
        detail: String,
    },
    /// The file could not be opened.
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        /// The path given.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The tree has no single root link.
    #[error("URDF has {count} root links (links that are no joint's child), expected exactly 1")]
    RootCount {
        /// Number of root links found.
        count: usize,
    },
    /// A joint names a link that does not exist.
    #[error("URDF joint {joint:?} names unknown {role} link {link:?}")]
    UnknownLink {
        /// Joint name.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// The revolute joints do not form one serial chain of seven.
    #[error("URDF chain shape: {detail}")]
    ChainShape {
        /// What is wrong, naming the joint or link.
        detail: String,
    },
    /// A joint type the model cannot lock or move (floating, planar, spherical).
    #[error("URDF joint {joint:?} has unsupported type {joint_type}")]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// The type as written.
        joint_type: String,
    },
    /// A number that would put NaN or a non-physical body into the dynamics.
    #[error("URDF {element} {name:?}: field {field} = {value} is not valid ({why})")]
    BadValue {
        /// `"link"` or `"joint"`.
        element: &'static str,
        /// Element name.
        name: String,
        /// Field, e.g. `inertial.mass`.
        field: &'static str,
        /// The value read.
        value: f64,
        /// The rule broken.
        why: &'static str,
    },
    /// The requested frame link is not in the URDF.
    #[error("URDF has no link named {link:?} (needed for the {frame} frame)")]
    MissingFrame {
        /// Link name searched.
        link: String,
        /// `"flange"` or `"end-effector"`.
        frame: &'static str,
    },
    /// The frame link is not on link 7 (it moves with an earlier joint or with the base).
    #[error(
        "link {link:?} for the {frame} frame is not rigidly attached to the last revolute joint"
    )]
    FrameNotOnLastLink {
        /// Link name.
        link: String,
        /// `"flange"` or `"end-effector"`.
        frame: &'static str,
    },
}
