//! Scene-independent geometry of generalized rays: pyramid beams and cones.
//!
//! Everything here is f64 (glam's `DVec` types) and knows nothing of scenes or of the
//! KD-tree. The renderers in the `svazek` crate call it; its correctness is what makes their
//! images exact.
//!
//! Conventions shared by every module are in [`types`]; every numerical tolerance of the whole
//! workspace lives in [`tol`].

pub mod area;
pub mod arrangement;
pub mod beam;
pub mod boundary;
pub mod clip;
pub mod cone;
pub mod cull;
pub mod irradiance;
pub mod occlusion;
pub mod partition;
pub mod poly;
pub mod tol;
pub mod types;

pub use types::{Aabb, Facet, Partition, PartitionError, Region};

/// Test-only helpers shared by the unit tests.
#[cfg(test)]
pub(crate) mod testutil {
    /// A fixed stream of uniforms in `[lo, hi)` (a 64-bit LCG), the same on every machine.
    pub fn uniforms(seed: u64, lo: f64, hi: f64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
        }
    }
}
