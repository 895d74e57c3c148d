//! Streaming point-cloud readers for Lantern: LAS/LAZ (through the `las` crate), PLY ascii and
//! binary (our own streaming reader), E57 (through the `e57` crate) and XYZ/PTS text (our own).
//!
//! Why a crate of its own: the reconstruction (`crates/reconstruct`) and the Potree converter
//! (`crates/potree`) read the same files, so the readers live apart from both.
//!
//! Layout, one concept per file:
//! - [`point`]: the [`Point`] a reader yields and the [`Bounds3`] of a cloud.
//! - [`options`]: [`ReadOptions`]: units, up axis, chunk size, format override.
//! - [`source`]: the [`PointSource`] trait (chunks, rewind), [`open`] and the in-memory [`VecSource`].
//! - [`extents`]: the check that warns when the extents look wrong (millimetres, wrong up axis).
//! - [`ply`], [`xyz`], [`las_file`], [`e57_file`]: one reader per format.
//! - [`error`]: [`Error`], always naming the file and the problem.
//!
//! Points are streamed in chunks (default 65,536), so a 50-million-point cloud never sits in
//! memory at once. Coordinates are scaled to metres and rotated to z up as the options say;
//! points with a non-finite coordinate are skipped and counted.

pub mod e57_file;
pub mod error;
pub mod extents;
pub mod las_file;
pub mod options;
pub mod ply;
pub mod ply_header;
pub mod point;
pub mod source;
pub mod xyz;

pub use error::{Error, Result};
pub use extents::{ExtentWarning, check_extents};
pub use options::{Format, ReadOptions, UpAxis};
pub use point::{Bounds3, Point};
pub use source::{Cloud, Header, PointSource, VecSource, open, scan_bounds};
