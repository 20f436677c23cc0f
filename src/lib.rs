//! svazek: a generalized-ray tracer for polygonal scenes.
//!
//! See ARCHITECTURE.md for the modules and their dependency direction.

/// A struct of `u64` counters (a render's statistics) with `add`, which sums another one
/// field by field. The fields are listed once, so none can be left out of the sum when one
/// is added. Defined before the modules, so every module below can use it.
macro_rules! counters {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident: u64,)* }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct $name {
            $($(#[$fm])* pub $f: u64,)*
        }

        impl $name {
            /// Adds `o` to `self`, field by field.
            pub fn add(&mut self, o: &$name) {
                $(self.$f += o.$f;)*
            }
        }
    };
}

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

/// Renders `ctx` with the method of its options (`ctx.opts.method`): the radiance, depth and
/// `shadow` layers and the ray counts (the beam and cone renderers' `fallback` and `regions`
/// layers and their statistics are left out; call [`beamtrace::render`] or
/// [`conetrace::render`] for those).
pub fn render(ctx: &shading::RenderContext, progress: &(dyn Fn(u64) + Sync)) -> raytrace::Rendered {
    match ctx.opts.method {
        shading::Method::Ray => raytrace::render(ctx, progress),
        shading::Method::Beam => beamtrace::render(ctx, progress).image,
        shading::Method::Cone => conetrace::render(ctx, progress).image,
    }
}

/// [`render`] on a rayon pool of `threads` workers (0: the global pool).
pub fn render_with_threads(
    ctx: &shading::RenderContext,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<raytrace::Rendered, String> {
    raytrace::in_pool(threads, || render(ctx, progress))
}
