//! Binned SAH pieces of the BVH builder: boxes in SIMD registers, the references it moves
//! (a box with its primitive's index), the centroids' bins and the partition into sides.

use super::LANES;
use crate::geometry::Aabb;
use glam::{Vec3A, Vec4};

pub(super) const BINS: usize = 32;

/// A box in SIMD registers: the builder unions one per reference and bin, and a 16-byte
/// min and max are loaded and stored whole (a 12-byte `Vec3` is moved in pieces).
#[derive(Clone, Copy)]
pub(super) struct Box3A {
    pub(super) min: Vec3A,
    pub(super) max: Vec3A,
}

impl Box3A {
    pub(super) const EMPTY: Box3A = Box3A {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    #[inline]
    pub(super) fn union(&self, o: &Box3A) -> Box3A {
        Box3A {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline]
    fn grow(&mut self, p: Vec3A) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub(super) fn aabb(&self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }
}

/// One primitive as the builder moves it: its box, with the primitive's index in the
/// fourth lane of the minimum (as bits; no arithmetic reads that lane back).
#[derive(Clone, Copy)]
pub(super) struct Ref {
    lo: Vec4,
    hi: Vec4,
}

impl Ref {
    pub(super) const ZERO: Ref = Ref {
        lo: Vec4::ZERO,
        hi: Vec4::ZERO,
    };

    pub(super) fn new(b: &Aabb, id: u32) -> Ref {
        Ref {
            lo: b.min.extend(f32::from_bits(id)),
            hi: b.max.extend(0.0),
        }
    }

    #[inline]
    pub(super) fn id(&self) -> u32 {
        self.lo.w.to_bits()
    }

    #[inline]
    fn bounds(&self) -> Box3A {
        Box3A {
            min: Vec3A::from_vec4(self.lo),
            max: Vec3A::from_vec4(self.hi),
        }
    }

    #[inline]
    pub(super) fn centroid(&self) -> Vec3A {
        (Vec3A::from_vec4(self.lo) + Vec3A::from_vec4(self.hi)) * 0.5
    }
}

/// The boxes and the centroids' box of a set of references.
#[derive(Clone, Copy)]
pub(super) struct Extent {
    pub(super) bounds: Box3A,
    pub(super) centroids: Box3A,
}

impl Extent {
    pub(super) const EMPTY: Extent = Extent {
        bounds: Box3A::EMPTY,
        centroids: Box3A::EMPTY,
    };

    pub(super) fn of<'a>(refs: impl IntoIterator<Item = &'a Ref>) -> Extent {
        let mut e = Extent::EMPTY;
        for r in refs {
            e.add(r);
        }
        e
    }

    #[inline]
    fn add(&mut self, r: &Ref) {
        self.bounds = self.bounds.union(&r.bounds());
        self.centroids.grow(r.centroid());
    }

    pub(super) fn union(&self, o: &Extent) -> Extent {
        Extent {
            bounds: self.bounds.union(&o.bounds),
            centroids: self.centroids.union(&o.centroids),
        }
    }
}

/// Which bin a centroid falls in, on each axis.
pub(super) struct Binning {
    min: Vec3A,
    /// Bins per unit length; 0 on an axis where every centroid coincides.
    scale: Vec3A,
}

impl Binning {
    pub(super) fn new(cb: &Box3A) -> Binning {
        let ext = cb.max - cb.min;
        let scale = |e: f32| if e > 0.0 { BINS as f32 / e } else { 0.0 };
        Binning {
            min: cb.min,
            scale: Vec3A::new(scale(ext.x), scale(ext.y), scale(ext.z)),
        }
    }

    #[inline]
    fn bins(&self, c: Vec3A) -> [usize; 3] {
        let d = (c - self.min) * self.scale;
        [d.x, d.y, d.z].map(bin_index)
    }

    #[inline]
    fn bin(&self, c: Vec3A, axis: usize) -> usize {
        bin_index((c[axis] - self.min[axis]) * self.scale[axis])
    }
}

/// The bin of a centroid `x` bins from the low end, clamped as a float so that the
/// conversion is the 32-bit one.
#[inline]
fn bin_index(x: f32) -> usize {
    x.clamp(0.0, (BINS - 1) as f32) as i32 as usize
}

/// Counts and boxes of the references in each bin, on each axis.
#[derive(Clone, Copy)]
pub(super) struct Bins {
    count: [[u32; BINS]; 3],
    boxes: [[Box3A; BINS]; 3],
}

impl Bins {
    pub(super) fn of(refs: &[Ref], binning: &Binning) -> Bins {
        let mut bins = Bins {
            count: [[0; BINS]; 3],
            boxes: [[Box3A::EMPTY; BINS]; 3],
        };
        for r in refs {
            let b = r.bounds();
            for (axis, i) in binning.bins(r.centroid()).into_iter().enumerate() {
                bins.count[axis][i] += 1;
                bins.boxes[axis][i] = bins.boxes[axis][i].union(&b);
            }
        }
        bins
    }

    pub(super) fn merge(mut self, o: &Bins) -> Bins {
        for axis in 0..3 {
            for i in 0..BINS {
                self.count[axis][i] += o.count[axis][i];
                self.boxes[axis][i] = self.boxes[axis][i].union(&o.boxes[axis][i]);
            }
        }
        self
    }

    /// References of bins below `split` on `axis`.
    pub(super) fn left_of(&self, axis: usize, split: usize) -> usize {
        self.count[axis][..split].iter().map(|&c| c as usize).sum()
    }

    /// The SAH's cheapest split (cost of a side: area × packets of eight) as (axis, first
    /// bin of the right side), or None when no axis separates the centroids.
    pub(super) fn best_split(&self, n: usize, binning: &Binning) -> Option<(usize, usize)> {
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in 0..3 {
            if binning.scale[axis] == 0.0 {
                continue;
            }
            let (counts, boxes) = (&self.count[axis], &self.boxes[axis]);
            // right_cost[i]: cost of bins i.. as one side.
            let mut right_cost = [0.0f32; BINS];
            let (mut acc, mut k) = (Box3A::EMPTY, 0usize);
            for i in (1..BINS).rev() {
                acc = acc.union(&boxes[i]);
                k += counts[i] as usize;
                right_cost[i] = if k > 0 {
                    acc.aabb().surface_area() * k.div_ceil(LANES) as f32
                } else {
                    f32::INFINITY
                };
            }
            let (mut acc, mut k) = (Box3A::EMPTY, 0usize);
            for i in 1..BINS {
                acc = acc.union(&boxes[i - 1]);
                k += counts[i - 1] as usize;
                if k == 0 || k == n {
                    continue;
                }
                let cost = acc.aabb().surface_area() * k.div_ceil(LANES) as f32 + right_cost[i];
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, i));
                }
            }
        }
        best.map(|(_, axis, split)| (axis, split))
    }
}

/// Copies `src` into `left` (bins below `split` on `axis`, in order) and `right` (the
/// others, in order), which must have room for exactly that many; returns their extents.
pub(super) fn partition_into(
    src: &[Ref],
    left: &mut [Ref],
    right: &mut [Ref],
    binning: &Binning,
    axis: usize,
    split: usize,
) -> (Extent, Extent) {
    let (mut l, mut r) = (Extent::EMPTY, Extent::EMPTY);
    let (mut li, mut ri) = (0, 0);
    for x in src {
        if binning.bin(x.centroid(), axis) < split {
            left[li] = *x;
            li += 1;
            l.add(x);
        } else {
            right[ri] = *x;
            ri += 1;
            r.add(x);
        }
    }
    debug_assert!(li == left.len() && ri == right.len());
    (l, r)
}
