//! Four f64 lanes for the packet traversal, in three implementations with one API: `avx`
//! (one AVX register; compiled when the build targets AVX, as the default x86-64-v3 build of
//! `.cargo/config.toml` does), `sse2` (two SSE2 registers; SSE2 is part of the x86_64
//! baseline) and `scalar` (plain arrays, any target). [`V4`] is the best one compiled;
//! chosen at compile time, no runtime detection. Every operation is the lane-wise IEEE
//! operation, with the comparison semantics the single-ray walk uses (`max_sel`, `min_sel`
//! and the negated comparisons keep its NaN behaviour), so a lane computes bit for bit what
//! `walk` computes for that ray, whichever implementation runs. The unit test checks every
//! compiled implementation against the scalar expressions.

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
pub(crate) use avx::V4;
#[cfg(not(target_arch = "x86_64"))]
pub(crate) use scalar::V4;
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
pub(crate) use sse2::V4;

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod avx {
    use std::arch::x86_64::*;

    /// Four f64 lanes in one AVX register.
    #[derive(Clone, Copy)]
    pub(crate) struct V4 {
        y: __m256d,
    }

    // SAFETY (every `unsafe` block of this impl): the build enables AVX (the `cfg`), so the AVX
    // intrinsics are available; the loads and stores read and write the 4 f64s of the array.
    impl V4 {
        #[inline(always)]
        pub(crate) fn new(x: [f64; 4]) -> V4 {
            unsafe {
                V4 {
                    y: _mm256_loadu_pd(x.as_ptr()),
                }
            }
        }
        #[inline(always)]
        pub(crate) fn splat(x: f64) -> V4 {
            unsafe {
                V4 {
                    y: _mm256_set1_pd(x),
                }
            }
        }
        #[inline(always)]
        pub(crate) fn to_array(self) -> [f64; 4] {
            let mut o = [0.0; 4];
            unsafe { _mm256_storeu_pd(o.as_mut_ptr(), self.y) };
            o
        }
        #[inline(always)]
        fn zip(self, o: V4, f: impl Fn(__m256d, __m256d) -> __m256d) -> V4 {
            V4 { y: f(self.y, o.y) }
        }
        #[inline(always)]
        pub(crate) fn sub(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_sub_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn add(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_add_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn mul(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_mul_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn div(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_div_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn abs(self) -> V4 {
            let m = V4::splat(-0.0);
            m.zip(self, |m, x| unsafe { _mm256_andnot_pd(m, x) })
        }
        #[inline(always)]
        pub(crate) fn max_sel(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_max_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn min_sel(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_min_pd(x, y) })
        }
        #[inline(always)]
        fn bits(self) -> u8 {
            unsafe { _mm256_movemask_pd(self.y) as u8 }
        }
        #[inline(always)]
        pub(crate) fn lt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(x, y) })
                .bits()
        }
        #[inline(always)]
        pub(crate) fn gt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(x, y) })
                .bits()
        }
        #[inline(always)]
        pub(crate) fn eq(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(x, y) })
                .bits()
        }
        #[inline(always)]
        pub(crate) fn ge(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(x, y) })
                .bits()
        }
        #[inline(always)]
        pub(crate) fn gt_mask(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(x, y) })
        }
        #[inline(always)]
        pub(crate) fn blend(m: V4, a: V4, b: V4) -> V4 {
            unsafe {
                V4 {
                    y: _mm256_blendv_pd(b.y, a.y, m.y),
                }
            }
        }
        #[inline(always)]
        pub(crate) fn finite_or_zero(self) -> V4 {
            let fin = self.sub(self).zip(V4::splat(0.0), |x, y| unsafe {
                _mm256_cmp_pd::<_CMP_EQ_OQ>(x, y)
            });
            fin.zip(self, |m, x| unsafe { _mm256_and_pd(m, x) })
        }
        #[inline(always)]
        pub(crate) fn not_lt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_NLT_UQ>(x, y) })
                .bits()
        }
        #[inline(always)]
        pub(crate) fn not_gt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm256_cmp_pd::<_CMP_NGT_UQ>(x, y) })
                .bits()
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[cfg_attr(target_feature = "avx", allow(dead_code))]
mod sse2 {
    use std::arch::x86_64::*;

