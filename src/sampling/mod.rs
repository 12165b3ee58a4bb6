//! Samplers and sample warps. Every number comes from (pattern key, index, dimension):
//! a pattern is the set of `n` points one effect uses at one place (a pixel's lens samples,
//! a shading point's light samples), keyed by a hash of seed, pixel, sample and path, so
//! images never depend on thread count or tile order.

pub mod sobol;
pub mod warp;

/// How the sample points of every effect are drawn (the `Render` element's `sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    Random,
    Stratified,
    Sobol,
}

impl SamplerKind {
    pub const NAMES: [&'static str; 3] = ["random", "stratified", "sobol"];

    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Random => "random",
            SamplerKind::Stratified => "stratified",
            SamplerKind::Sobol => "sobol",
        }
    }
}

/// Uniform numbers in [0, 1) (24 bits) from a 64-bit LCG (Knuth's MMIX constants): many
/// cheap, repeatable random values for tests.
#[cfg(test)]
pub(crate) fn test_uniforms(seed: u64) -> impl FnMut() -> f32 {
    let mut h = seed;
    move || {
        h = h
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (h >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A 64-bit mixer (splitmix64 finaliser).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a key and one more word.
#[inline]
pub fn hash2(a: u64, b: u64) -> u64 {
    mix64(a ^ mix64(b.wrapping_add(0x9E37_79B9_7F4A_7C15)))
}

/// Uniform in [0, 1) from a hash (24 bits, exactly representable in f32).
#[inline]
pub fn unit(h: u64) -> f32 {
    // Through u32: the 24 bits convert in one instruction (a u64 takes a branchy sequence
    // on x86-64), to the same value.
    (h >> 40) as u32 as f32 * (1.0 / (1u64 << 24) as f32)
}

/// A pseudorandom permutation of 0..n (cycle-walking a bijective hash on the next power
/// of two; Kensler 2013), so strata can be shuffled without storing them.
#[inline]
pub fn permute(i: u32, n: u32, seed: u64) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut mask = n - 1;
    mask |= mask >> 1;
    mask |= mask >> 2;
    mask |= mask >> 4;
    mask |= mask >> 8;
    mask |= mask >> 16;
    let s = seed as u32;
    let mut x = i;
    loop {
        x ^= s;
        x = x.wrapping_mul(0xe170_893d);
        x ^= s >> 16;
        x ^= (x & mask) >> 4;
        x ^= s >> 8;
        x = x.wrapping_mul(0x0929_eb3f);
        x ^= s >> 23;
        x ^= (x & mask) >> 1;
        x = x.wrapping_mul(1 | s >> 27);
        x = x.wrapping_mul(0x6935_fa69);
        x ^= (x & mask) >> 11;
        x = x.wrapping_mul(0x74dc_b303);
        x ^= (x & mask) >> 2;
        x = x.wrapping_mul(0x9e50_1cc3);
        x ^= (x & mask) >> 2;
        x = x.wrapping_mul(0xc860_a3df);
        x &= mask;
        x ^= x >> 5;
        if x < n {
            return x;
        }
    }
}

/// The `n` points of one effect at one place.
#[derive(Clone, Copy, Debug)]
pub struct Pattern {
    pub kind: SamplerKind,
    pub key: u64,
    pub n: u32,
    /// Columns of the 2-D stratification grid (1: Latin hypercube instead).
    cols: u32,
}

impl Pattern {
    pub fn new(kind: SamplerKind, key: u64, n: u32) -> Self {
        let n = n.max(1);
        let cols = if kind == SamplerKind::Stratified {
            grid_columns(n)
        } else {
            1
        };
        Pattern { kind, key, n, cols }
    }

    #[inline]
    fn random(&self, i: u32, dim: u32) -> f32 {
        unit(mix64(
            self.key ^ ((i as u64) << 16 | dim as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        ))
    }

    /// Coordinate `dim` of point `i`, in [0, 1). With `stratified`, each dimension is
    /// stratified on its own with the strata shuffled per dimension (Cook 1986).
    #[inline]
    pub fn get1(&self, i: u32, dim: u32) -> f32 {
        match self.kind {
            SamplerKind::Random => self.random(i, dim),
            SamplerKind::Stratified => {
                let stratum = permute(i, self.n, hash2(self.key, 0x5157 + dim as u64));
                ((stratum as f32 + self.random(i, dim)) / self.n as f32).min(ONE_MINUS_EPS)
            }
            SamplerKind::Sobol => {
                if i < 1 << 16 && dim < 256 {
                    sobol::sample(i, dim, self.sobol_seed())
                } else {
                    self.random(i, dim)
                }
            }
        }
    }

    /// Dimensions `dim`, `dim+1` of point `i` as one 2-D point. `stratified` uses a jittered
    /// grid of a×b cells with a·b = n and a, b as close as n allows (cells in row-major
    /// order, so evenly spaced indices are spread over the square), and Latin-hypercube
    /// strata when n has no such factorisation (aspect above 4, e.g. primes).
    #[inline]
    pub fn get2(&self, i: u32, dim: u32) -> [f32; 2] {
        match self.kind {
            SamplerKind::Stratified => {
                let a = self.cols;
                if a > 1 {
                    let cell = (i % a, i / a);
                    self.in_cell(i, dim, cell, (a as f32, (self.n / a) as f32))
                } else {
                    [self.get1(i, dim), self.get1(i, dim + 1)]
                }
            }
            SamplerKind::Sobol if i < 1 << 16 && dim < 255 && dim.is_multiple_of(2) => {
                // One SIMD evaluation of the four dimensions around the pair (same values
                // as `get1`, about a quarter of the cost of two scalar ones).
                let q = sobol::sample_4d(i, dim / 4, self.sobol_seed());
                let k = (dim % 4) as usize;
                [q[k], q[k + 1]]
            }
            _ => [self.get1(i, dim), self.get1(i, dim + 1)],
        }
    }

    /// `get2(start + k, dim)` into `(xs[k], ys[k])` for every k below `xs.len()` (which
    /// `ys` must match), the stratified grid's cells walked in order instead of divided out
    /// point by point.
    #[inline]
    pub fn fill2(&self, start: u32, dim: u32, xs: &mut [f32], ys: &mut [f32]) {
        let ys = &mut ys[..xs.len()];
        if self.kind != SamplerKind::Stratified || self.cols <= 1 {
            for (k, (x, y)) in xs.iter_mut().zip(ys.iter_mut()).enumerate() {
                [*x, *y] = self.get2(start + k as u32, dim);
            }
            return;
        }
        let a = self.cols;
        let grid = (a as f32, (self.n / a) as f32);
        let (mut cx, mut cy) = (start % a, start / a);
        for (k, (x, y)) in xs.iter_mut().zip(ys.iter_mut()).enumerate() {
            [*x, *y] = self.in_cell(start + k as u32, dim, (cx, cy), grid);
            cx += 1;
            if cx == a {
                (cx, cy) = (0, cy + 1);
            }
        }
    }

    /// Stratified point `i` (dimensions `dim`, `dim + 1`), jittered in its cell `(cx, cy)`
    /// of the grid of `(columns, rows)`.
    #[inline]
    fn in_cell(
        &self,
        i: u32,
        dim: u32,
        (cx, cy): (u32, u32),
        (cols, rows): (f32, f32),
    ) -> [f32; 2] {
        [
            ((cx as f32 + self.random(i, dim)) / cols).min(ONE_MINUS_EPS),
            ((cy as f32 + self.random(i, dim + 1)) / rows).min(ONE_MINUS_EPS),
        ]
    }

    /// Dimensions `4·set .. 4·set + 3` of point `i` (Sobol: one SIMD evaluation).
    #[inline]
    pub fn get4(&self, i: u32, set: u32) -> [f32; 4] {
        match self.kind {
            SamplerKind::Sobol if i < 1 << 16 && set < 64 => {
                sobol::sample_4d(i, set, self.sobol_seed())
            }
            _ => {
                let d = 4 * set;
                [
                    self.get1(i, d),
                    self.get1(i, d + 1),
                    self.get1(i, d + 2),
                    self.get1(i, d + 3),
                ]
            }
        }
    }

    #[inline]
    fn sobol_seed(&self) -> u32 {
        self.key as u32 ^ (self.key >> 32) as u32
    }

    /// `p` distinct indices out of `n` whose points are spread over the square, into `out`
    /// (shadow prediction's probes): the first `p` of a Sobol sequence (a net); for the
    /// stratified grid, cells chosen by a Hammersley set, column by (k + ½)/p and row by
    /// the radical inverse of k, so that the probes cover rows and columns alike (evenly
    /// spaced indices of a 4×4 grid all fell in one column: an edge along the columns hid
    /// all of them or none); for Latin-hypercube strata, the samples whose first
    /// coordinate falls in evenly spaced strata; for independent samples any `p` will do.
    pub fn spread_indices(&self, p: u32, out: &mut Vec<u32>) {
        out.clear();
        let (n, p) = (self.n, p.clamp(1, self.n));
        match self.kind {
            SamplerKind::Sobol => out.extend(0..p),
            SamplerKind::Random => {
                out.extend((0..p).map(|k| ((k as u64 * n as u64 + n as u64 / 2) / p as u64) as u32))
            }
            SamplerKind::Stratified if self.cols > 1 => {
                let (a, b) = (self.cols, n / self.cols);
                for k in 0..p {
                    let cx = ((2 * k + 1) as u64 * a as u64 / (2 * p as u64)) as u32;
                    let cy = (radical_inverse(k) * b as f64) as u32;
                    let mut idx = cy.min(b - 1) * a + cx.min(a - 1);
                    // Two probes may ask for one cell when p > a or p > b: take the next free.
                    while out.contains(&idx) {
                        idx = (idx + 1) % n;
                    }
                    out.push(idx);
                }
            }
            SamplerKind::Stratified => {
                // Sample i's first coordinate lies in stratum permute(i): keep the samples
                // whose stratum is one of p evenly spaced ones.
                // (Stratum s is the k-th of them when (2k + 1)·n / 2p falls in [s, s + 1).)
                let key = hash2(self.key, 0x5157);
                let (n64, p64) = (n as u64, p as u64);
                for i in 0..n {
                    let s = permute(i, n, key) as u64;
                    let lo = 2 * p64 * s;
                    let k = if lo <= n64 {
                        0
                    } else {
                        (lo - n64).div_ceil(2 * n64)
                    };
                    if k < p64 && (2 * k + 1) * n64 < 2 * p64 * (s + 1) {
                        out.push(i);
                    }
                }
            }
        }
    }
}

/// Columns of the most nearly square a×b = n grid with b/a ≤ 4, or 1 if there is none.
#[inline]
pub fn grid_columns(n: u32) -> u32 {
    let mut a = (n as f64).sqrt() as u32;
    while a > 1 {
        if n.is_multiple_of(a) {
            return if n / a <= 4 * a { a } else { 1 };
        }
        a -= 1;
    }
    1
}

/// Van der Corput's radical inverse of `k` in base 2, in [0, 1).
#[inline]
pub fn radical_inverse(k: u32) -> f64 {
    k.reverse_bits() as f64 / 4_294_967_296.0
}

/// Largest f32 below 1.
pub const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_is_the_top_24_bits_over_two_to_the_24() {
        let mut h = 1u64;
        for k in 0..100_000u64 {
            h = mix64(h ^ k);
            let exact = (h >> 40) as f64 / (1u64 << 24) as f64;
            assert_eq!(unit(h) as f64, exact, "{h:x}");
        }
        assert_eq!(unit(0), 0.0);
        assert_eq!(unit(u64::MAX) as f64, 1.0 - 1.0 / (1u64 << 24) as f64);
    }

    #[test]
    fn fill2_is_get2_point_by_point() {
        for kind in [
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ] {
            for n in [1, 2, 7, 9, 12, 48, 64, 97] {
                let p = Pattern::new(kind, 0x1234_5678 + n as u64, n);
                // Indices stay below n (a Latin hypercube's are defined there only).
                for start in [0, 1, 5, n.saturating_sub(3)]
                    .into_iter()
                    .filter(|&s| s < n)
                {
                    let (mut xs, mut ys) = (vec![0.0; (n - start) as usize], vec![0.0; 99]);
                    p.fill2(start, 2, &mut xs, &mut ys);
                    for (k, (&x, &y)) in xs.iter().zip(&ys).enumerate() {
                        let want = p.get2(start + k as u32, 2);
                        assert_eq!(
                            [x, y].map(f32::to_bits),
                            want.map(f32::to_bits),
                            "{kind:?} n={n} i={}",
                            start + k as u32
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn permute_is_a_permutation() {
        for n in [1u32, 2, 3, 7, 16, 17, 100, 1000] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let p = permute(i, n, 12345);
                assert!(p < n);
                assert!(!seen[p as usize], "n={n}");
                seen[p as usize] = true;
            }
        }
    }

    #[test]
    fn stratified_1d_has_one_point_per_stratum() {
        for n in [5u32, 16, 33] {
            let p = Pattern::new(SamplerKind::Stratified, 99, n);
            let mut seen = vec![0; n as usize];
            for i in 0..n {
                let u = p.get1(i, 3);
                assert!((0.0..1.0).contains(&u));
                seen[(u * n as f32) as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
        }
    }

    /// The two jitters of a stratified 2-D point: across many patterns their positions in
    /// the cell are uniform and independent (means, correlation and a 4×4
    /// histogram's chi-square, each bounded at about 4 standard deviations).
    #[test]
    fn stratified_jitters_are_uniform_and_independent() {
        let (mut sx, mut sy, mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut hist = [0u32; 16];
        let mut n = 0.0;
        for key in 0..20_000u64 {
            let p = Pattern::new(SamplerKind::Stratified, mix64(key), 9);
            for i in 0..9 {
                let [u, v] = p.get2(i, 2);
                let (fx, fy) = ((u * 3.0).fract() as f64, (v * 3.0).fract() as f64);
                sx += fx;
                sy += fy;
                sxy += fx * fy;
                sxx += fx * fx;
                syy += fy * fy;
                hist[(fx * 4.0) as usize * 4 + (fy * 4.0) as usize] += 1;
                n += 1.0;
            }
        }
        let (mx, my) = (sx / n, sy / n);
        let sd_mean = (1.0 / 12.0 / n).sqrt();
        assert!((mx - 0.5).abs() < 4.0 * sd_mean && (my - 0.5).abs() < 4.0 * sd_mean);
        let cov = sxy / n - mx * my;
        let r = cov / ((sxx / n - mx * mx) * (syy / n - my * my)).sqrt();
        assert!(r.abs() < 4.0 / n.sqrt(), "correlation {r}");
        let expected = n / 16.0;
        let chi2: f64 = hist
            .iter()
            .map(|&c| (c as f64 - expected).powi(2) / expected)
            .sum();
        // 15 degrees of freedom: mean 15, sd 5.5.
        assert!(chi2 < 15.0 + 4.0 * 30f64.sqrt(), "chi-square {chi2}");
    }

    #[test]
    fn stratified_2d_square_fills_every_cell() {
        let p = Pattern::new(SamplerKind::Stratified, 5, 49);
        let mut seen = [0; 49];
        for i in 0..49 {
            let [x, y] = p.get2(i, 0);
            seen[(y * 7.0) as usize * 7 + (x * 7.0) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c == 1));
    }

    #[test]
    fn rectangular_grids_fill_every_cell() {
        assert_eq!(grid_columns(48), 6);
        assert_eq!(grid_columns(32), 4);
        assert_eq!(grid_columns(7), 1);
        assert_eq!(grid_columns(2), 1);
        let p = Pattern::new(SamplerKind::Stratified, 5, 48);
        let mut seen = [0; 48];
        for i in 0..48 {
            let [x, y] = p.get2(i, 0);
            seen[(y * 8.0) as usize * 6 + (x * 6.0) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c == 1));
    }

    #[test]
    fn sobol_is_in_unit_interval_and_deterministic() {
        let p = Pattern::new(SamplerKind::Sobol, 77, 64);
        for i in 0..64 {
            let a = p.get2(i, 0);
            assert_eq!(a, p.get2(i, 0));
            assert!(a.iter().all(|v| (0.0..1.0).contains(v)));
        }
    }

    #[test]
    fn sobol_pairs_and_quads_equal_single_dimensions() {
        let p = Pattern::new(SamplerKind::Sobol, 0xDEAD_BEEF_1234, 256);
        for i in [0u32, 1, 7, 255, 65535] {
            for d in (0..12).step_by(2) {
                assert_eq!(p.get2(i, d), [p.get1(i, d), p.get1(i, d + 1)]);
            }
            for set in 0..3 {
                let q = p.get4(i, set);
                for (k, v) in q.iter().enumerate() {
                    assert_eq!(*v, p.get1(i, 4 * set + k as u32));
                }
            }
        }
        // Beyond the sequence's 2^16 points both fall back to hashing, still in agreement.
        assert_eq!(p.get2(1 << 16, 0), [p.get1(1 << 16, 0), p.get1(1 << 16, 1)]);
    }

    #[test]
    fn spread_indices_are_distinct() {
        let mut idx = Vec::new();
        for kind in [
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ] {
            for (n, p) in [
                (48u32, 24u32),
                (48, 6),
                (9, 9),
                (32, 1),
                (5, 4),
                (16, 12),
                (7, 3),
            ] {
                let pat = Pattern::new(kind, 1, n);
                pat.spread_indices(p, &mut idx);
                let mut u = idx.clone();
                u.sort();
                u.dedup();
                assert_eq!(u.len(), p as usize, "{kind:?} {n} {p}");
                assert!(idx.iter().all(|&i| i < n));
            }
        }
    }

    #[test]
    fn stratified_probes_cover_rows_and_columns() {
        // In a 4×4 grid, 4 probes take one cell of every row and every column, 8 take two;
        // in the 6×8 grid of 48 samples, 8 probes take one row each and one or two columns.
        let mut idx = Vec::new();
        for (n, p) in [(16u32, 4u32), (16, 8), (48, 8), (48, 24), (48, 12)] {
            let pat = Pattern::new(SamplerKind::Stratified, 9, n);
            pat.spread_indices(p, &mut idx);
            let a = grid_columns(n);
            let (cols, rows) = (a as usize, (n / a) as usize);
            let mut in_col = vec![0usize; cols];
            let mut in_row = vec![0usize; rows];
            for &i in &idx {
                in_col[(i % a) as usize] += 1;
                in_row[(i / a) as usize] += 1;
            }
            for counts in [&in_col, &in_row] {
                let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
                assert!(hi - lo <= 1, "{n}/{p}: columns {in_col:?}, rows {in_row:?}");
            }
        }
        // Latin-hypercube strata (7 and 5 have no grid): first coordinates evenly spread.
        for (n, p, want) in [(7u32, 3u32, vec![1u32, 3, 5]), (5, 4, vec![0, 1, 3, 4])] {
            let pat = Pattern::new(SamplerKind::Stratified, 9, n);
            pat.spread_indices(p, &mut idx);
            let mut strata: Vec<u32> = idx
                .iter()
                .map(|&i| (pat.get2(i, 0)[0] * n as f32) as u32)
                .collect();
            strata.sort();
            assert_eq!(strata, want);
        }
    }
}
