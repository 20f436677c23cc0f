//! Triangulation of a polygon given as a loop of 3D vertices.
//!
//! Correct for concave and slightly non-planar polygons: the loop is projected onto the
//! coordinate plane most nearly perpendicular to its Newell normal (dropping one coordinate,
//! so the 2D coordinates are the input doubles, unrounded), oriented so that the Newell normal
//! is counter-clockwise, and cut by ear clipping. Every orientation decision uses an exact
//! predicate ([`orient2d`]), so collinear runs, duplicate vertices and nearly-degenerate ears
//! are decided the same way every time. Triangles keep the polygon's winding (their right-hand
//! normals point to the same side as its Newell normal). A loop that is not simple
//! (self-crossing, winding round twice) is filled by the nonzero winding rule: split where its
//! edges cross ([`winding_partition`]), its triangles tile the points it winds around a
//! nonzero number of times.

use beams::Aabb;
use beams::poly::{binary_exponent, scale_pow2};
use glam::{DVec2, DVec3};

/// Vector area of a vertex loop by Newell's method: its direction is the loop's right-hand
/// normal, its length twice the (projected) area. Computed about the first vertex, so that
/// its rounding is at the loop's size, not at its distance from the origin (about the origin,
/// a loop at 1e8 of net area 1e-9 had a normal of the wrong sign; an independent review).
pub fn newell(pts: &[DVec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    let Some(&o) = pts.first() else {
        return n;
    };
    for i in 0..pts.len() {
        let a = pts[i] - o;
        let b = pts[(i + 1) % pts.len()] - o;
        // (a - b) x (a + b) summed = 2 * vector area.
        n += DVec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    n
}

/// How far the loop is from planar: the largest distance of a vertex from the plane through
/// the vertices' centroid normal to the Newell normal, divided by the loop's bounding-box
/// diagonal. `None` for a degenerate loop: a non-finite Newell normal, or one whose length (twice
/// the net area) is below `DEGENERATE_AREA_REL` of the squared diagonal. Scale-free: it is
/// computed on the loop scaled by a power of two ([`normalize_scale`]), so it is the same at
/// any scale the doubles can hold.
pub fn planarity_defect(pts: &[DVec3]) -> Option<f64> {
    let (pts, _) = normalize_scale(pts)?;
    let pts = &pts[..];
    let n = newell(pts);
    let nl = n.length();
    let diag = Aabb::from_points(pts).extent().length();
    // A net area at rounding level (`|n| / 2`, the loop's side in [1, 2)) has no plane: its
    // normal's direction is noise (a bow tie whose lobes cancel measured 0.26 "off its
    // plane").
    if pts.len() < 3
        || !nl.is_finite()
        || beams::poly::not_above(0.5 * nl, beams::tol::DEGENERATE_AREA_REL * diag * diag)
    {
        return None;
    }
    let n = n / nl;
    let c = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
    let worst = pts
        .iter()
        .map(|&p| (p - c).dot(n).abs())
        .fold(0.0, f64::max);
    let d = worst / diag;
    d.is_finite().then_some(d)
}

/// The loop scaled by the power of two `2^-k` that brings its largest bounding-box side into
/// [1, 2), and `k`. Scaling by a power of two is exact (unless a coordinate far below the
/// loop's size becomes subnormal), so orientation signs and the Newell normal's direction are
/// those of the input, while products of coordinate differences (areas, squared lengths) stay
/// far from the f64 range's ends for any loop the doubles can hold: without it, areas of
/// loops beyond about 1e+-75 (squared areas beyond 1e+-308) overflowed or vanished and the
/// loops were dropped as degenerate. `None` when a vertex is not finite or all coincide.
pub fn normalize_scale(pts: &[DVec3]) -> Option<(Vec<DVec3>, i32)> {
    if pts.is_empty() || pts.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let (lo, hi) = pts.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    // Halved so that the difference cannot overflow; the exponent is corrected below.
    let side = (0.5 * hi - 0.5 * lo).max_element();
    if side <= 0.0 || !side.is_finite() {
        return None;
    }
    let k = binary_exponent(side) + 1;
    Some((pts.iter().map(|&p| scale_pow2(p, -k)).collect(), k))
}

/// The result of [`triangulate`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Triangulation {
    /// Triangles as indices into the input loop followed by [`Triangulation::steiner`]
    /// (index `pts.len() + s` is `steiner[s]`), wound like the polygon.
    pub tris: Vec<[usize; 3]>,
    /// Whether the loop is a simple (or weakly simple) polygon. `false` means it is not
    /// (self-crossing, winding around twice, or folded by non-planarity); then
    /// [`Triangulation::partition`] says whether its region could be partitioned.
    pub simple: bool,
    /// Whether the triangles tile the polygon's region without overlap: always for a simple
    /// loop; for one that is not, the region is the set of points of nonzero winding number
    /// (the nonzero fill rule), split at the loop's self-crossings ([`winding_partition`]).
    /// `false` only when that partition was not made (beyond [`WINDING_MAX_VERTICES`],
    /// [`WINDING_MAX_CROSSINGS`] or [`WINDING_MAX_TOUCHES`], or spade refused its rounded
    /// arrangement at both snapping distances: none in the tests' random and lattice loops):
    /// the triangles are then ear clipping's, which cover the loop but may overlap and stray
    /// outside it.
    pub partition: bool,
    /// The new vertices of a non-simple loop's partition: the points where its edges cross
    /// (in 3D, on the plane through the loop's centroid normal to the plane of three of its
    /// vertices far apart: `partition_projection`).
    pub steiner: Vec<DVec3>,
}

impl Triangulation {
    /// The position of triangle corner `i` ([`Triangulation::tris`]) of the loop `pts`.
    pub fn corner(&self, pts: &[DVec3], i: usize) -> DVec3 {
        if i < pts.len() {
            pts[i]
        } else {
            self.steiner[i - pts.len()]
        }
    }
}

/// Triangulates the vertex loop `pts`. Returns `None` when the loop is degenerate: fewer than
/// three distinct vertices after dropping duplicates and collinear vertices, or a zero or
/// non-finite Newell normal. Scale-free: the loop is first scaled by a power of two
/// ([`normalize_scale`]), which changes no orientation sign. A loop that is not simple is
/// filled by the nonzero winding rule ([`winding_partition`]).
pub fn triangulate(pts: &[DVec3]) -> Option<Triangulation> {
    let (q, proj) = projected_with(pts)?;
    let t = ear_clip(&q)?;
    if t.simple {
        return Some(t);
    }
    // A loop that is not simple and has no net area to speak of has no plane to fill it in
    // (and no front side): degenerate, like a symmetric bow tie.
    if !proj.net_area {
        return None;
    }
    let Some((q, lift)) = partition_projection(pts, &proj) else {
        return Some(t);
    };
    match winding_partition(&q) {
        Some((tris, extra)) => Some(Triangulation {
            tris,
            simple: false,
            partition: true,
            steiner: extra.iter().map(|&p| lift.lift(p)).collect(),
        }),
        None => Some(t),
    }
}

/// The projection and lift for the partition of a loop that is not simple
/// ([`winding_partition`]). Along its Newell normal `proj.n` (the projection of
/// [`triangulate`]) while that is well above its rounding: at least
/// `1 / tol::PARTITION_NEWELL_ROUNDING_REL` times [`newell_rounding`]. Below (lobes of
/// opposite orientation nearly cancel, leaving a net area at rounding level: Steiner points
/// lifted onto the Newell plane were 1.6e-3 of the size off a tilted loop of net area 1e-12),
/// along the normal of its plane through three of its vertices far apart ([`plane_normal`]),
/// turned to the Newell normal's side. Only then: for a thin strip bent by more than its
/// width, those three vertices span the bend, and their plane lies across the strip (a bent
/// self-crossing ribbon, 1e-6 wide, projected along it, was left to ear clipping, a quarter
/// of its samples wrong).
fn partition_projection(pts: &[DVec3], proj: &Lift) -> Option<(Vec<DVec2>, Lift)> {
    let (pts, _) = normalize_scale(pts)?;
    let trusted =
        proj.n.length() * beams::tol::PARTITION_NEWELL_ROUNDING_REL > newell_rounding(&pts);
    let m = if trusted {
        proj.n
    } else {
        let m = plane_normal(&pts, proj.centroid);
        if m.dot(proj.n) < 0.0 { -m } else { m }
    };
    if !m.is_finite() || m == DVec3::ZERO {
        return None;
    }
    Some((
        project(&pts, m),
        Lift {
            n: m,
            centroid: proj.centroid,
            exp: proj.exp,
            net_area: proj.net_area,
        },
    ))
}

/// A bound, of the order of its rounding error, on [`newell`]'s result for `pts`: 4 ulps of
/// 1 times the sum over its edges of `(|a - o| + |b - o|)^2` (`o` its first vertex), the
/// size of the terms it adds.
fn newell_rounding(pts: &[DVec3]) -> f64 {
    let Some(&o) = pts.first() else {
        return 0.0;
    };
    let s: f64 = (0..pts.len())
        .map(|i| {
            let (a, b) = (pts[i] - o, pts[(i + 1) % pts.len()] - o);
            (a.length() + b.length()).powi(2)
        })
        .sum();
    4.0 * f64::EPSILON * s
}

/// The normal of the plane through three vertices of `pts` far apart: `a` the farthest from
/// their `centroid`, `b` the farthest from `a`, `c` the farthest from the line `ab`; its
/// length is twice the triangle's area (zero for collinear vertices).
fn plane_normal(pts: &[DVec3], centroid: DVec3) -> DVec3 {
    let farthest = |f: &dyn Fn(DVec3) -> f64| {
        pts.iter()
            .copied()
            .max_by(|&x, &y| f(x).total_cmp(&f(y)))
            .unwrap_or(DVec3::ZERO)
    };
    let a = farthest(&|p| (p - centroid).length_squared());
    let b = farthest(&|p| (p - a).length_squared());
    let c = farthest(&|p| (p - a).cross(b - a).length_squared());
    (b - a).cross(c - a)
}

/// [`triangulate`] by ear clipping alone, the reflex vertices found by walking the ring and
/// a whole lap per search for a proper ear (the code before [`DELAUNAY_MIN_VERTICES`],
/// [`EAR_GRID_MIN_VERTICES`] and [`EAR_RELAXED_LAP`]), for benches/triangulate.rs.
#[doc(hidden)]
pub fn triangulate_walking(pts: &[DVec3]) -> Option<Triangulation> {
    ear_clip_with(&projected(pts)?, false, usize::MAX)
}

/// The loop scaled ([`normalize_scale`]) and projected ([`project`]) for triangulation;
/// `None` when it is degenerate (fewer than 3 vertices, a zero or non-finite Newell normal).
fn projected(pts: &[DVec3]) -> Option<Vec<DVec2>> {
    projected_with(pts).map(|(q, _)| q)
}

/// [`projected`], and the projection's inverse onto the loop's plane.
fn projected_with(pts: &[DVec3]) -> Option<(Vec<DVec2>, Lift)> {
    if pts.len() < 3 {
        return None;
    }
    let (pts, k) = normalize_scale(pts)?;
    let n = newell(&pts);
    if !n.is_finite() || n == DVec3::ZERO {
        return None;
    }
    let centroid = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
    let diag2 = Aabb::from_points(&pts).extent().length_squared();
    Some((
        project(&pts, n),
        Lift {
            n,
            centroid,
            exp: k,
            net_area: !beams::poly::not_above(
                0.5 * n.length(),
                beams::tol::DEGENERATE_AREA_REL * diag2,
            ),
        },
    ))
}

/// From the 2D coordinates of [`project`] back to 3D: onto the plane through the scaled
/// loop's `centroid` normal to `n` (its Newell normal, or for a partition the normal of
/// `partition_projection`), then scaled back by `2^exp`.
struct Lift {
    n: DVec3,
    centroid: DVec3,
    exp: i32,
    /// Whether the loop's net (Newell) area is above `DEGENERATE_AREA_REL` of its squared
    /// diagonal, as [`planarity_defect`] asks: below, its normal's direction is rounding
    /// noise (a figure eight of equal lobes in a tilted plane), and so is the projection.
    net_area: bool,
}

impl Lift {
    fn lift(&self, p: DVec2) -> DVec3 {
        let (n, c) = (self.n, self.centroid);
        let k = dominant_axis(n);
        let (u, v) = ((k + 1) % 3, (k + 2) % 3);
        let (pu, pv) = if n[k] < 0.0 { (p.y, p.x) } else { (p.x, p.y) };
        let mut x = DVec3::ZERO;
        x[u] = pu;
        x[v] = pv;
        // n . (x - c) = 0; |n_k| is the largest component, so the division is well posed.
        x[k] = c[k] - (n[u] * (pu - c[u]) + n[v] * (pv - c[v])) / n[k];
        scale_pow2(x, self.exp)
    }
}

/// The axis of `n`'s largest component (the first of equal ones): the coordinate
/// [`project`] drops.
fn dominant_axis(n: DVec3) -> usize {
    let a = n.abs();
    if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    }
}