    /// Four f64 lanes in two SSE2 registers.
    #[derive(Clone, Copy)]
    pub(crate) struct V4 {
        a: __m128d,
        b: __m128d,
    }

    impl V4 {
        #[inline(always)]
        pub(crate) fn new(x: [f64; 4]) -> V4 {
            // SAFETY: SSE2 is enabled on every x86_64 target; the loads read the 4 f64s of `x`.
            unsafe {
                V4 {
                    a: _mm_loadu_pd(x.as_ptr()),
                    b: _mm_loadu_pd(x.as_ptr().add(2)),
                }
            }
        }
        #[inline(always)]
        pub(crate) fn splat(x: f64) -> V4 {
            // SAFETY: SSE2 is enabled on every x86_64 target.
            unsafe {
                let s = _mm_set1_pd(x);
                V4 { a: s, b: s }
            }
        }
        #[inline(always)]
        pub(crate) fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            // SAFETY: SSE2 is enabled; the stores write the 4 f64s of `out`.
            unsafe {
                _mm_storeu_pd(out.as_mut_ptr(), self.a);
                _mm_storeu_pd(out.as_mut_ptr().add(2), self.b);
            }
            out
        }
        #[inline(always)]
        fn zip(self, o: V4, f: impl Fn(__m128d, __m128d) -> __m128d) -> V4 {
            V4 {
                a: f(self.a, o.a),
                b: f(self.b, o.b),
            }
        }
        #[inline(always)]
        pub(crate) fn sub(self, o: V4) -> V4 {
            // SAFETY (this and the following): SSE2 is enabled on every x86_64 target.
            self.zip(o, |x, y| unsafe { _mm_sub_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn add(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm_add_pd(x, y) })
        }
        #[inline(always)]
        pub(crate) fn mul(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm_mul_pd(x, y) })
        }
        /// `|x|` (the sign bit cleared).
        #[inline(always)]
        pub(crate) fn abs(self) -> V4 {
            let m = V4::splat(-0.0);
            m.zip(self, |m, x| unsafe { _mm_andnot_pd(m, x) })
        }
        /// Per lane `if self > o { self } else { o }` (maxpd: `o` when either is NaN).
        #[inline(always)]
        pub(crate) fn max_sel(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm_max_pd(x, y) })
        }
        /// Per lane `if self < o { self } else { o }` (minpd: `o` when either is NaN).
        #[inline(always)]
        pub(crate) fn min_sel(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm_min_pd(x, y) })
        }
        #[inline(always)]
        fn bits(self) -> u8 {
            // SAFETY: SSE2 is enabled on every x86_64 target.
            unsafe { (_mm_movemask_pd(self.a) | (_mm_movemask_pd(self.b) << 2)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn div(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm_div_pd(x, y) })
        }
        /// Lane bits of `self < o`.
        #[inline(always)]
        pub(crate) fn lt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm_cmplt_pd(x, y) }).bits()
        }
        /// Lane bits of `self > o`.
        #[inline(always)]
        pub(crate) fn gt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm_cmpgt_pd(x, y) }).bits()
        }
        /// Lane bits of `self == o`.
        #[inline(always)]
        pub(crate) fn eq(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm_cmpeq_pd(x, y) }).bits()
        }
        /// Lane bits of `self >= o`.
        #[inline(always)]
        pub(crate) fn ge(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm_cmpge_pd(x, y) }).bits()
        }
        /// `self > o` as a lane mask for [`V4::blend`].
        #[inline(always)]
        pub(crate) fn gt_mask(self, o: V4) -> V4 {
            self.zip(o, |x, y| unsafe { _mm_cmpgt_pd(x, y) })
        }
        /// Per lane `a` where the mask `m` (of [`V4::gt_mask`]) is set, else `b`.
        #[inline(always)]
        pub(crate) fn blend(m: V4, a: V4, b: V4) -> V4 {
            let x = m.zip(a, |m, a| unsafe { _mm_and_pd(m, a) });
            let y = m.zip(b, |m, b| unsafe { _mm_andnot_pd(m, b) });
            x.zip(y, |x, y| unsafe { _mm_or_pd(x, y) })
        }
        /// The lanes, with the non-finite ones set to +0.
        #[inline(always)]
        pub(crate) fn finite_or_zero(self) -> V4 {
            let fin = self
                .sub(self)
                .zip(V4::splat(0.0), |x, y| unsafe { _mm_cmpeq_pd(x, y) });
            fin.zip(self, |m, x| unsafe { _mm_and_pd(m, x) })
        }
        /// Lane bits of `!(self < o)` (set for NaN).
        #[inline(always)]
        pub(crate) fn not_lt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm_cmpnlt_pd(x, y) }).bits()
        }
        /// Lane bits of `!(self > o)` (set for NaN).
        #[inline(always)]
        pub(crate) fn not_gt(self, o: V4) -> u8 {
            self.zip(o, |x, y| unsafe { _mm_cmpngt_pd(x, y) }).bits()
        }
    }
}

