//! The motion mask (thesis 3.6): before rendering, mark the pixels that see a moving
//! object or a point shadowed by one at some shutter time, then dilate by 4 pixels.
//! Unmarked pixels cast a single time sample.

use super::counters::Counters;
use super::world::{HitKind, RenderScene};
use crate::geometry::robust::offset_ray_origin;
use crate::geometry::Ray;
use crate::sampling::warp::ShutterCurve;
use rayon::prelude::*;

/// Rays per pixel spread over the shutter (at the quantiles of the shutter weight).
pub const MASK_TIMES: u32 = 4;
pub const DILATION: i64 = 4;

pub struct MotionMask {
    pub width: u32,
    pub height: u32,
    pub marked: Vec<bool>,
    pub dynamic_pixels: u64,
}

impl MotionMask {
    #[inline]
    pub fn is_marked(&self, x: u32, y: u32) -> bool {
        self.marked[(y * self.width + x) as usize]
    }
}

/// Builds the mask; `counters.mask` receives every ray it cast.
pub fn build(scene: &RenderScene, shutter: &ShutterCurve, counters: &mut Counters) -> MotionMask {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let times: Vec<f32> = (0..MASK_TIMES)
        .map(|k| shutter.sample((k as f32 + 0.5) / MASK_TIMES as f32))
        .collect();
    // Steps 1–3, a row at a time (rows are independent; counts are summed in row order).
    let rows: Vec<(Vec<bool>, u64)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut scratch = crate::accel::QueryScratch::default();
            let mut row = vec![false; w as usize];
            let mut rays = 0u64;
            for x in 0..w {
                let mut mark = false;
                for &t in &times {
                    let ray = scene
                        .camera
                        .ray(x as f32 + 0.5, y as f32 + 0.5, [0.0, 0.0], t);
                    rays += 1;
                    let Some(hit) = scene.intersect(&ray, false, &mut scratch) else {
                        continue;
                    };
                    if matches!(hit.kind, HitKind::Dynamic(_)) {
                        mark = true;
                        break;
                    }
                    // Step 3: is the visible point shadowed by a moving object at this time?
                    let it = scene.interaction(&hit, &ray);
                    let ng = if ray.d.dot(it.ng) < 0.0 {
                        it.ng
                    } else {
                        -it.ng
                    };
                    for light in &scene.lights {
                        let lp = light.at(t).centre();
                        let l = lp - it.p;
                        if l.dot(ng) <= 0.0 {
                            continue;
                        }
                        let o = offset_ray_origin(it.p, it.err, ng, l);
                        let sray = Ray::new(o, lp - o, t);
                        rays += 1;
                        if scene.occluded_by_dynamic(&sray, 1.0, &mut scratch) {
                            mark = true;
                            break;
                        }
                    }
                    if mark {
                        break;
                    }
                }
                row[x as usize] = mark;
            }
            (row, rays)
        })
        .collect();
    let mut raw = Vec::with_capacity((w * h) as usize);
    for (row, rays) in rows {
        raw.extend(row);
        counters.mask += rays;
    }
    // Step 4: dilate by 4 pixels (every pixel within Chebyshev distance 4 of a mark).
    let marked = dilate(&raw, w, h, DILATION);
    let dynamic_pixels = marked.iter().filter(|&&m| m).count() as u64;
    MotionMask {
        width: w,
        height: h,
        marked,
        dynamic_pixels,
    }
}

/// Separable square dilation.
pub fn dilate(m: &[bool], w: u32, h: u32, r: i64) -> Vec<bool> {
    let (w, h) = (w as i64, h as i64);
    let mut tmp = vec![false; m.len()];
    for y in 0..h {
        for x in 0..w {
            let lo = (x - r).max(0);
            let hi = (x + r).min(w - 1);
            tmp[(y * w + x) as usize] = (lo..=hi).any(|xx| m[(y * w + xx) as usize]);
        }
    }
    let mut out = vec![false; m.len()];
    for y in 0..h {
        for x in 0..w {
            let lo = (y - r).max(0);
            let hi = (y + r).min(h - 1);
            out[(y * w + x) as usize] = (lo..=hi).any(|yy| tmp[(yy * w + x) as usize]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_grows_by_four_in_every_direction() {
        let (w, h) = (20u32, 20u32);
        let mut m = vec![false; 400];
        m[10 * 20 + 10] = true;
        let d = dilate(&m, w, h, 4);
        assert_eq!(d.iter().filter(|&&b| b).count(), 81);
        assert!(d[6 * 20 + 6] && d[14 * 20 + 14] && !d[5 * 20 + 10] && !d[10 * 20 + 15]);
    }
}
