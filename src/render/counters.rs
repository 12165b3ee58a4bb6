//! Ray and decision counters, kept per worker and summed at the end (never shared).

use std::ops::AddAssign;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Camera rays (AA × lens × time samples).
    pub primary: u64,
    /// Every shadow ray, probes included.
    pub shadow: u64,
    /// The shadow rays answered without a geometry test: their point's cell of the light's
    /// clear cells (see `ClearCells`), or else its occluder list for the light (see
    /// `Geometry::occluders_in_cone`), was empty. Depends on the structure.
    pub shadow_listed_clear: u64,
    /// Light samples behind the shaded surface: dark without a ray (not in `shadow`).
    pub shadow_facing_away: u64,
    /// Samples of sphere lights that nothing could block, not drawn: their diffuse light
    /// integrated exactly (`Render unblocked="exact"`; not in `shadow`).
    pub light_samples_integrated: u64,
    /// The probes among the shadow rays.
    pub probe: u64,
    pub reflected: u64,
    pub refracted: u64,
    /// Rays cast to build the motion mask (not in `primary`).
    pub mask: u64,
    /// Shadow rays shadow prediction did not cast.
    pub saved: u64,
    /// Shadow-prediction decisions per (shading point, area light); a point whose light
    /// nothing can block (an empty occluder list) decides nothing.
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

    /// The rays that reached a geometry test: all but the shadow rays an empty occluder
    /// list answered (what Mrays/s counts).
    pub fn reached_geometry(&self) -> u64 {
        self.total() - self.shadow_listed_clear
    }

    /// The counters that do not depend on the search structure. An empty occluder list
    /// answers rays (`shadow_listed_clear`) and, with shadow prediction, leaves the point
    /// without probes (a light nothing can block is lit), so what prediction cast, saved
    /// and decided lit varies; the light samples cast or saved (`shadow + saved`) do not,
    /// nor do the shadowed and penumbra decisions (a point with an empty list has neither).
    pub fn structure_independent(mut self) -> Counters {
        self.shadow_listed_clear = 0;
        self.shadow += self.saved;
        (self.probe, self.saved, self.lit) = (0, 0, 0);
        self
    }
}

impl AddAssign for Counters {
    fn add_assign(&mut self, o: Counters) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.shadow_listed_clear += o.shadow_listed_clear;
        self.shadow_facing_away += o.shadow_facing_away;
        self.light_samples_integrated += o.light_samples_integrated;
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