/// Projects onto the coordinate plane that drops the Newell normal's largest component, so that
/// the loop is counter-clockwise in 2D when seen from the normal's side.
pub fn project(pts: &[DVec3], n: DVec3) -> Vec<DVec2> {
    let k = dominant_axis(n);
    // (u, v, k) is a cyclic permutation of (x, y, z): u x v = +e_k.
    let (u, v) = ((k + 1) % 3, (k + 2) % 3);
    let flip = n[k] < 0.0;
    pts.iter()
        .map(|p| {
            if flip {
                DVec2::new(p[v], p[u])
            } else {
                DVec2::new(p[u], p[v])
            }
        })
        .collect()
}

/// Splits the vertex loop `pts` into convex pieces (loops of positions, wound like it): its
/// triangulation ([`triangulate`]: for a loop that is not simple, the partition of its
/// region of nonzero winding number, whose corners include the points where its edges
/// cross), then, triangle by triangle and edge by edge, two neighbouring pieces merged across
/// their shared edge whenever both ends of the edge stay strictly convex in the merged loop
/// ([`orient2d`] in the triangulation's projection, exact). This is Hertel and Mehlhorn's
/// greedy pass: for a simple loop at most four times the fewest convex pieces; the pieces
/// tile the polygon's region without overlap. `None` when the loop is degenerate or not
/// simple and not partitioned ([`Triangulation::partition`]: its triangles may overlap).
pub fn convex_pieces(pts: &[DVec3]) -> Option<Vec<Vec<DVec3>>> {
    use std::collections::HashMap;
    let (mut q, proj) = projected_with(pts)?;
    let mut t = ear_clip(&q)?;
    if !t.simple && !proj.net_area {
        return None;
    }
    if !t.simple {
        let (pq, lift) = partition_projection(pts, &proj)?;
        let (tris, extra) = winding_partition(&pq)?;
        t.steiner = extra.iter().map(|&p| lift.lift(p)).collect();
        t.tris = tris;
        q = pq;
        q.extend(extra);
    }
    let mut pieces: Vec<Option<Vec<usize>>> = t.tris.iter().map(|t| Some(t.to_vec())).collect();
    // Directed edge -> the piece whose loop runs along it.
    let mut owner: HashMap<(usize, usize), usize> = HashMap::new();
    for (k, tri) in t.tris.iter().enumerate() {
        for e in 0..3 {
            owner.insert((tri[e], tri[(e + 1) % 3]), k);
        }
    }
    for tri in &t.tris {
        for e in 0..3 {
            let (a, b) = (tri[e], tri[(e + 1) % 3]);
            let (Some(&pa), Some(&pb)) = (owner.get(&(a, b)), owner.get(&(b, a))) else {
                continue;
            };
            if pa == pb {
                continue;
            }
            // P runs a -> b, Q runs b -> a. Merged: P from b round to a, then Q strictly
            // between a and b.
            let (p, qq) = (pieces[pa].as_ref()?, pieces[pb].as_ref()?);
            let ip = p.iter().position(|&v| v == b)?;
            let iq = qq.iter().position(|&v| v == a)?;
            let mut merged: Vec<usize> = (0..p.len()).map(|k| p[(ip + k) % p.len()]).collect();
            merged.extend((1..qq.len() - 1).map(|k| qq[(iq + k) % qq.len()]));
            let m = merged.len();
            let (ia, ib) = (p.len() - 1, 0);
            let convex_at = |i: usize| {
                let (u, v, w) = (merged[(i + m - 1) % m], merged[i], merged[(i + 1) % m]);
                orient2d(q[u], q[v], q[w]) > 0.0
            };
            if !(convex_at(ia) && convex_at(ib)) {
                continue;
            }
            for k in 0..qq.len() {
                owner.insert((qq[k], qq[(k + 1) % qq.len()]), pa);
            }
            owner.remove(&(a, b));
            owner.remove(&(b, a));
            pieces[pa] = Some(merged);
            pieces[pb] = None;
        }
    }
    Some(
        pieces
            .into_iter()
            .flatten()
            .map(|piece| piece.iter().map(|&i| t.corner(pts, i)).collect())
            .collect(),
    )
}

/// Loops with at least this many vertices find the reflex vertices that could block an ear
/// in a grid ([`ReflexGrid`]) instead of walking the whole ring for every candidate ear: the
/// same answers (the same triangles), but about O(n) rather than O(n^2) for loops of many
/// vertices (a disk or a star of 32 000 vertices as one face took 5 and 13 s to load). Below
/// it the walk is cheaper than building the grid.
const EAR_GRID_MIN_VERTICES: usize = 64;

/// Simple loops of at least this many vertices are triangulated by a constrained Delaunay
/// triangulation ([`delaunay`]) rather than by ear clipping, whose triangles for a large
/// convex or star-shaped face are slivers fanning out from a few vertices: a 4000-vertex
/// disk as one face crossed every pixel with dozens of slivers, so the beam renderer fell
/// back on point rays in half the image, and the slivers' boxes make a poor KD-tree. Below
/// it, and for loops the triangulation refuses (not simple), ear clipping as before.
pub const DELAUNAY_MIN_VERTICES: usize = 64;

/// In a loop that has needed a relaxed clip (not simple), how many candidates a search for a
/// proper ear tries before it relaxes again. A whole lap, as for simple loops, made every
/// relaxed clip pay a lap of ear tests: one face of 20 000 random points took 103 s to load.
const EAR_RELAXED_LAP: usize = 32;

/// Ear clipping of a 2D loop that is counter-clockwise overall (positive signed area).
/// Returns `None` when nothing with positive area is left.
fn ear_clip(q: &[DVec2]) -> Option<Triangulation> {
    if q.len() >= DELAUNAY_MIN_VERTICES
        && let Some(t) = delaunay(q)
    {
        return Some(t);
    }
    ear_clip_with(q, q.len() >= EAR_GRID_MIN_VERTICES, EAR_RELAXED_LAP)
}

/// The constrained Delaunay triangulation (spade) of a simple or weakly simple
/// counter-clockwise loop: every vertex inserted, every edge a constraint, and the triangles
/// inside the loop found by parity (crossing an edge the loop runs along once goes in or out;
/// one it runs along twice, both ways, as the bridge of a keyhole or a slit, does not),
/// starting outside at the hull. `None` (the caller then clips ears) when the loop is not
/// simple as the triangulation sees it: an edge crosses another, the loop runs along an edge
/// twice the same way or more than twice, the parities disagree, an edge run along once does
/// not have the inside on its left and the outside on its right, or a triangle is not
/// counter-clockwise by [`orient2d`]. Those checks make the parity the winding number:
/// crossing a once-run edge from right to left adds one to both, a twice-run one nothing.
fn delaunay(q: &[DVec2]) -> Option<Triangulation> {
    use spade::handles::FixedDirectedEdgeHandle;
    use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation as _};
    use std::collections::HashMap;
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    let mut handles = Vec::with_capacity(q.len());
    let mut index_of: Vec<usize> = Vec::with_capacity(q.len());
    for (i, p) in q.iter().enumerate() {
        let h = cdt.insert(Point2::new(p.x, p.y)).ok()?;
        if h.index() == index_of.len() {
            index_of.push(i);
        }
        handles.push(h);
    }
    if index_of.len() < 3 || cdt.num_vertices() != index_of.len() {
        return None;
    }
    // The triangulation's edges along the loop, each directed the way the loop runs along
    // it, by undirected edge.
    let mut runs: HashMap<usize, Vec<FixedDirectedEdgeHandle>> = HashMap::new();
    for i in 0..handles.len() {
        let (a, b) = (handles[i], handles[(i + 1) % handles.len()]);
        if a == b {
            continue;
        }
        let edges = cdt.try_add_constraint(a, b);
        if edges.is_empty() {
            return None;
        }
        let d = q[index_of[b.index()]] - q[index_of[a.index()]];
        for e in edges {
            let de = cdt.directed_edge(e);
            let [f, t] = [de.from(), de.to()].map(|v| q[index_of[v.fix().index()]]);
            let e = if (t - f).dot(d) > 0.0 {
                e
            } else {
                de.rev().fix()
            };
            runs.entry(e.as_undirected().index()).or_default().push(e);
        }
    }
    for r in runs.values() {
        match r.as_slice() {
            [_] => {}
            [e1, e2] if cdt.directed_edge(*e1).rev().fix() == *e2 => {}
            _ => return None,
        }
    }
    let flips = |e: FixedDirectedEdgeHandle| {
        runs.get(&e.as_undirected().index())
            .is_some_and(|r| r.len() == 1)
    };
    // Parity of every face: 0 outside, 1 inside, 2 not reached yet.
    let mut state = vec![2u8; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for f in cdt.inner_faces() {
        for e in f.adjacent_edges() {
            if e.rev().face().is_outer() {
                let inside = u8::from(flips(e.fix()));
                let s = &mut state[f.fix().index()];
                if *s == 2 {
                    *s = inside;
                    stack.push(f.fix());
                } else if *s != inside {
                    return None;
                }
            }
        }
    }
    while let Some(fh) = stack.pop() {
        let f = cdt.face(fh);
        let s = state[fh.index()];
        for e in f.adjacent_edges() {
            let Some(g) = e.rev().face().as_inner() else {
                continue;
            };
            let want = s ^ u8::from(flips(e.fix()));
            let t = &mut state[g.fix().index()];
            if *t == 2 {
                *t = want;
                stack.push(g.fix());
            } else if *t != want {
                return None;
            }
        }
    }
    // The inside on the left of every once-run edge, the outside on its right.
    let side = |e: FixedDirectedEdgeHandle| {
        cdt.directed_edge(e)
            .face()
            .as_inner()
            .map_or(0, |f| state[f.fix().index()])
    };
    for r in runs.values() {
        if let [e] = r.as_slice()
            && (side(*e) != 1 || side(cdt.directed_edge(*e).rev().fix()) != 0)
        {
            return None;
        }
    }
    let mut tris = Vec::with_capacity(index_of.len());
    for f in cdt.inner_faces() {
        match state[f.fix().index()] {
            1 => {
                let [a, b, c] = f.vertices().map(|v| index_of[v.fix().index()]);
                if orient2d(q[a], q[b], q[c]) <= 0.0 {
                    return None;
                }
                tris.push([a, b, c]);
            }
            0 => {}
            _ => return None,
        }
    }
    (!tris.is_empty()).then_some(Triangulation {
        tris,
        simple: true,
        partition: true,
        steiner: Vec::new(),
    })
}

/// Loops that are not simple and have more vertices than this are not partitioned
/// ([`winding_partition`]; they keep ear clipping's triangles): their crossings are counted
/// by testing every pair of edges.
pub const WINDING_MAX_VERTICES: usize = 4096;

/// Loops whose edges cross (properly, at a point inside both) more often than this are not
/// partitioned: every crossing is a new vertex, and every region of the partition costs a
/// winding number over the whole loop. (A loop of 2000 random points crosses itself about
/// 10^5 times; of 180 random points in a square, about 4000.)
pub const WINDING_MAX_CROSSINGS: usize = 4096;