#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
mod scalar {
    /// Four f64 lanes in an array.
    #[derive(Clone, Copy)]
    pub(crate) struct V4 {
        v: [f64; 4],
    }

    impl V4 {
        #[inline(always)]
        pub(crate) fn new(x: [f64; 4]) -> V4 {
            V4 { v: x }
        }
        #[inline(always)]
        pub(crate) fn splat(x: f64) -> V4 {
            V4 { v: [x; 4] }
        }
        #[inline(always)]
        pub(crate) fn to_array(self) -> [f64; 4] {
            self.v
        }
        #[inline(always)]
        fn zip(self, o: V4, f: impl Fn(f64, f64) -> f64) -> V4 {
            V4 {
                v: std::array::from_fn(|i| f(self.v[i], o.v[i])),
            }
        }
        #[inline(always)]
        pub(crate) fn sub(self, o: V4) -> V4 {
            self.zip(o, |x, y| x - y)
        }
        #[inline(always)]
        pub(crate) fn add(self, o: V4) -> V4 {
            self.zip(o, |x, y| x + y)
        }
        #[inline(always)]
        pub(crate) fn mul(self, o: V4) -> V4 {
            self.zip(o, |x, y| x * y)
        }
        #[inline(always)]
        pub(crate) fn abs(self) -> V4 {
            self.zip(self, |x, _| x.abs())
        }
        #[inline(always)]
        pub(crate) fn max_sel(self, o: V4) -> V4 {
            self.zip(o, |x, y| if x > y { x } else { y })
        }
        #[inline(always)]
        pub(crate) fn min_sel(self, o: V4) -> V4 {
            self.zip(o, |x, y| if x < y { x } else { y })
        }
        #[inline(always)]
        pub(crate) fn div(self, o: V4) -> V4 {
            self.zip(o, |x, y| x / y)
        }
        #[inline(always)]
        fn bits_of(self, o: V4, f: impl Fn(f64, f64) -> bool) -> u8 {
            (0..4).fold(0, |m, i| m | ((f(self.v[i], o.v[i]) as u8) << i))
        }
        #[inline(always)]
        pub(crate) fn lt(self, o: V4) -> u8 {
            self.bits_of(o, |x, y| x < y)
        }
        #[inline(always)]
        pub(crate) fn gt(self, o: V4) -> u8 {
            self.bits_of(o, |x, y| x > y)
        }
        #[inline(always)]
        pub(crate) fn eq(self, o: V4) -> u8 {
            self.bits_of(o, |x, y| x == y)
        }
        #[inline(always)]
        pub(crate) fn ge(self, o: V4) -> u8 {
            self.bits_of(o, |x, y| x >= y)
        }
        /// `self > o` as a lane mask (1.0 set, 0.0 clear) for [`V4::blend`].
        #[inline(always)]
        pub(crate) fn gt_mask(self, o: V4) -> V4 {
            self.zip(o, |x, y| if x > y { 1.0 } else { 0.0 })
        }
        #[inline(always)]
        pub(crate) fn blend(m: V4, a: V4, b: V4) -> V4 {
            V4 {
                v: std::array::from_fn(|i| if m.v[i] != 0.0 { a.v[i] } else { b.v[i] }),
            }
        }
        #[inline(always)]
        pub(crate) fn finite_or_zero(self) -> V4 {
            self.zip(self, |x, _| if x.is_finite() { x } else { 0.0 })
        }
        #[inline(always)]
        pub(crate) fn not_lt(self, o: V4) -> u8 {
            self.bits_of(o, |x, y| {
                x.partial_cmp(&y) != Some(std::cmp::Ordering::Less)
            })
        }
        #[inline(always)]
        pub(crate) fn not_gt(self, o: V4) -> u8 {
            self.bits_of(o, |x, y| {
                x.partial_cmp(&y) != Some(std::cmp::Ordering::Greater)
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use std::cmp::Ordering::{Greater, Less};

    /// Every operation of implementation `$m` against the scalar expression it stands for, on
    /// values including NaN, infinities and signed zeros.
    macro_rules! lanes_match_the_scalar_expressions {
        ($name:ident, $m:ident) => {
            #[test]
            fn $name() {
                use super::$m::V4;
                let vals = [
                    0.0,
                    -0.0,
                    1.5,
                    -2.25,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NAN,
                    1e-310,
                    -7.0e300,
                ];
                let same =
                    |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
                for (n, &x0) in vals.iter().enumerate() {
                    let x = [x0, vals[(n + 1) % 9], vals[(n + 4) % 9], vals[(n + 7) % 9]];
                    for &y0 in &vals {
                        let y = [y0, vals[(n + 2) % 9], vals[(n + 5) % 9], x0];
                        let (vx, vy) = (V4::new(x), V4::new(y));
                        let s = vx.sub(vy).to_array();
                        let a = vx.add(vy).to_array();
                        let m = vx.mul(vy).to_array();
                        let ab = vx.abs().to_array();
                        let mx = vx.max_sel(vy).to_array();
                        let mn = vx.min_sel(vy).to_array();
                        let (nl, ng) = (vx.not_lt(vy), vx.not_gt(vy));
                        let (l, g, e) = (vx.lt(vy), vx.gt(vy), vx.eq(vy));
                        let ge = vx.ge(vy);
                        let fz = vx.finite_or_zero().to_array();
                        let bl = V4::blend(vx.gt_mask(vy), vx, vy).to_array();
                        let dv = vx.div(vy).to_array();
                        for i in 0..4 {
                            let (p, q) = (x[i], y[i]);
                            assert!(same(s[i], p - q) && same(a[i], p + q) && same(m[i], p * q));
                            assert!(same(ab[i], p.abs()));
                            assert!(same(mx[i], if p > q { p } else { q }), "max {p} {q}");
                            assert!(same(mn[i], if p < q { p } else { q }), "min {p} {q}");
                            assert_eq!(nl >> i & 1 == 1, p.partial_cmp(&q) != Some(Less));
                            assert_eq!(l >> i & 1 == 1, p < q);
                            assert_eq!(g >> i & 1 == 1, p > q);
                            assert_eq!(e >> i & 1 == 1, p == q);
                            assert_eq!(ge >> i & 1 == 1, p >= q);
                            assert!(same(fz[i], if p.is_finite() { p } else { 0.0 }));
                            assert!(same(bl[i], if p > q { p } else { q }));
                            assert!(same(dv[i], p / q));
                            assert_eq!(ng >> i & 1 == 1, p.partial_cmp(&q) != Some(Greater));
                        }
                        assert!(V4::splat(x0).to_array().iter().all(|&v| same(v, x0)));
                    }
                }
            }
        };
    }

    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    lanes_match_the_scalar_expressions!(avx_lanes_match_the_scalar_expressions, avx);
    #[cfg(target_arch = "x86_64")]
    lanes_match_the_scalar_expressions!(sse2_lanes_match_the_scalar_expressions, sse2);
    lanes_match_the_scalar_expressions!(scalar_lanes_match_the_scalar_expressions, scalar);
}
