//! Ray and decision counters, kept per worker and summed at the end (never shared).

use std::ops::AddAssign;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Camera rays (AA × lens × time samples).
    pub primary: u64,
    /// Every shadow ray, probes included.
    pub shadow: u64,
    /// The probes among the shadow rays.
    pub probe: u64,
    pub reflected: u64,
    pub refracted: u64,
    /// Rays cast to build the motion mask (not in `primary`).
    pub mask: u64,
    /// Shadow rays shadow prediction did not cast.
    pub saved: u64,
    /// Shadow-prediction decisions per (shading point, area light).
    pub lit: u64,
    pub shadowed: u64,
    pub penumbra: u64,
    /// Samples whose colour was not finite and was dropped (should stay 0).
    pub invalid: u64,
}

impl Counters {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflected + self.refracted + self.mask
    }
}

impl AddAssign for Counters {
    fn add_assign(&mut self, o: Counters) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.probe += o.probe;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
        self.mask += o.mask;
        self.saved += o.saved;
        self.lit += o.lit;
        self.shadowed += o.shadowed;
        self.penumbra += o.penumbra;
        self.invalid += o.invalid;
    }
}
