//! # fmap — functional maps between shapes
//!
//! placeholder
#![doc = ""]

mod energy;
mod error;
mod map;
pub mod operators;
mod pipeline;
mod refine;

pub use energy::{
    FmapOptions, FmapProblem, LaplacianTerm, Orientation, ShapeData, SolveStats, lap_mask,
};
pub use error::{FmapError, Result};
pub use map::{
    FunctionalMap, P2pRule, fmap_from_point_map, nearest_neighbors, nearest_orthogonal, point_map,
};
pub use pipeline::*;
pub use refine::{CpdOptions, IcpOptions, ZoomOutOptions, cpd, icp, zoomout};
