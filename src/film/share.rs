//! Which part of a render a shard does: its share of every pixel's camera samples, or of
//! the tiles. Every sample keeps the seed it has in the whole render, so shards merged in
//! any grouping give the whole render's film (the film's sums are exact).

use std::ops::Range;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShareBy {
    /// Shard i of n takes samples [⌊i·S/n⌋, ⌊(i+1)·S/n⌋) of a pixel with S samples.
    Samples,
    /// Shard i of n takes the tiles t (row-major) with t mod n = i.
    Tiles,
}

impl ShareBy {
    pub fn name(self) -> &'static str {
        match self {
            ShareBy::Samples => "samples",
            ShareBy::Tiles => "tiles",
        }
    }

    pub fn from_name(s: &str) -> Option<ShareBy> {
        match s {
            "samples" => Some(ShareBy::Samples),
            "tiles" => Some(ShareBy::Tiles),
            _ => None,
        }
    }
}

/// Shard `index` of `count` (0-based), shared by `by`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Share {
    pub by: ShareBy,
    pub index: u32,
    pub count: u32,
}

impl Default for Share {
    fn default() -> Share {
        Share::ALL
    }
}

impl Share {
    /// The whole render.
    pub const ALL: Share = Share {
        by: ShareBy::Samples,
        index: 0,
        count: 1,
    };

    pub fn is_all(&self) -> bool {
        self.count <= 1
    }

    /// The sample indices of a pixel with `samples` samples that this shard renders.
    pub fn samples(&self, samples: u32) -> Range<u32> {
        if self.by != ShareBy::Samples || self.is_all() {
            return 0..samples;
        }
        let cut = |i: u32| ((i as u64 * samples as u64) / self.count as u64) as u32;
        cut(self.index)..cut(self.index + 1)
    }

    /// Whether this shard renders tile `t`.
    pub fn has_tile(&self, t: usize) -> bool {
        self.by != ShareBy::Tiles || self.is_all() || t % self.count as usize == self.index as usize
    }

    /// `samples 2/7`: shared by samples, index 2 (from 0) of 7, as `--shard 2/7` says it.
    pub fn describe(&self) -> String {
        format!("{} {}/{}", self.by.name(), self.index, self.count)
    }

    /// Parses `I/N` (0 ≤ I < N).
    pub fn parse(by: ShareBy, s: &str) -> Option<Share> {
        let (i, n) = s.split_once('/')?;
        let (index, count): (u32, u32) = (i.trim().parse().ok()?, n.trim().parse().ok()?);
        (index < count).then_some(Share { by, index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_shares_cover_every_index_once() {
        for count in [1, 2, 3, 7, 64] {
            for samples in [0, 1, 5, 16, 100, 1024] {
                let mut next = 0;
                for index in 0..count {
                    let r = Share {
                        by: ShareBy::Samples,
                        index,
                        count,
                    }
                    .samples(samples);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, samples);
            }
        }
    }

    #[test]
    fn tile_shares_cover_every_tile_once() {
        for count in [1, 2, 3, 7] {
            for t in 0..50 {
                let owners = (0..count)
                    .filter(|&index| {
                        Share {
                            by: ShareBy::Tiles,
                            index,
                            count,
                        }
                        .has_tile(t)
                    })
                    .count();
                assert_eq!(owners, 1);
            }
        }
    }
}
