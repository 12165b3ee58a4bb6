//! Shadow prediction (thesis 3.5): which of a light's samples were cast as probes and
//! whether each reached the light. The bitsets live in the worker and are reused, so the
//! hot path neither allocates nor clears more than the light's own samples.

#[derive(Default)]
pub struct ProbeSet {
    probe: Vec<u64>,
    visible: Vec<u64>,
}

impl ProbeSet {
    /// Makes room for `samples` samples, all unmarked.
    pub fn reset(&mut self, samples: u32) {
        let words = (samples as usize).div_ceil(64);
        if self.probe.len() < words {
            self.probe.resize(words, 0);
            self.visible.resize(words, 0);
        }
        self.probe[..words].fill(0);
        self.visible[..words].fill(0);
    }

    #[inline]
    pub fn mark(&mut self, k: u32, visible: bool) {
        let (w, b) = ((k / 64) as usize, k % 64);
        self.probe[w] |= 1 << b;
        if visible {
            self.visible[w] |= 1 << b;
        }
    }

    #[inline]
    pub fn is_probe(&self, k: u32) -> bool {
        self.probe[(k / 64) as usize] >> (k % 64) & 1 == 1
    }

    #[inline]
    pub fn visible(&self, k: u32) -> bool {
        self.visible[(k / 64) as usize] >> (k % 64) & 1 == 1
    }
}
