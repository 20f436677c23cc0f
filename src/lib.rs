//! svazek: a generalized-ray tracer for polygonal scenes.
//!
//! See ARCHITECTURE.md for the modules and their dependency direction.

pub mod beamtrace;
pub mod camera;
pub mod chart;
pub mod cli;
pub mod compare;
pub mod conetrace;
pub mod error;
pub mod gather;
pub mod kdtree;
pub mod load;
pub mod output;
pub mod pointshadow;
pub mod raytrace;
pub mod roundlight;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod shadow;
pub mod sweep;
pub mod triangulate;

pub use beams::tol;
