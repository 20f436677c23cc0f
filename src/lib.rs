//! svazek: a generalized-ray tracer for polygonal scenes.
//!
//! See ARCHITECTURE.md for the modules and their dependency direction.

pub mod error;
pub mod kdtree;
pub mod scene;

pub use beams::tol;