/// Loops with more pairs of edges that touch (a vertex on the other edge, overlaps along a
/// line) than this are not partitioned: each such pair cuts an edge. A face traced twice round
/// has about three per edge.
pub const WINDING_MAX_TOUCHES: usize = 4 * WINDING_MAX_VERTICES;

/// The region of nonzero winding number of the loop `q` (counter-clockwise overall: the
/// projection of [`partition_projection`]) as triangles, computed about the centre of its
/// box (so that crossings round at its size, not at its distance from the origin). The loop
/// is snapped first ([`snapped`]: vertices within `tol::WINDING_CROSSING_MERGE_REL` of its
/// coordinates' magnitude made one), then its arrangement made ([`arrangement`]): every pair
/// of edges that meet, split where they cross (a new vertex, a `Steiner point`, at the
/// rounded crossing; returned in order: index `q.len() + s` is the `s`-th) or where a vertex
/// lies on (within the snapping distance of) the other edge. Then the constrained Delaunay
/// triangulation (spade) of all those vertices with every piece of every edge a constraint;
/// its faces grouped into regions joined across edges that are not constraints; each
/// region's winding number taken exactly at the centroid of its largest triangle, and the
/// regions of winding number zero dropped. Every triangle is counter-clockwise, so the
/// polygon's front stays its Newell normal's side also where the loop runs
/// clockwise (a bow tie's smaller lobe). A region whose largest triangle is too thin for its
/// centroid to lie inside it (by rounding) is dropped.
///
/// When the rounded crossings make two pieces of edges cross after all (spade refuses the
/// constraint), when nothing is left, or beyond [`WINDING_MAX_CROSSINGS`] or
/// [`WINDING_MAX_TOUCHES`] (near-copies of one point crossing each other: the coarser
/// snapping merges them), it is tried once more ([`partition_snapped`]) snapped at
/// `tol::WINDING_SNAP_RETRY_REL` of the loop's extent, at least
/// `tol::WINDING_SNAP_RETRY_FLOOR` times the first distance, unless that is more than
/// `tol::WINDING_SNAP_RETRY_MAX_REL` of the extent (a loop less than about 2^26 ulps of its
/// coordinates in size). Triangles that are not counter-clockwise in the loop's own
/// coordinates (slivers thinner than the snapping distance) are dropped at the end. `None`
/// (the caller keeps ear clipping's triangles) beyond [`WINDING_MAX_VERTICES`], or when the
/// retry is refused too or not made.
fn winding_partition(q: &[DVec2]) -> Option<(Vec<[usize; 3]>, Vec<DVec2>)> {
    if !(3..=WINDING_MAX_VERTICES).contains(&q.len()) {
        return None;
    }
    let magnitude = q.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element()));
    let (lo, hi) = q
        .iter()
        .fold((q[0], q[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let extent = (hi - lo).max_element();
    let fine = beams::tol::WINDING_CROSSING_MERGE_REL * magnitude;
    let coarse = (beams::tol::WINDING_SNAP_RETRY_REL * extent)
        .max(beams::tol::WINDING_SNAP_RETRY_FLOOR * fine);
    // A retry that would move the region by a visible part of the loop is not made.
    let retry = coarse <= beams::tol::WINDING_SNAP_RETRY_MAX_REL * extent;
    // About its box's centre, so that crossing points round at the loop's own size, not at
    // its distance from the origin (a face at 1e8: ulps of 1e-8 against 1e-16).
    let c = 0.5 * (lo + hi);
    let (q0, n) = (q, q.len());
    let q: Vec<DVec2> = q0.iter().map(|&p| p - c).collect();
    let (mut tris, steiner) = partition_snapped(&q, fine)
        .or_else(|| retry.then(|| partition_snapped(&q, coarse)).flatten())?;
    let steiner: Vec<DVec2> = steiner.into_iter().map(|p| p + c).collect();
    // Slivers thinner than the snapping distance (or than the rounding of the translation)
    // may have come out clockwise or flat in the loop's own coordinates: dropped.
    tris.retain(|t| {
        let [x, y, z] = t.map(|i| if i < n { q0[i] } else { steiner[i - n] });
        orient2d(x, y, z) > 0.0
    });
    (!tris.is_empty()).then_some((tris, steiner))
}

/// [`winding_partition`] with the loop snapped at distance `eps` ([`snapped`]). `None`
/// beyond the budgets, when spade refuses a constraint, a face comes out clockwise, or
/// nothing is left.
fn partition_snapped(q0: &[DVec2], eps: f64) -> Option<(Vec<[usize; 3]>, Vec<DVec2>)> {
    use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation as _};
    let n = q0.len();
    let q = snapped(q0, eps);
    let q = &q[..];
    let (cuts, crossings) = arrangement(q, eps)?;
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    // Per input vertex (the loop's, then the crossings): its spade vertex. Per spade vertex:
    // its output index (a loop index, or `n +` an index into `steiner`).
    let mut handle = Vec::with_capacity(n + crossings.len());
    let mut out_index: Vec<usize> = Vec::with_capacity(n + crossings.len());
    let mut steiner = Vec::new();
    for (i, p) in q.iter().chain(&crossings).enumerate() {
        let h = cdt.insert(Point2::new(p.x, p.y)).ok()?;
        if h.index() == out_index.len() {
            if i < n {
                out_index.push(i);
            } else {
                out_index.push(n + steiner.len());
                steiner.push(*p);
            }
        }
        handle.push(h);
    }
    if out_index.len() < 3 || cdt.num_vertices() != out_index.len() {
        return None;
    }
    for (i, edge_cuts) in cuts.iter().enumerate() {
        let mut from = handle[i];
        for &(_, v) in edge_cuts.iter().chain(&[(1.0, (i + 1) % n)]) {
            let to = handle[v];
            if to != from {
                if cdt.try_add_constraint(from, to).is_empty() {
                    return None;
                }
                from = to;
            }
        }
    }
    let at = |p: Point2<f64>| DVec2::new(p.x, p.y);
    // Regions: union-find over the inner faces, joined across edges that are not constraints.
    let mut parent: Vec<usize> = (0..cdt.num_all_faces()).collect();
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for f in cdt.inner_faces() {
        for e in f.adjacent_edges() {
            if e.is_constraint_edge() {
                continue;
            }
            if let Some(g) = e.rev().face().as_inner() {
                let (a, b) = (
                    root(&mut parent, f.fix().index()),
                    root(&mut parent, g.fix().index()),
                );
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    // Per region (by its root): the largest triangle's doubled area and its centroid.
    let mut largest: Vec<(f64, Option<DVec2>)> = vec![(-1.0, None); parent.len()];
    for f in cdt.inner_faces() {
        let [a, b, c] = f.positions().map(at);
        if orient2d(a, b, c) <= 0.0 {
            return None;
        }
        let r = root(&mut parent, f.fix().index());
        let area = (b - a).perp_dot(c - a);
        if area > largest[r].0 {
            let m = (a + b + c) / 3.0;
            let inside =
                orient2d(a, b, m) > 0.0 && orient2d(b, c, m) > 0.0 && orient2d(c, a, m) > 0.0;
            largest[r] = (area, inside.then_some(m));
        }
    }
    let mut winding: Vec<Option<i64>> = vec![None; parent.len()];
    let mut tris = Vec::new();
    let corner = |v: spade::handles::FixedVertexHandle| out_index[v.index()];
    for f in cdt.inner_faces() {
        let r = root(&mut parent, f.fix().index());
        let w = *winding[r].get_or_insert_with(|| largest[r].1.map_or(0, |m| winding_number(q, m)));
        if w != 0 {
            tris.push(f.vertices().map(|v| corner(v.fix())));
        }
    }
    (!tris.is_empty()).then_some((tris, steiner))
}

/// The winding number of the loop `q` about the point `p` (not on the loop), with the exact
/// orientation test: signed crossings of the horizontal ray from `p` to the right.
fn winding_number(q: &[DVec2], p: DVec2) -> i64 {
    let mut w = 0;
    for i in 0..q.len() {
        let (a, b) = (q[i], q[(i + 1) % q.len()]);
        if (a.y <= p.y) != (b.y <= p.y) {
            let o = orient2d(a, b, p);
            if b.y > p.y && o > 0.0 {
                w += 1;
            } else if b.y <= p.y && o < 0.0 {
                w -= 1;
            }
        }
    }
    w
}

/// The points where one edge is cut: (parameter along it, vertex index), sorted.
type Cuts = Vec<(f64, usize)>;

/// The loop `q` snapped at distance `eps` for its arrangement (first
/// [`tol::WINDING_CROSSING_MERGE_REL`] times its largest coordinate magnitude, then
/// [`tol::WINDING_SNAP_RETRY_REL`] times its extent): coordinates within `eps` of zero
/// become zero (spade refuses
/// magnitudes below about 2^-142), and vertices within `eps` of each other (in both
/// coordinates) take the position of one of them ([`clusters`]: none moves by more than
/// `eps`), so that a vertex that should repeat another, written rounded (thirds, tenths), is
/// the same vertex.
///
/// [`tol::WINDING_CROSSING_MERGE_REL`]: beams::tol::WINDING_CROSSING_MERGE_REL
/// [`tol::WINDING_SNAP_RETRY_REL`]: beams::tol::WINDING_SNAP_RETRY_REL
fn snapped(q: &[DVec2], eps: f64) -> Vec<DVec2> {
    let flush = |x: f64| if x.abs() <= eps { 0.0 } else { x };
    let mut out: Vec<DVec2> = q
        .iter()
        .map(|p| DVec2::new(flush(p.x), flush(p.y)))
        .collect();
    let rep = clusters(&out, eps);
    for i in 0..out.len() {
        out[i] = out[rep[i]];
    }
    out
}

/// For every point, its representative: a point within `eps` of it in both coordinates (or
/// itself, then its own representative). Greedy, by a sweep in x: each point in turn joins the
/// nearest-in-x representative within `eps`, else becomes one; so no point moves by more than
/// `eps` (a chain of points each within `eps` of the next is not collapsed into one), and
/// representatives are more than `eps` apart in one coordinate.
fn clusters(p: &[DVec2], eps: f64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].x.total_cmp(&p[b].x));
    let mut rep: Vec<usize> = (0..p.len()).collect();
    // Representatives so far, in increasing x.
    let mut reps: Vec<usize> = Vec::new();
    for &a in &order {
        let found = reps
            .iter()
            .rev()
            .take_while(|&&r| p[a].x - p[r].x <= eps)
            .find(|&&r| (p[a].y - p[r].y).abs() <= eps);
        match found {
            Some(&r) => rep[a] = r,
            None => reps.push(a),
        }
    }
    rep
}

/// The arrangement of the (snapped, [`snapped`]) loop `q`'s edges: per edge, the points where
/// it is cut, sorted along it, as (parameter from 0 at its start to 1 at its end, vertex
/// index: a loop index, or `q.len() +` an index into the crossings), and the crossings (new
/// vertices). Every pair of edges with boxes within `eps` of each other is tested:
///
/// - a vertex of one edge strictly inside the other (not at its ends) and within `eps` of it
///   (exactly on it included) cuts the other edge
///   there: touching, overlapping along a line, and hair-thin spikes of two neighbouring
///   edges (which are never tested otherwise);
/// - else, two edges that are not neighbours and cross properly (exact [`orient2d`] signs)
///   make a crossing at the rounded crossing point, cutting both; a crossing within `eps` of
///   a loop vertex that cuts one of its two edges becomes that vertex, and crossings within
///   `eps` of each other become one.
///
/// `None` beyond [`WINDING_MAX_CROSSINGS`] crossings or [`WINDING_MAX_TOUCHES`] touching
/// pairs.
fn arrangement(q: &[DVec2], eps: f64) -> Option<(Vec<Cuts>, Vec<DVec2>)> {
    let n = q.len();
    let seg = |i: usize| (q[i], q[(i + 1) % n]);
    let boxes: Vec<(DVec2, DVec2)> = (0..n)
        .map(|i| {
            let (a, b) = seg(i);
            (a.min(b) - DVec2::splat(eps), a.max(b) + DVec2::splat(eps))
        })
        .collect();
    let sign = |x: f64| (x > 0.0) as i32 - (x < 0.0) as i32;
    let along = |i: usize, p: DVec2| {
        let (a, b) = seg(i);
        let e = b - a;
        ((p - a).dot(e) / e.dot(e)).clamp(0.0, 1.0)
    };
    // Point `p` strictly between the ends of edge `k` and within `eps` of it: its parameter.
    let near = |p: DVec2, k: usize| -> Option<f64> {
        let (a, b) = seg(k);
        let e = b - a;
        let l2 = e.dot(e);
        if p == a || p == b || l2 == 0.0 {
            return None;
        }
        let s = (p - a).dot(e) / l2;
        // The distance from the edge's line by the rounded cross product (its error is far
        // below `eps`); `orient2d` gives only the sign.
        let o = e.perp_dot(p - a);
        (s > 0.0 && s < 1.0 && o.abs() <= eps * l2.sqrt()).then_some(s)
    };
    let mut cuts: Vec<Cuts> = vec![Vec::new(); n];
    // Crossing points and the two edges each lies on.
    let mut crossings: Vec<(DVec2, usize, usize)> = Vec::new();
    let mut touches = 0;
    for i in 0..n {
        let (lo, hi) = boxes[i];
        let (a, b) = seg(i);
        for (j, &(l2, h2)) in boxes.iter().enumerate().skip(i + 1) {
            if l2.x > hi.x || l2.y > hi.y || lo.x > h2.x || lo.y > h2.y {
                continue;
            }
            let (c, d) = seg(j);
            let mut touched = false;
            for (p, v, k) in [
                (c, j, i),
                (d, (j + 1) % n, i),
                (a, i, j),
                (b, (i + 1) % n, j),
            ] {
                if let Some(s) = near(p, k) {
                    cuts[k].push((s, v));
                    touched = true;
                }
            }
            if touched {
                touches += 1;
                if touches > WINDING_MAX_TOUCHES {
                    return None;
                }
                continue;
            }
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (o1, o2) = (sign(orient2d(a, b, c)), sign(orient2d(a, b, d)));
            let (o3, o4) = (sign(orient2d(c, d, a)), sign(orient2d(c, d, b)));
            if o1 * o2 < 0 && o3 * o4 < 0 {
                if crossings.len() >= WINDING_MAX_CROSSINGS {
                    return None;
                }
                let (e, f) = (b - a, d - c);
                let s = (c - a).perp_dot(f) / e.perp_dot(f);
                crossings.push((a + s.clamp(0.0, 1.0) * e, i, j));
            }
        }
    }
    // Where each crossing ends up: a loop vertex cutting one of its edges within `eps`, or
    // the representative of the crossings within `eps` of it ([`clusters`]).
    let mut target = vec![usize::MAX; crossings.len()];
    for (c, &(x, i, j)) in crossings.iter().enumerate() {
        for &(_, v) in cuts[i].iter().chain(&cuts[j]) {
            if v < n && (q[v] - x).abs().max_element() <= eps {
                target[c] = v;
                break;
            }
        }
    }
    let free: Vec<usize> = (0..crossings.len())
        .filter(|&c| target[c] == usize::MAX)
        .collect();
    let rep = clusters(
        &free.iter().map(|&c| crossings[c].0).collect::<Vec<_>>(),
        eps,
    );
    let mut kept = Vec::new();
    for (k, &c) in free.iter().enumerate() {
        if rep[k] == k {
            target[c] = n + kept.len();
            kept.push(crossings[c].0);
        }
    }
    for (k, &c) in free.iter().enumerate() {
        if rep[k] != k {
            target[c] = target[free[rep[k]]];
        }
    }
    for (c, &(_, i, j)) in crossings.iter().enumerate() {
        let v = target[c];
        let x = if v < n { q[v] } else { kept[v - n] };
        for k in [i, j] {
            if x != seg(k).0 && x != seg(k).1 {
                cuts[k].push((along(k, x), v));
            }
        }
    }
    for c in &mut cuts {
        c.sort_by(|x, y| x.0.total_cmp(&y.0));
    }
    Some((cuts, kept))
}

/// [`ear_clip`], with the reflex vertices in a [`ReflexGrid`] or not (the same result), and
/// `relaxed_lap` candidates per search for a proper ear once the loop has needed a relaxed
/// clip ([`EAR_RELAXED_LAP`]; `usize::MAX`: a whole lap, the code before).
fn ear_clip_with(q: &[DVec2], grid: bool, relaxed_lap: usize) -> Option<Triangulation> {
    let n = q.len();
    // Doubly linked ring over the input indices.
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
    let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
    let mut alive = n;
    let mut out = Triangulation {
        tris: Vec::with_capacity(n.saturating_sub(2)),
        simple: true,
        ..Triangulation::default()
    };

    // Step 1: drop duplicates and collinear vertices (orient == 0 with the current
    // neighbours); this neither changes the covered region nor its area.
    let mut cur = 0;
    let mut stable = 0;
    while alive >= 3 && stable < alive {
        let (a, c) = (prev[cur], next[cur]);
        if q[cur] == q[a] || orient2d(q[a], q[cur], q[c]) == 0.0 {
            unlink(&mut next, &mut prev, cur);
            alive -= 1;
            cur = a;
            stable = 0;
        } else {
            cur = next[cur];
            stable += 1;
        }
    }
    if alive < 3 {
        return None;
    }
    let mut grid = grid.then(|| ReflexGrid::new(q, &next, &prev));
    // A simple loop turns once around; one that winds twice (a spiral closed across itself,
    // every corner convex) has proper ears all the way and would be reported simple.
    // (A triangle, counter-clockwise overall, turns once.)
    if alive > 3 && turning_number(q, &next, &prev, cur) != 1 {
        out.simple = false;
    }

    // Step 2: clip ears. A convex vertex b (prev a, next c) is an ear when no reflex vertex of
    // the ring lies in the closed triangle abc (vertices at a's or c's position excepted,
    // which keyhole polygons have). When a full turn finds no ear, relax: first any convex
    // vertex, then any vertex, so the loop always ends.
    let mut relax = 0u8;
    let mut since_clip = 0;
    // Once the loop has needed a relaxed clip (it is not simple), a search for a proper ear
    // gives up after `relaxed_lap` candidates instead of a whole lap.
    let mut relaxed_before = false;
    cur = 0;
    while !is_linked(&next, cur) {
        cur += 1;
    }
    while alive > 3 {
        let (a, c) = (prev[cur], next[cur]);
        let o = orient2d(q[a], q[cur], q[c]);
        if o == 0.0 {
            // Became collinear (or a spike) after a clip: drop it, no triangle, no area lost.
            unlink_tracked(q, &mut next, &mut prev, cur, grid.as_mut());
            alive -= 1;
            cur = a;
            since_clip = 0;
            continue;
        }
        let ear = match relax {
            0 => {
                o > 0.0
                    && match &grid {
                        Some(g) => g.is_ear(q, &next, a, cur, c),
                        None => is_ear(q, &next, &prev, a, cur, c),
                    }
            }
            1 => o > 0.0,
            _ => true,
        };
        if ear {
            if relax > 0 {
                out.simple = false;
                relaxed_before = true;
            }
            if o > 0.0 {
                out.tris.push([a, cur, c]);
            }
            unlink_tracked(q, &mut next, &mut prev, cur, grid.as_mut());
            alive -= 1;
            relax = 0;
            since_clip = 0;
            // Step back so the new corner at a is re-examined first.
            cur = a;
        } else {
            cur = c;
            since_clip += 1;
            let lap = if relaxed_before {
                alive.min(relaxed_lap)
            } else {
                alive
            };
            if since_clip > lap {
                relax = (relax + 1).min(2);
                since_clip = 0;
            }
        }
    }
    let (a, c) = (prev[cur], next[cur]);
    let o = orient2d(q[a], q[cur], q[c]);
    if o > 0.0 {
        out.tris.push([a, cur, c]);
    } else if o < 0.0 {
        out.simple = false;
    }
    out.partition = out.simple;
    if out.tris.is_empty() { None } else { Some(out) }
}

/// How many times the ring through `start` turns around: its corners' turning angles
/// summed, each signed by the exact [`orient2d`] (the rounded cross product may have the
/// wrong sign at a nearly straight or nearly reversed corner) and measured by `atan2`, divided
/// by a full turn and rounded. The ring has no exactly straight or reversed corner (step 1
/// removed them), so each angle lies strictly between -pi and pi.
fn turning_number(q: &[DVec2], next: &[usize], prev: &[usize], start: usize) -> i64 {
    let mut sum = 0.0;
    let mut b = start;
    loop {
        let (a, c) = (prev[b], next[b]);
        let (u, v) = (q[b] - q[a], q[c] - q[b]);
        let turn = u.perp_dot(v).abs().atan2(u.dot(v));
        sum += orient2d(q[a], q[b], q[c]).signum() * turn;
        b = c;
        if b == start {
            break;
        }
    }
    (sum / std::f64::consts::TAU).round() as i64
}

fn unlink(next: &mut [usize], prev: &mut [usize], i: usize) {
    let (a, c) = (prev[i], next[i]);
    next[a] = c;
    prev[c] = a;
    next[i] = usize::MAX;
    prev[i] = usize::MAX;
}

fn is_linked(next: &[usize], i: usize) -> bool {
    next[i] != usize::MAX
}

/// [`unlink`], keeping `grid`'s reflex flags current: only the two neighbours' corners change.
fn unlink_tracked(
    q: &[DVec2],
    next: &mut [usize],
    prev: &mut [usize],
    i: usize,
    grid: Option<&mut ReflexGrid>,
) {
    let (a, c) = (prev[i], next[i]);
    unlink(next, prev, i);
    if let Some(g) = grid {
        g.update(q, next, prev, a);
        g.update(q, next, prev, c);
    }
}

/// The reflex (or flat) corners of the ring, kept current as ears are clipped, binned by
/// position in a uniform grid over the loop's bounding box: [`ReflexGrid::is_ear`] looks only
/// at the cells that the candidate ear's bounding box overlaps. A vertex is binned once, the
/// first time it is reflex (its position never changes); the flag says whether it still is.
struct ReflexGrid {
    lo: DVec2,
    /// Cells per unit length, per axis (0 for an axis without extent).
    inv: DVec2,
    side: usize,
    cells: Vec<Vec<usize>>,
    reflex: Vec<bool>,
    binned: Vec<bool>,
}

impl ReflexGrid {
    fn new(q: &[DVec2], next: &[usize], prev: &[usize]) -> ReflexGrid {
        let lo = q.iter().fold(DVec2::splat(f64::INFINITY), |m, &p| m.min(p));
        let hi = q
            .iter()
            .fold(DVec2::splat(f64::NEG_INFINITY), |m, &p| m.max(p));
        // About two vertices per cell.
        let side = ((q.len() / 2) as f64).sqrt().ceil().max(1.0) as usize;
        let ext = hi - lo;
        let per = |e: f64| if e > 0.0 { side as f64 / e } else { 0.0 };
        let mut g = ReflexGrid {
            lo,
            inv: DVec2::new(per(ext.x), per(ext.y)),
            side,
            cells: vec![Vec::new(); side * side],
            reflex: vec![false; q.len()],
            binned: vec![false; q.len()],
        };
        for i in 0..q.len() {
            if is_linked(next, i) {
                g.update(q, next, prev, i);
            }
        }
        g
    }

    /// The cell coordinate of `x` along an axis: monotone in `x` (correctly rounded
    /// subtraction and multiplication are), so a box's end cells bracket every point in it.
    fn cell(&self, x: f64, lo: f64, inv: f64) -> usize {
        (((x - lo) * inv) as usize).min(self.side - 1)
    }

    /// Recomputes the flag of vertex `i` (linked) from its current neighbours, as
    /// [`is_ear`] would.
    fn update(&mut self, q: &[DVec2], next: &[usize], prev: &[usize], i: usize) {
        let r = orient2d(q[prev[i]], q[i], q[next[i]]) <= 0.0;
        self.reflex[i] = r;
        if r && !self.binned[i] {
            self.binned[i] = true;
            let (cx, cy) = (
                self.cell(q[i].x, self.lo.x, self.inv.x),
                self.cell(q[i].y, self.lo.y, self.inv.y),
            );
            self.cells[cy * self.side + cx].push(i);
        }
    }

    /// [`is_ear`]: no linked reflex vertex other than a, b, c lies in the closed triangle
    /// (positions equal to a corner excepted).
    fn is_ear(&self, q: &[DVec2], next: &[usize], a: usize, b: usize, c: usize) -> bool {
        let (pa, pb, pc) = (q[a], q[b], q[c]);
        let (lo, hi) = (pa.min(pb).min(pc), pa.max(pb).max(pc));
        let (x0, x1) = (
            self.cell(lo.x, self.lo.x, self.inv.x),
            self.cell(hi.x, self.lo.x, self.inv.x),
        );
        let (y0, y1) = (
            self.cell(lo.y, self.lo.y, self.inv.y),
            self.cell(hi.y, self.lo.y, self.inv.y),
        );
        for cy in y0..=y1 {
            for cell in &self.cells[cy * self.side + x0..=cy * self.side + x1] {
                for &p in cell {
                    if p == a || p == b || p == c || !self.reflex[p] || !is_linked(next, p) {
                        continue;
                    }
                    if blocks(pa, pb, pc, q[p]) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// Whether the convex corner (a, b, c) is an ear: no other reflex vertex inside or on it.
fn is_ear(q: &[DVec2], next: &[usize], prev: &[usize], a: usize, b: usize, c: usize) -> bool {
    let (pa, pb, pc) = (q[a], q[b], q[c]);
    let mut p = next[c];
    while p != a {
        let pp = q[p];
        // Only reflex (or flat) vertices can lie inside an ear of a simple polygon; convex ones
        // cannot without a reflex one inside too. Positions equal to a corner are shared
        // vertices of a keyhole and do not block.
        let reflex = orient2d(q[prev[p]], pp, q[next[p]]) <= 0.0;
        if reflex && blocks(pa, pb, pc, pp) {
            return false;
        }
        p = next[p];
    }
    true
}

/// Whether the (reflex) vertex at `p` keeps the corner (a, b, c) from being an ear: it lies in
/// the closed triangle and is not at one of its corners' positions.
fn blocks(pa: DVec2, pb: DVec2, pc: DVec2, p: DVec2) -> bool {
    p != pa
        && p != pb
        && p != pc
        && orient2d(pa, pb, p) >= 0.0
        && orient2d(pb, pc, p) >= 0.0
        && orient2d(pc, pa, p) >= 0.0
}

// ---- Exact orientation -------------------------------------------------------------------

/// Sign of the orientation of (a, b, c): positive when counter-clockwise, negative when
/// clockwise, zero when exactly collinear. Exact for all finite inputs whose products do not
/// overflow or underflow: a floating-point filter first, then an exact expansion.
pub fn orient2d(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let l = (a.x - c.x) * (b.y - c.y);
    let r = (a.y - c.y) * (b.x - c.x);
    let det = l - r;
    // Shewchuk's error bound for this evaluation: (3 + 16 eps) eps (|l| + |r|).
    let eps = f64::EPSILON * 0.5;
    let bound = (3.0 + 16.0 * eps) * eps * (l.abs() + r.abs());
    if det > bound || -det > bound {
        return det.signum();
    }
    orient2d_exact(a, b, c)
}

/// The exact sign of ax by - ax cy - ay bx + ay cx + bx cy - by cx, from the twelve exact
/// product terms summed into a nonoverlapping expansion.
fn orient2d_exact(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let pairs = [
        (a.x, b.y),
        (-a.x, c.y),
        (-a.y, b.x),
        (a.y, c.x),
        (b.x, c.y),
        (-b.y, c.x),
    ];
    let mut e: Vec<f64> = Vec::with_capacity(12);
    for (x, y) in pairs {
        let (hi, lo) = two_product(x, y);
        grow_expansion(&mut e, lo);
        grow_expansion(&mut e, hi);
    }
    // The most significant nonzero component carries the sign.
    e.iter()
        .rev()
        .find(|&&v| v != 0.0)
        .map_or(0.0, |v| v.signum())
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bv = s - a;
    let av = s - bv;
    (s, (a - av) + (b - bv))
}

fn two_product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// Shewchuk's Grow-Expansion: adds `b` to the nonoverlapping expansion `e` (increasing
/// magnitude), keeping it nonoverlapping; zero components are kept out.
fn grow_expansion(e: &mut Vec<f64>, b: f64) {
    let mut q = b;
    let mut out = Vec::with_capacity(e.len() + 1);
    for &ei in e.iter() {
        let (s, h) = two_sum(q, ei);
        if h != 0.0 {
            out.push(h);
        }
        q = s;
    }
    if q != 0.0 {
        out.push(q);
    }
    *e = out;
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn shoelace(q: &[DVec2]) -> f64 {
        let mut s = 0.0;
        for i in 0..q.len() {
            let (a, b) = (q[i], q[(i + 1) % q.len()]);
            s += a.x * b.y - a.y * b.x;
        }
        0.5 * s
    }

    fn tri_area2(a: DVec2, b: DVec2, c: DVec2) -> f64 {
        0.5 * ((b - a).perp_dot(c - a))
    }

    /// Winding number of `p` with respect to the loop `q` (p not on the boundary), with the
    /// exact orientation test.
    pub(super) fn winding(q: &[DVec2], p: DVec2) -> i32 {
        let mut w = 0;
        for i in 0..q.len() {
            let (a, b) = (q[i], q[(i + 1) % q.len()]);
            if a.y <= p.y {
                if b.y > p.y && orient2d(a, b, p) > 0.0 {
                    w += 1;
                }
            } else if b.y <= p.y && orient2d(a, b, p) < 0.0 {
                w -= 1;
            }
        }
        w
    }

    fn in_tri(t: [DVec2; 3], p: DVec2) -> bool {
        let d0 = (t[1] - t[0]).perp_dot(p - t[0]);
        let d1 = (t[2] - t[1]).perp_dot(p - t[1]);
        let d2 = (t[0] - t[2]).perp_dot(p - t[2]);
        (d0 > 0.0 && d1 > 0.0 && d2 > 0.0) || (d0 < 0.0 && d1 < 0.0 && d2 < 0.0)
    }

    fn lift(q: &[DVec2]) -> Vec<DVec3> {
        q.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect()
    }

    /// Checks a triangulation of a planar CCW loop in z = 0 against the loop itself: area sum
    /// equals the shoelace area, every triangle is CCW, and on a grid of sample points the
    /// number of triangles covering the point equals the loop's winding number (so no
    /// triangle lies outside and none overlap).
    fn check(q: &[DVec2]) {
        let t = triangulate(&lift(q)).expect("non-degenerate");
        assert!(t.simple, "loop should be triangulated with proper ears");
        let area = shoelace(q);
        let mut sum = 0.0;
        for tri in &t.tris {
            // Orientation by the exact predicate: a sliver's rounded area may be 0.
            assert!(
                orient2d(q[tri[0]], q[tri[1]], q[tri[2]]) > 0.0,
                "triangle {tri:?} is not CCW"
            );
            sum += tri_area2(q[tri[0]], q[tri[1]], q[tri[2]]);
        }
        assert!(
            (sum - area).abs() <= 1e-12 * area.abs(),
            "area {sum} vs polygon {area}"
        );
        let lo = q.iter().fold(DVec2::splat(f64::INFINITY), |m, &p| m.min(p));
        let hi = q
            .iter()
            .fold(DVec2::splat(f64::NEG_INFINITY), |m, &p| m.max(p));
        // Irrational-ish offsets keep samples off edges and vertices.
        let steps = 60;
        for i in 0..steps {
            for j in 0..steps {
                let p = DVec2::new(
                    lo.x + (hi.x - lo.x) * (i as f64 + 0.318_21) / steps as f64,
                    lo.y + (hi.y - lo.y) * (j as f64 + 0.577_215_664) / steps as f64,
                );
                let cover = t
                    .tris
                    .iter()
                    .filter(|tr| in_tri([q[tr[0]], q[tr[1]], q[tr[2]]], p))
                    .count() as i32;
                assert_eq!(cover, winding(q, p), "point {p:?}");
            }
        }
    }

    fn v(pts: &[(f64, f64)]) -> Vec<DVec2> {
        pts.iter().map(|&(x, y)| DVec2::new(x, y)).collect()
    }

    #[test]
    fn convex_square() {
        check(&v(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]));
    }

    #[test]
    fn l_shape() {
        check(&v(&[
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ]));
        // Same L starting at the reflex vertex (fans from it would still work; from others not).
        check(&v(&[
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
        ]));
    }

    #[test]
    fn comb() {
        // A comb of 12 teeth hanging down from a spine.
        let teeth = 12;
        let mut pts = vec![(0.0, 0.0)];
        for k in 0..teeth {
            let x = k as f64;
            pts.push((x + 0.6, 0.0));
            pts.push((x + 0.6, -3.0));
            pts.push((x + 1.0, -3.0));
            if k + 1 < teeth {
                pts.push((x + 1.0, 0.0));
            }
        }
        pts.push((teeth as f64, 1.0));
        pts.push((0.0, 1.0));
        // Reverse so that the loop is CCW.
        let mut q = v(&pts);
        if shoelace(&q) < 0.0 {
            q.reverse();
        }
        check(&q);
    }

    #[test]
    fn spiral() {
        // A thick spiral arm: outer and inner curves joined at both ends.
        let turns = 2.5;
        let m = 80;
        let mut outer = Vec::new();
        let mut inner = Vec::new();
        for i in 0..=m {
            let t = turns * std::f64::consts::TAU * i as f64 / m as f64;
            let r = 1.0 + 0.5 * t;
            outer.push(DVec2::new((r + 0.6) * t.cos(), (r + 0.6) * t.sin()));
            inner.push(DVec2::new(r * t.cos(), r * t.sin()));
        }
        let mut q = outer;
        q.extend(inner.into_iter().rev());
        if shoelace(&q) < 0.0 {
            q.reverse();
        }
        check(&q);
    }

    #[test]
    fn collinear_runs_and_duplicates() {
        // A square with extra vertices along its edges and a repeated corner.
        let q = v(&[
            (0.0, 0.0),
            (0.25, 0.0),
            (0.5, 0.0),
            (0.5, 0.0),
            (1.0, 0.0),
            (1.0, 0.5),
            (1.0, 1.0),
            (0.5, 1.0),
            (0.0, 1.0),
            (0.0, 0.7),
            (0.0, 0.3),
        ]);
        check(&q);
        // Concave with a collinear run through the reflex vertex's row.
        check(&v(&[
            (0.0, 0.0),
            (1.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.5, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
            (0.0, 1.0),
        ]));
    }

    #[test]
    fn winding_kept_in_3d_for_both_orientations() {
        // A concave polygon in a tilted plane, in both vertex orders.
        let q = v(&[(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (1.5, 1.0), (0.0, 3.0)]);
        let frame = |p: DVec2| DVec3::new(p.x, 0.3 * p.x + 0.8 * p.y, 0.6 * p.y - 0.2 * p.x);
        for rev in [false, true] {
            let mut pts: Vec<DVec3> = q.iter().map(|&p| frame(p)).collect();
            if rev {
                pts.reverse();
            }
            let nrm = newell(&pts);
            let t = triangulate(&pts).unwrap();
            let mut sum = 0.0;
            for tr in &t.tris {
                let c = (pts[tr[1]] - pts[tr[0]]).cross(pts[tr[2]] - pts[tr[0]]);
                assert!(c.dot(nrm) > 0.0, "triangle wound against the polygon");
                sum += 0.5 * c.length();
            }
            let area = 0.5 * nrm.length();
            assert!((sum - area).abs() <= 1e-12 * area);
        }
    }

    #[test]
    fn slightly_non_planar_quad() {
        // The Cornell box's published left wall: off-plane by about 3 mm in 550 mm.
        let pts = [
            DVec3::new(552.8, 0.0, 0.0),
            DVec3::new(549.6, 0.0, 559.2),
            DVec3::new(556.0, 548.8, 559.2),
            DVec3::new(556.0, 548.8, 0.0),
        ];
        let t = triangulate(&pts).unwrap();
        assert_eq!(t.tris.len(), 2);
        let nrm = newell(&pts);
        for tr in &t.tris {
            let c = (pts[tr[1]] - pts[tr[0]]).cross(pts[tr[2]] - pts[tr[0]]);
            assert!(c.dot(nrm) > 0.0);
        }
    }

    #[test]
    fn degenerate_loops() {
        let z = DVec3::ZERO;
        let x = DVec3::X;
        assert!(triangulate(&[z, x]).is_none());
        assert!(triangulate(&[z, x, x]).is_none());
        assert!(triangulate(&[z, x, 2.0 * x, 3.0 * x]).is_none());
        assert!(triangulate(&[z, x, DVec3::new(f64::NAN, 0.0, 0.0)]).is_none());
        // A zero-area "bow" back and forth is degenerate too.
        assert!(triangulate(&[z, x, DVec3::Y, x]).is_none());
    }

    /// A comb (concave, collinear runs) scaled from 1e-300 to 1e300: the same triangles at
    /// every scale (areas of 1e+-75 once overflowed or vanished and the loop was dropped),
    /// and the same planarity defect.
    #[test]
    fn triangulation_is_scale_free() {
        let comb = lift(&v(&[
            (0.0, 0.0),
            (3.0, 0.0),
            (3.0, 2.0),
            (2.5, 2.0),
            (2.5, 0.5),
            (2.0, 0.5),
            (2.0, 2.0),
            (1.0, 2.0),
            (1.0, 1.0),
            (1.0, 0.5),
            (0.5, 0.5),
            (0.5, 2.0),
            (0.0, 2.0),
        ]));
        let tilted: Vec<DVec3> = comb
            .iter()
            .map(|p| DVec3::new(p.x, p.y + 0.25 * p.x, 0.5 * p.y + 1e-9 * p.x * p.y))
            .collect();
        let base = triangulate(&comb).unwrap();
        let base_tilted = triangulate(&tilted).unwrap();
        let defect = planarity_defect(&tilted).unwrap();
        for e in (-300..=300).step_by(15) {
            let s = 10f64.powi(e);
            for (loop_, want) in [(&comb, &base), (&tilted, &base_tilted)] {
                let scaled: Vec<DVec3> = loop_.iter().map(|&p| p * s).collect();
                assert_eq!(triangulate(&scaled).as_ref(), Some(want), "scale {s:e}");
            }
            let scaled: Vec<DVec3> = tilted.iter().map(|&p| p * s).collect();
            let d = planarity_defect(&scaled).unwrap();
            assert!(
                (d - defect).abs() <= 1e-6 * defect,
                "scale {s:e}: {d} vs {defect}"
            );
        }
        // Powers of two, down to subnormal sizes: exactly the same triangles.
        for k in [-1070, -1060, -1022, -600, 600, 1000, 1015] {
            let scaled: Vec<DVec3> = comb.iter().map(|&p| scale_pow2(p, k)).collect();
            assert!(scaled.iter().all(|p| p.is_finite()));
            assert_eq!(triangulate(&scaled).as_ref(), Some(&base), "2^{k}");
        }
    }

    #[test]
    fn self_intersecting_terminates() {
        // A bow tie and a pentagram: not simple, must still end with some triangles.
        let bow = lift(&v(&[
            (0.0, 0.0),
            (2.0, 2.0),
            (2.0, 0.0),
            (0.0, 2.0),
            (-0.5, 1.0),
        ]));
        assert!(triangulate(&bow).is_some());
        let star: Vec<DVec2> = (0..5)
            .map(|i| {
                let a = std::f64::consts::TAU * (2 * i) as f64 / 5.0;
                DVec2::new(a.cos(), a.sin())
            })
            .collect();
        let t = triangulate(&lift(&star));
        assert!(t.is_some());
    }

    use proptest::prelude::*;

    /// A star-shaped (hence simple) loop around the origin from sorted distinct angles, with
    /// exact edge midpoints inserted (collinear runs) and some vertices repeated.
    fn star_loop(raw: &[(f64, f64)], mids: &[usize], dups: &[usize]) -> Vec<DVec2> {
        let mut a: Vec<(f64, f64)> = raw.to_vec();
        a.sort_by(|x, y| x.0.total_cmp(&y.0));
        a.dedup_by(|x, y| (x.0 - y.0).abs() < 1e-3);
        let mut q: Vec<DVec2> = a
            .iter()
            .map(|&(t, r)| {
                // On a 2^-20 grid, so that edge midpoints are exact (hence exactly collinear).
                let g = |x: f64| (x * 1_048_576.0).round() / 1_048_576.0;
                DVec2::new(g(r * t.cos()), g(r * t.sin()))
            })
            .collect();
        for &m in mids {
            let i = m % q.len();
            let j = (i + 1) % q.len();
            // Exact on the grid: a run of three exactly collinear vertices.
            let mid = (q[i] + q[j]) * 0.5;
            q.insert(i + 1, mid);
        }
        for &d in dups {
            let i = d % q.len();
            q.insert(i, q[i]);
        }
        q
    }

    /// The checks of [`convex_pieces`] on a counter-clockwise loop `q` (in the plane z = 0):
    /// every piece convex and counter-clockwise, their areas summing to the loop's, every
    /// test point inside the loop in exactly one piece and outside it in none, and at most
    /// 2 r + 1 pieces for r reflex (or flat) vertices (Hertel and Mehlhorn's bound).
    fn check_pieces(q: &[DVec2]) {
        let pts: Vec<DVec3> = q.iter().map(|p| p.extend(0.0)).collect();
        let pieces = flat_pieces(&pts);
        let area = shoelace(q);
        let sum = pieces_area(&pieces);
        assert!((sum - area).abs() <= 1e-12 * area, "{sum} vs {area}");
        let n = q.len();
        let flat_or_reflex = (0..n)
            .filter(|&i| orient2d(q[(i + n - 1) % n], q[i], q[(i + 1) % n]) <= 0.0)
            .count();
        assert!(
            pieces.len() <= 2 * flat_or_reflex + 1,
            "{} pieces for {flat_or_reflex} reflex vertices",
            pieces.len()
        );
        let (lo, hi) = q
            .iter()
            .fold((q[0], q[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        for i in 0..23 {
            for j in 0..19 {
                let x =
                    lo + (hi - lo) * DVec2::new((i as f64 + 0.37) / 23.0, (j as f64 + 0.61) / 19.0);
                let inside = beams::poly::point_in_polygon(x, q) as usize;
                let hits = pieces
                    .iter()
                    .filter(|piece| beams::poly::point_in_polygon(x, piece))
                    .count();
                assert_eq!(hits, inside, "point {x}");
            }
        }
    }

    /// [`convex_pieces`] of a loop in the plane z = 0, as 2D loops.
    fn flat_pieces(pts: &[DVec3]) -> Vec<Vec<DVec2>> {
        convex_pieces(pts)
            .expect("pieces")
            .iter()
            .map(|p| {
                assert!(p.iter().all(|x| x.z == 0.0), "{p:?} left the plane");
                p.iter().map(|x| x.truncate()).collect()
            })
            .collect()
    }

    /// The pieces' total area, each checked convex (no corner turning right) and of positive
    /// area.
    fn pieces_area(pieces: &[Vec<DVec2>]) -> f64 {
        let mut sum = 0.0;
        for piece in pieces {
            assert!(piece.len() >= 3, "{piece:?}");
            let m = piece.len();
            for k in 0..m {
                let (a, b, c) = (piece[k], piece[(k + 1) % m], piece[(k + 2) % m]);
                assert!(orient2d(a, b, c) >= 0.0, "piece {piece:?} not convex");
            }
            let a = shoelace(piece);
            assert!(a > 0.0, "piece {piece:?} has area {a}");
            sum += a;
        }
        sum
    }

    #[test]
    fn convex_pieces_of_simple_loops() {
        let v = |x: f64, y: f64| DVec2::new(x, y);
        // Convex: one piece, the loop itself.
        let sq = [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)];
        let pts: Vec<DVec3> = sq.iter().map(|p| p.extend(0.0)).collect();
        let pieces = flat_pieces(&pts);
        assert_eq!(pieces.len(), 1);
        assert_eq!(shoelace(&pieces[0]), 1.0);
        // An L: one reflex vertex, two or three pieces.
        let l = [
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ];
        check_pieces(&l);
        // A comb of five teeth, a ten-pointed star, a spiral-ish zigzag.
        let mut comb = vec![v(0.0, 0.0), v(10.0, 0.0)];
        for k in (0..5).rev() {
            let x = 2.0 * f64::from(k);
            comb.extend([v(x + 2.0, 3.0), v(x + 1.0, 3.0), v(x + 1.0, 1.0), v(x, 1.0)]);
        }
        comb.pop();
        comb.push(v(0.0, 3.0));
        check_pieces(&comb);
        let star: Vec<DVec2> = (0..20)
            .map(|k| {
                let a = std::f64::consts::PI * f64::from(k) / 10.0;
                let r = if k % 2 == 0 { 1.0 } else { 0.4 };
                v(r * a.cos(), r * a.sin())
            })
            .collect();
        check_pieces(&star);
        // Self-crossing: the pieces of its nonzero-winding region (below).
        let bow = [v(0.0, 0.0), v(2.0, 1.0), v(2.0, 0.0), v(0.0, 2.0)];
        check_nonzero_pieces(&bow);
    }

    /// The sample grid of the partition checks: `m` x `m` points at irrational offsets over
    /// the loop's box (no sample on a lattice line or a rational edge).
    fn grid_samples(q: &[DVec2], m: usize) -> Vec<DVec2> {
        let (lo, hi) = q
            .iter()
            .fold((q[0], q[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let mut out = Vec::with_capacity(m * m);
        for j in 0..m {
            for i in 0..m {
                let f = DVec2::new(
                    (i as f64 + 0.318_21) / m as f64,
                    (j as f64 + 0.577_215_664) / m as f64,
                );
                out.push(lo + (hi - lo) * f);
            }
        }
        out
    }

    /// Checks [`triangulate`] of a loop `q` in z = 0 that is not simple: reported not simple
    /// and partitioned; every triangle counter-clockwise (exact predicate, on the rounded
    /// corners); at `m` x `m` sample points, exactly one triangle holds each point of
    /// nonzero winding number (the independent [`winding`] above) and none holds the others;
    /// every Steiner point lies on two of the loop's edges (within 1e-14 of the loop's size).
    /// Returns the triangles' total area.
    fn check_nonzero(q: &[DVec2], m: usize) -> f64 {
        assert!(
            shoelace(q) > 0.0,
            "the checks need a counter-clockwise loop"
        );
        let t = triangulate(&lift(q)).expect("not degenerate");
        assert!(
            !t.simple && t.partition,
            "simple {} partition {}",
            t.simple,
            t.partition
        );
        let mut corners = q.to_vec();
        for p in &t.steiner {
            assert_eq!(p.z, 0.0);
            corners.push(p.truncate());
        }
        let size = grid_samples(q, 2)
            .iter()
            .fold(0.0f64, |a, p| a.max(p.abs().max_element()))
            .max(1e-300);
        for p in &corners[q.len()..] {
            let on = (0..q.len())
                .filter(|&i| {
                    let (a, b) = (q[i], q[(i + 1) % q.len()]);
                    let e = b - a;
                    let s = (*p - a).dot(e) / e.dot(e);
                    (-1e-12..=1.0 + 1e-12).contains(&s)
                        && (*p - a).perp_dot(e).abs() / e.length() <= 1e-14 * size
                })
                .count();
            assert!(on >= 2, "Steiner point {p} on {on} edges");
        }
        let mut area = 0.0;
        for tr in &t.tris {
            let [a, b, c] = tr.map(|i| corners[i]);
            assert!(orient2d(a, b, c) > 0.0, "{tr:?} not counter-clockwise");
            area += 0.5 * (b - a).perp_dot(c - a);
        }
        for p in grid_samples(q, m) {
            let want = (winding(q, p) != 0) as usize;
            let mut got = 0;
            for tr in &t.tris {
                let [a, b, c] = tr.map(|i| corners[i]);
                let o = [orient2d(a, b, p), orient2d(b, c, p), orient2d(c, a, p)];
                assert!(o.iter().all(|&x| x != 0.0), "sample {p} on an edge");
                got += o.iter().all(|&x| x > 0.0) as usize;
            }
            assert_eq!(got, want, "sample {p}: winding {}", winding(q, p));
        }
        area
    }

    /// [`check_nonzero`] for [`convex_pieces`]: convex pieces, each sample of nonzero winding
    /// number in exactly one, the others in none. Returns their total area.
    fn check_nonzero_pieces(q: &[DVec2]) -> f64 {
        let pieces = flat_pieces(&lift(q));
        let area = pieces_area(&pieces);
        for p in grid_samples(q, 40) {
            let want = (winding(q, p) != 0) as usize;
            let got = pieces
                .iter()
                .filter(|piece| beams::poly::point_in_polygon(p, piece))
                .count();
            assert_eq!(got, want, "sample {p}");
        }
        area
    }

    /// A regular pentagram of circumradius `r` (every second vertex of a pentagon).
    fn pentagram(r: f64, start: usize) -> Vec<DVec2> {
        (0..5)
            .map(|k| {
                let a = std::f64::consts::TAU * (2 * (k + start)) as f64 / 5.0 + 0.3;
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn self_crossing_loops_are_filled_by_the_nonzero_rule() {
        use std::f64::consts::PI;
        let v = |x: f64, y: f64| DVec2::new(x, y);
        // The pentagram, from each of its five vertices: the filled star (winding 2 in the
        // middle counts once), 5 R r sin 36 degrees with inner radius r = R cos 72 / cos 36.
        // Ear clipping gave 0.0955 .. 0.0824 of irradiance at one point, by start vertex.
        let (big_r, rr) = (0.6, 0.6 * (0.4 * PI).cos() / (0.2 * PI).cos());
        let star = 5.0 * big_r * rr * (0.2 * PI).sin();
        for start in 0..5 {
            let a = check_nonzero(&pentagram(big_r, start), 60);
            assert!((a - star).abs() <= 1e-14, "start {start}: {a} vs {star}");
            let a = check_nonzero_pieces(&pentagram(big_r, start));
            assert!(
                (a - star).abs() <= 1e-14,
                "pieces, start {start}: {a} vs {star}"
            );
        }
        // A bow tie of unequal lobes: crossing at (1, 2/3)... two triangles, each lobe once,
        // the clockwise one too (areas 4/3 and 1/3: the diagonals (0,0)-(2,1) and (2,0)-(0,2)
        // cross at (4/3, 2/3)).
        let bow = [v(0.0, 0.0), v(2.0, 1.0), v(2.0, 0.0), v(0.0, 2.0)];
        let want = 0.5 * 2.0 * (4.0 / 3.0) + 0.5 * 1.0 * (2.0 - 4.0 / 3.0);
        let a = check_nonzero(&bow, 60);
        assert!((a - want).abs() <= 1e-15, "{a} vs {want}");
        assert!((check_nonzero_pieces(&bow) - want).abs() <= 1e-15);
        // A square traced twice round (winding 2 everywhere): the square once.
        let twice = [
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
        ];
        assert!((check_nonzero(&twice, 30) - 1.0).abs() <= 1e-15);
        // A figure eight through one vertex, its small lobe clockwise: 1 + 4.
        let eight: Vec<DVec2> = [
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(1.0, 3.0),
            v(3.0, 3.0),
            v(3.0, 1.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
        ]
        .into_iter()
        .rev()
        .collect();
        assert!((check_nonzero(&eight, 30) - 5.0).abs() <= 1e-15);
        // A spiral closed across itself: a square with a loop that overlaps it (winding 2 in
        // the overlap, 1 around it).
        let over = [
            v(0.0, 0.0),
            v(3.0, 0.0),
            v(3.0, 3.0),
            v(1.0, 3.0),
            v(1.0, 1.0),
            v(4.0, 1.0),
            v(4.0, 4.0),
            v(0.0, 4.0),
        ];
        let _ = check_nonzero(&over, 50);
        let _ = check_nonzero_pieces(&over);
    }

    #[test]
    fn a_tilted_self_crossing_loop_keeps_its_plane() {
        // The pentagram in a tilted plane, far from the origin and scaled by 2^-40: the
        // Steiner points on that plane and on the edges (to 1e-14 of the size), the
        // triangles' total area the star's.
        let frame = |p: DVec2| {
            (DVec3::new(p.x, 0.3 * p.x + 0.8 * p.y, 0.6 * p.y - 0.2 * p.x)
                + DVec3::new(5.0, -3.0, 7.0))
                * 2f64.powi(-40)
        };
        let q = pentagram(0.6, 2);
        let pts: Vec<DVec3> = q.iter().map(|&p| frame(p)).collect();
        let t = triangulate(&pts).unwrap();
        assert!(!t.simple && t.partition && t.steiner.len() == 5, "{t:?}");
        let size = 10.0 * 2f64.powi(-40);
        let n = newell(&pts).normalize();
        for s in &t.steiner {
            assert!(
                (*s - pts[0]).dot(n).abs() <= 1e-14 * size,
                "{s} off the plane"
            );
            let on = (0..5)
                .filter(|&i| {
                    let (a, b) = (pts[i], pts[(i + 1) % 5]);
                    (*s - a).cross(b - a).length() / (b - a).length() <= 1e-14 * size
                })
                .count();
            assert_eq!(on, 2, "{s}");
        }
        let area: f64 = t
            .tris
            .iter()
            .map(|tr| {
                let [a, b, c] = tr.map(|i| t.corner(&pts, i));
                let c = (b - a).cross(c - a);
                assert!(c.dot(n) > 0.0, "wound against the loop");
                0.5 * c.length()
            })
            .sum();
        let flat: f64 = check_nonzero(&q, 20);
        // The frame stretches areas by |(1, 0.3, -0.2) x (0, 0.8, 0.6)|.
        let stretch = DVec3::new(1.0, 0.3, -0.2)
            .cross(DVec3::new(0.0, 0.8, 0.6))
            .length();
        let want = flat * stretch * 2f64.powi(-80);
        assert!((area - want).abs() <= 1e-13 * want, "{area} vs {want}");
    }

    #[test]
    fn snapping_moves_no_vertex_by_more_than_its_distance() {
        // A chain of 200 points each eps / 2 from the next (a transitive merge collapsed it
        // into one point, moving the last by 100 eps), and random clumps: every point lies
        // within eps of its representative (in both coordinates), a representative is its
        // own, and two representatives are more than eps apart in some coordinate.
        let eps = 1e-3;
        let mut r = rng(5);
        let mut p: Vec<DVec2> = (0..200)
            .map(|k| DVec2::new(k as f64 * 0.5 * eps, 0.0))
            .collect();
        for _ in 0..300 {
            let c = DVec2::new(r(), r()) * 0.05;
            p.push(c + DVec2::new(r() - 0.5, r() - 0.5) * 2.0 * eps);
        }
        let rep = clusters(&p, eps);
        for (i, &k) in rep.iter().enumerate() {
            assert!((p[i] - p[k]).abs().max_element() <= eps, "{i} -> {k}");
            assert_eq!(rep[k], k);
        }
        let reps: Vec<usize> = (0..p.len()).filter(|&i| rep[i] == i).collect();
        for (x, &a) in reps.iter().enumerate() {
            for &b in &reps[x + 1..] {
                assert!((p[a] - p[b]).abs().max_element() > eps, "{a} {b}");
            }
        }
        assert!(reps.len() >= 50, "{}", reps.len());
    }

    #[test]
    fn random_loops_are_almost_always_partitioned() {
        // 2100 random loops of 4-63 points in [-1, 1]^2, raw and snapped to lattices of
        // spacing 1/4, 1/16 and 1/1000 (exact touchings, overlaps, edges through vertices,
        // several edges through one crossing), to decimal lattices as an OBJ file writes
        // them (tenths, thirds: rounded, so "collinear" vertices are not), and to the 1/4
        // lattice moved by up to 1e-12 (nearly parallel edges crossing at tiny angles). Those
        // partitioned are checked against the winding number (`check_nonzero`, fewer
        // samples). Measured when written: none refused; before the snapping (vertices onto
        // edges, then the retry at WINDING_SNAP_RETRY_REL) 2 of about 1450 binary-lattice
        // loops, 10-19 % of decimal-lattice ones and 6 % of perturbed ones were.
        let mut r = rng(99);
        let (mut non_simple, mut refused) = (0, 0);
        for k in 0..2100 {
            let snap = [0.0, 4.0, 16.0, 1000.0, 10.0, 3.0, -4.0][k % 7];
            let n = 4 + (r() * 60.0) as usize;
            let q: Vec<DVec2> = (0..n)
                .map(|_| {
                    let p = DVec2::new(2.0 * r() - 1.0, 2.0 * r() - 1.0);
                    if snap > 0.0 {
                        (p * snap).round() / snap
                    } else if snap < 0.0 {
                        (p * -snap).round() / -snap + DVec2::new(r(), r()) * 1e-12
                    } else {
                        p
                    }
                })
                .collect();
            let Some(t) = triangulate(&lift(&q)) else {
                continue;
            };
            if t.simple {
                continue;
            }
            non_simple += 1;
            if !t.partition {
                refused += 1;
            } else if k % 10 == 0 {
                let q: Vec<DVec2> = if shoelace(&q) < 0.0 {
                    q.iter().rev().copied().collect()
                } else {
                    q
                };
                let _ = check_nonzero(&q, 30);
            }
        }
        assert!(non_simple > 1900, "{non_simple}");
        assert_eq!(refused, 0, "{refused} of {non_simple} not partitioned");
    }

    #[test]
    fn loops_beyond_the_budget_keep_ear_clipping() {
        // 400 random points cross themselves beyond WINDING_MAX_CROSSINGS: ear clipping's
        // triangles, reported neither simple nor a partition; 100 are partitioned.
        let mut r = rng(11);
        for (n, partition) in [(100usize, true), (400, false)] {
            let q: Vec<DVec2> = (0..n).map(|_| DVec2::new(r(), r())).collect();
            let t = triangulate(&lift(&q)).unwrap();
            assert!(!t.simple);
            assert_eq!(t.partition, partition, "n {n}");
            assert_eq!(t.steiner.is_empty(), !partition);
            if partition {
                let _ = check_nonzero(&q, 60);
            }
        }
    }

    /// Whether the loop's vertices, seen from the origin, leave no gap of angle 3 or more
    /// (sorted angles can leave the origin outside, all in a half-plane, and the loop may then
    /// self-overlap).
    fn angle_gaps_below_pi(q: &[DVec2]) -> bool {
        let mut ang: Vec<f64> = q.iter().map(|p| p.y.atan2(p.x)).collect();
        ang.sort_by(f64::total_cmp);
        ang.windows(2).all(|w| w[1] - w[0] < 3.0)
            && ang[0] + std::f64::consts::TAU - ang[ang.len() - 1] < 3.0
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn random_star_polygons(
            raw in prop::collection::vec((0.0..std::f64::consts::TAU, 0.1f64..1.0), 3..30),
            mids in prop::collection::vec(0usize..100, 0..6),
            dups in prop::collection::vec(0usize..100, 0..3),
        ) {
            let q = star_loop(&raw, &mids, &dups);
            prop_assume!(angle_gaps_below_pi(&q) && shoelace(&q) > 1e-3);
            check(&q);
        }

        #[test]
        fn random_self_crossing_loops_partition_their_nonzero_region(
            raw in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 4..40),
            snap in 0usize..4,
        ) {
            // Random points, or snapped to a coarse lattice (exact touchings and overlaps), or
            // to a decimal one (tenths, thirds: rounded as an OBJ file writes them).
            let q: Vec<DVec2> = raw
                .iter()
                .map(|&(x, y)| {
                    let d = [1.0, 4.0, 10.0, 3.0][snap];
                    if snap == 0 { DVec2::new(x, y) } else { (DVec2::new(x, y) * d).round() / d }
                })
                .collect();
            let Some(t) = triangulate(&lift(&q)) else {
                return Ok(());
            };
            prop_assume!(!t.simple);
            prop_assert!(t.partition, "not partitioned: {:?}", q);
            // CCW overall, as the projection sees it.
            let q: Vec<DVec2> = if shoelace(&q) < 0.0 { q.iter().rev().copied().collect() } else { q };
            let _ = check_nonzero(&q, 40);
        }

        #[test]
        fn random_star_polygons_in_convex_pieces(
            raw in prop::collection::vec((0.0..std::f64::consts::TAU, 0.1f64..1.0), 3..40),
            mids in prop::collection::vec(0usize..100, 0..4),
        ) {
            let q = star_loop(&raw, &mids, &[]);
            prop_assume!(angle_gaps_below_pi(&q) && shoelace(&q) > 1e-3);
            check_pieces(&q);
        }

        #[test]
        fn random_tilted_slightly_non_planar(
            raw in prop::collection::vec((0.0..std::f64::consts::TAU, 0.1f64..1.0), 3..30),
            axis in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
            angle in 0.0f64..3.1,
            noise in prop::collection::vec(-1e-4f64..1e-4, 30),
        ) {
            let q = star_loop(&raw, &[], &[]);
            let gaps_ok = angle_gaps_below_pi(&q);
            let axis = DVec3::new(axis.0, axis.1, axis.2);
            prop_assume!(gaps_ok && shoelace(&q) > 1e-2 && axis.length() > 0.1);
            let rot = glam::DQuat::from_axis_angle(axis.normalize(), angle);
            let pts: Vec<DVec3> = q
                .iter()
                .zip(&noise)
                .map(|(p, &z)| rot * DVec3::new(p.x, p.y, z))
                .collect();
            let t = triangulate(&pts).expect("non-degenerate");
            prop_assert!(t.simple);
            let n = newell(&pts);
            let nh = n.normalize();
            let mut proj = 0.0;
            // The winding is kept in the projection the triangulation works in (the plane
            // dropping the Newell normal's largest axis): a sliver of nearly collinear
            // vertices can still fold against the polygon in 3D once the noise lifts its
            // corners (a frozen case: 3-point runs at radius 0.1, 1e-4 noise), so the 3D
            // normal of a single triangle is not the invariant; its projection is.
            let k = n.abs().max_position();
            for tr in &t.tris {
                let c = (pts[tr[1]] - pts[tr[0]]).cross(pts[tr[2]] - pts[tr[0]]);
                prop_assert!(c[k] * n[k] > 0.0, "triangle wound against the polygon");
                proj += 0.5 * c.dot(nh);
            }
            // Projected onto the Newell normal the triangles tile the polygon's vector area.
            let area = 0.5 * n.length();
            prop_assert!((proj - area).abs() <= 1e-9 * area, "{} vs {}", proj, area);
        }
    }

    /// A small xorshift generator for the grid tests.
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed | 1;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The grid of reflex vertices changes how blocking vertices are found, not which: the
    /// same triangles (and `simple`) as walking the ring, on loops of every kind: large
    /// star-shaped ones with collinear runs and repeated vertices, combs (many reflex
    /// vertices near every ear), random self-intersecting loops (the relaxed passes), and
    /// loops on a coarse lattice (vertices exactly on other ears' edges and on cell borders).
    #[test]
    fn ear_grid_gives_the_same_triangles_as_walking_the_ring() {
        let mut r = rng(7);
        let mut loops: Vec<Vec<DVec2>> = Vec::new();
        for n in [64, 100, 500, 1000] {
            let raw: Vec<(f64, f64)> = (0..n)
                .map(|_| (r() * std::f64::consts::TAU, 0.1 + 0.9 * r()))
                .collect();
            let mids: Vec<usize> = (0..n / 10).map(|_| (r() * 1e6) as usize).collect();
            let dups: Vec<usize> = (0..n / 20).map(|_| (r() * 1e6) as usize).collect();
            loops.push(star_loop(&raw, &mids, &dups));
            // Random self-intersecting loops.
            loops.push((0..n).map(|_| DVec2::new(r(), r())).collect());
            // The same on a 16 x 16 lattice: many exactly collinear and coincident points.
            loops.push(
                (0..n)
                    .map(|_| DVec2::new((r() * 16.0).floor(), (r() * 16.0).floor()))
                    .collect(),
            );
        }
        for teeth in [40, 400] {
            // A comb: teeth of width 1 and depth 10 along y = 0, closed by a back at y = -1.
            let mut q = vec![DVec2::new(2.0 * teeth as f64, -1.0), DVec2::new(0.0, -1.0)];
            for t in 0..teeth {
                let x = 2.0 * t as f64;
                let h = 10.0 + r();
                q.extend([
                    DVec2::new(x, 0.0),
                    DVec2::new(x + 0.5, h),
                    DVec2::new(x + 1.0, 0.0),
                ]);
            }
            loops.push(q);
        }
        let (mut compared, mut non_simple) = (0, 0);
        for (k, q) in loops.iter().enumerate() {
            let mut q = q.clone();
            if shoelace(&q) < 0.0 {
                q.reverse();
            }
            let walk = ear_clip_with(&q, false, EAR_RELAXED_LAP);
            let grid = ear_clip_with(&q, true, EAR_RELAXED_LAP);
            assert_eq!(grid, walk, "loop {k} ({} vertices)", q.len());
            compared += walk.is_some() as usize;
            non_simple += walk.as_ref().is_some_and(|t| !t.simple) as usize;
        }
        // The loops exercised both passes.
        assert!(
            compared == loops.len() && non_simple >= 6,
            "{compared} {non_simple}"
        );
        // The grid path on a large star of 5000 vertices covers the polygon exactly once.
        let raw: Vec<(f64, f64)> = (0..5000)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 5000.0;
                (t, if k % 2 == 0 { 1.0 } else { 0.3 + 0.2 * r() })
            })
            .collect();
        let q = star_loop(&raw, &[], &[]);
        assert!(q.len() >= EAR_GRID_MIN_VERTICES);
        check(&q);
    }

    /// Large simple loops get the constrained Delaunay triangulation: covering the loop once
    /// (the `check` of coverage by winding number and area, on stars, a comb, a disk and a
    /// spiral), without the ear clipper's long slivers (the total length of the interior
    /// edges, against ear clipping's on the same loop); loops it cannot take (crossing edges,
    /// a keyhole's repeated vertex) go to ear clipping.
    #[test]
    fn large_simple_loops_get_delaunay_triangles() {
        let ring = |n: usize, inner: f64| -> Vec<DVec2> {
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = if k % 2 == 0 { 1.0 } else { inner };
                    DVec2::new(r * a.cos(), r * a.sin())
                })
                .collect()
        };
        let spiral: Vec<DVec2> = {
            // Two interleaved arms of a spiral, joined at both ends: simple, very concave.
            let arm = |r0: f64| -> Vec<DVec2> {
                (0..300)
                    .map(|k| {
                        let a = 0.05 * k as f64;
                        let r = r0 + 0.1 * a;
                        DVec2::new(r * a.cos(), r * a.sin())
                    })
                    .collect()
            };
            let mut q = arm(1.0);
            q.extend(arm(1.25).into_iter().rev());
            q.reverse();
            q
        };
        let mut comb = vec![DVec2::new(200.0, -1.0), DVec2::new(0.0, -1.0)];
        for t in 0..100 {
            let x = 2.0 * t as f64;
            comb.extend([
                DVec2::new(x, 0.0),
                DVec2::new(x + 0.5, 10.0),
                DVec2::new(x + 1.0, 0.0),
            ]);
        }
        let interior = |q: &[DVec2], t: &Triangulation| -> f64 {
            let n = q.len();
            let mut sum = 0.0;
            for tr in &t.tris {
                for k in 0..3 {
                    let (a, b) = (tr[k], tr[(k + 1) % 3]);
                    if (a + 1) % n != b && (b + 1) % n != a {
                        sum += 0.5 * (q[a] - q[b]).length();
                    }
                }
            }
            sum
        };
        for (name, q) in [
            ("disk", ring(4000, 1.0)),
            ("star", ring(4000, 0.5)),
            ("spiral", spiral),
            ("comb", comb),
        ] {
            let mut q = q;
            if shoelace(&q) < 0.0 {
                q.reverse();
            }
            let d = delaunay(&q).unwrap_or_else(|| panic!("{name}: refused"));
            assert_eq!(triangulate(&lift(&q)).as_ref(), Some(&d), "{name}");
            check(&q);
            let (dl, el) = (
                interior(&q, &d),
                interior(&q, &ear_clip_with(&q, true, EAR_RELAXED_LAP).unwrap()),
            );
            assert!(
                dl <= el,
                "{name}: interior edges {dl} against ear clipping's {el}"
            );
            if name == "disk" {
                // A fan: about 4000 chords of the unit disk (~5000); Delaunay's are short.
                assert!(dl < 0.05 * el, "{name}: {dl} against {el}");
            }
        }
        // Not for the triangulation: a self-intersecting loop.
        let mut r = rng(11);
        let random: Vec<DVec2> = (0..200).map(|_| DVec2::new(r(), r())).collect();
        assert_eq!(delaunay(&random), None);
        // A keyhole (an annulus as one loop: the bridge run along twice, both ways) is
        // weakly simple: the triangulation takes it and covers the annulus once.
        let mut keyhole = ring(100, 1.0);
        let hole: Vec<DVec2> = ring(80, 1.0).iter().rev().map(|p| *p * 0.5).collect();
        keyhole.push(keyhole[0]);
        keyhole.extend(hole.iter().copied());
        keyhole.push(hole[0]);
        let d = delaunay(&keyhole).expect("a keyhole is weakly simple");
        assert_eq!(triangulate(&lift(&keyhole)).as_ref(), Some(&d));
        check(&keyhole);
        // The same run along twice the same way (a loop around the annulus' outside twice
        // over) is refused.
        let mut twice = ring(100, 1.0);
        twice.extend(ring(100, 1.0));
        assert_eq!(delaunay(&twice), None);
    }

    /// Exact reference for dyadic inputs: scale to integers and use i128.
    fn orient_ref(a: (i64, i64), b: (i64, i64), c: (i64, i64)) -> i32 {
        let d = (a.0 as i128 - c.0 as i128) * (b.1 as i128 - c.1 as i128)
            - (a.1 as i128 - c.1 as i128) * (b.0 as i128 - c.0 as i128);
        d.signum() as i32
    }

    #[test]
    fn orient2d_exact_on_near_collinear_points() {
        // Points k * 2^-40 for k up to 2^52: exactly representable, but the naive
        // determinant rounds. Compare with the i128 reference.
        let s = (2.0f64).powi(-40);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut disagree_naive = 0;
        for _ in 0..20_000 {
            // Nearly collinear: c = a + t (b - a) + tiny.
            let ax = (rnd() % (1 << 50)) as i64;
            let ay = (rnd() % (1 << 50)) as i64;
            let bx = ax + (rnd() % (1 << 40)) as i64;
            let by = ay + (rnd() % (1 << 40)) as i64;
            let t = (rnd() % 7) as i64 + 2;
            let cx = ax + t * (bx - ax) + (rnd() % 3) as i64 - 1;
            let cy = ay + t * (by - ay) + (rnd() % 3) as i64 - 1;
            let f = |x: i64, y: i64| DVec2::new(x as f64 * s, y as f64 * s);
            let got = orient2d(f(ax, ay), f(bx, by), f(cx, cy)) as i32;
            let want = orient_ref((ax, ay), (bx, by), (cx, cy));
            assert_eq!(got, want, "{ax} {ay} {bx} {by} {cx} {cy}");
            let (a, b, c) = (f(ax, ay), f(bx, by), f(cx, cy));
            let naive = ((a.x - c.x) * (b.y - c.y) - (a.y - c.y) * (b.x - c.x)).signum() as i32;
            if naive != want {
                disagree_naive += 1;
            }
        }
        // The test is only meaningful if the naive formula would get some of these wrong.
        assert!(disagree_naive > 0);
    }
}

#[cfg(test)]
#[path = "triangulate_stress.rs"]
mod stress;
