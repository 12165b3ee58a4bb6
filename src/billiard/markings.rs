//! The markings of numbered pool balls, as textures for the exported scenes: balls 1–8
//! are solids (their colour, a white disc with the number on two opposite sides), 9–15
//! stripes (white, a band of their colour round the equator, the discs on the band). A
//! ball whose id is not such a number stays plain, as the thesis's balls are. A marked
//! ball shows its rolling, which the motion keys carry, in a still and in motion blur.

use super::layouts::CUE;
use super::Ball;
use crate::scene::{SceneDesc, TextureDesc, TextureImage};
use glam::DVec3;
use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Texels of a ball's texture: longitude across, pole to pole down (the sphere's (u, v)).
pub const TEXTURE_SIZE: (u32, u32) = (512, 256);

/// Angular radius of a number disc (a 25 mm disc on a 57 mm ball).
const DISC: f64 = 26.0 * PI / 180.0;
/// Half the stripe's width, as the sine of its latitude.
const STRIPE: f64 = 0.5;
/// The text's height, in units of the disc's tangent plane (sine of the angle from its
/// centre); a digit is 0.6 of it wide, digits a fifth of it apart.
const TEXT_HEIGHT: f64 = 0.45;
/// Half a stroke's width, in units of the text's height.
const STROKE: f64 = 0.1;
/// Subsamples per texel along each axis, so that edges are smooth.
const SUBSAMPLES: u32 = 3;

/// A digit's pen strokes, in units of the text's height: x across (0 to 0.6), y up (0
/// to 1), the centre lines kept a half stroke inside that box.
#[derive(Clone, Copy, Debug)]
enum Stroke {
    Line([f64; 2], [f64; 2]),
    /// Centre, radius, and the angles (degrees, counter-clockwise from +x) it runs
    /// between, the first below the second.
    Arc([f64; 2], f64, f64, f64),
}

/// Digits 0–9 as strokes of a plain sans-serif hand.
fn strokes(digit: u32) -> &'static [Stroke] {
    use Stroke::{Arc, Line};
    match digit {
        0 => &[
            Arc([0.3, 0.7], 0.2, 0.0, 180.0),
            Arc([0.3, 0.3], 0.2, 180.0, 360.0),
            Line([0.1, 0.3], [0.1, 0.7]),
            Line([0.5, 0.3], [0.5, 0.7]),
        ],
        1 => &[
            Line([0.32, 0.1], [0.32, 0.9]),
            Line([0.32, 0.9], [0.14, 0.74]),
        ],
        2 => &[
            Arc([0.3, 0.7], 0.2, -35.0, 160.0),
            Line([0.464, 0.585], [0.1, 0.1]),
            Line([0.1, 0.1], [0.5, 0.1]),
        ],
        3 => &[
            Arc([0.3, 0.705], 0.195, -90.0, 150.0),
            Arc([0.3, 0.305], 0.205, -150.0, 90.0),
        ],
        4 => &[
            Line([0.42, 0.1], [0.42, 0.9]),
            Line([0.42, 0.9], [0.1, 0.36]),
            Line([0.1, 0.36], [0.5, 0.36]),
        ],
        5 => &[
            Line([0.48, 0.9], [0.14, 0.9]),
            Line([0.14, 0.9], [0.12, 0.56]),
            Arc([0.29, 0.32], 0.21, -150.0, 125.0),
        ],
        6 => &[
            Arc([0.3, 0.3], 0.2, 0.0, 360.0),
            Line([0.1, 0.3], [0.1, 0.45]),
            Arc([0.5, 0.45], 0.4, 100.0, 180.0),
        ],
        7 => &[Line([0.1, 0.9], [0.5, 0.9]), Line([0.5, 0.9], [0.2, 0.1])],
        8 => &[
            Arc([0.3, 0.72], 0.18, 0.0, 360.0),
            Arc([0.3, 0.3], 0.2, 0.0, 360.0),
        ],
        _ => &[
            Arc([0.3, 0.7], 0.2, 0.0, 360.0),
            Line([0.5, 0.7], [0.5, 0.55]),
            Arc([0.1, 0.55], 0.4, 280.0, 360.0),
        ],
    }
}

/// Whether `p` lies within half a stroke of a stroke's centre line.
fn covers(stroke: Stroke, [x, y]: [f64; 2]) -> bool {
    match stroke {
        Stroke::Line([ax, ay], [bx, by]) => {
            let (dx, dy) = (bx - ax, by - ay);
            let k = (((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            (x - ax - k * dx).hypot(y - ay - k * dy) < STROKE
        }
        Stroke::Arc([cx, cy], r, from, to) => {
            let (dx, dy) = (x - cx, y - cy);
            // No point of the arc is nearer than the circle: most points end here,
            // before the angle is taken.
            if (dx.hypot(dy) - r).abs() >= STROKE {
                return false;
            }
            // The point's angle taken into [from, from + 360).
            let a = from + (dy.atan2(dx).to_degrees() - from).rem_euclid(360.0);
            let near_end = |deg: f64| {
                let t = deg.to_radians();
                (x - cx - r * t.cos()).hypot(y - cy - r * t.sin()) < STROKE
            };
            a <= to || near_end(from) || near_end(to)
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Solid,
    Stripe,
}

/// The number and kind of a ball that carries markings: ids "1" to "15".
pub fn marking(id: &str) -> Option<(u32, Kind)> {
    let n: u32 = id.parse().ok().filter(|n| (1..=15).contains(n))?;
    // Only the plain spelling: "07" or "+7" name other balls.
    (n.to_string() == id).then_some((n, if n <= 8 { Kind::Solid } else { Kind::Stripe }))
}

/// The texture's file name, beside the scene that uses it.
pub fn texture_file(id: &str) -> Option<String> {
    marking(id).map(|(n, _)| format!("billiard-ball-{n}.png"))
}

/// Whether the number's glyphs cover the point (s, t) of the disc's tangent plane
/// (s to the right, t up, seen from outside the ball).
fn glyph_covers(n: u32, s: f64, t: f64) -> bool {
    // Balls are numbered up to 15: one digit or two.
    let digits = if n >= 10 {
        ([n / 10 % 10, n % 10], 2)
    } else {
        ([n, 0], 1)
    };
    let (advance, width) = (0.8, 0.6);
    let total = advance * (digits.1 - 1) as f64 + width;
    // In units of the text's height, from the text box's lower left corner.
    let (x, y) = (s / TEXT_HEIGHT + 0.5 * total, t / TEXT_HEIGHT + 0.5);
    if !(0.0..=total).contains(&x) || !(0.0..=1.0).contains(&y) {
        return false;
    }
    let k = ((x / advance) as usize).min(digits.1 - 1);
    let p = [x - advance * k as f64, y];
    strokes(digits.0[k]).iter().any(|&st| covers(st, p))
}

/// The ball's colour in unit direction `d` of its own frame (y its pole).
fn paint(n: u32, kind: Kind, color: [f64; 3], d: DVec3) -> [f64; 3] {
    for side in [1.0, -1.0] {
        // The disc centred on ±x, read from outside: right is ∓z, up is y.
        if d.x * side > DISC.cos() {
            let (s, t) = (-side * d.z, d.y);
            return if glyph_covers(n, s, t) {
                [0.02, 0.02, 0.02]
            } else {
                CUE
            };
        }
    }
    match kind {
        Kind::Solid => color,
        Kind::Stripe if d.y.abs() < STRIPE => color,
        Kind::Stripe => CUE,
    }
}

/// The texture of a marked ball (8-bit, linear values as the format reads them), its
/// rows made on the current rayon pool (a rack's fifteen take 0.15 s on one thread).
pub fn texture(id: &str, color: [f64; 3]) -> Option<image::RgbImage> {
    use rayon::prelude::*;
    let (n, kind) = marking(id)?;
    let (w, h) = TEXTURE_SIZE;
    let mut bytes = vec![0u8; (w * h * 3) as usize];
    bytes
        .par_chunks_mut((w * 3) as usize)
        .enumerate()
        .for_each(|(j, row)| texture_row(n, kind, color, j as u32, row));
    image::RgbImage::from_raw(w, h, bytes)
}

/// Row `j` of a marked ball's texture, each texel the mean of its subsamples.
fn texture_row(n: u32, kind: Kind, color: [f64; 3], j: u32, row: &mut [u8]) {
    let (w, h) = TEXTURE_SIZE;
    let k = SUBSAMPLES;
    for (i, px) in row.chunks_exact_mut(3).enumerate() {
        let mut sum = [0.0; 3];
        for a in 0..k {
            for b in 0..k {
                let u = (i as f64 + (a as f64 + 0.5) / k as f64) / w as f64;
                // Row 0 is v = 1 (the renderer's lookup turns v up).
                let v = 1.0 - (j as f64 + (b as f64 + 0.5) / k as f64) / h as f64;
                // The inverse of the sphere's (u, v): u = ½ + atan2(z, x)/τ, v = acos(y)/π.
                let (phi, theta) = ((u - 0.5) * TAU, v * PI);
                let d = DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                let c = paint(n, kind, color, d);
                for (s, c) in sum.iter_mut().zip(c) {
                    *s += c;
                }
            }
        }
        let byte = |c: f64| (c / (k * k) as f64 * 255.0).round().clamp(0.0, 255.0) as u8;
        px.copy_from_slice(&sum.map(byte));
    }
}

/// The marked balls' textures by file name, to be written beside a scene.
pub type TextureFiles = Vec<(String, Arc<image::RgbImage>)>;

/// Writes textures into `dir` (atomically; a file that already holds the same image is
/// left alone). Returns the files written.
pub fn write_textures(dir: &Path, files: &TextureFiles) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    for (name, img) in files {
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| format!("{name}: {e}"))?;
        let path = dir.join(name);
        if std::fs::read(&path).is_ok_and(|old| old == png) {
            continue;
        }
        crate::film::output::write_atomic(&path, &png)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Ball textures made once and kept (a preview re-exports its moment on every change).
#[derive(Default)]
pub struct BallTextures {
    made: HashMap<(String, [u64; 3]), MadeTexture>,
}

/// A ball's texture as written to its file and as the renderer reads it.
type MadeTexture = (Arc<image::RgbImage>, Arc<TextureImage>);

impl BallTextures {
    fn get(&mut self, b: &Ball) -> Option<&MadeTexture> {
        marking(&b.id)?;
        let key = (b.id.clone(), b.color.map(f64::to_bits));
        if !self.made.contains_key(&key) {
            let img = texture(&b.id, b.color)?;
            let linear = crate::scene::loader::texture_from_image(&image::DynamicImage::ImageRgb8(
                img.clone(),
            ));
            self.made
                .insert(key.clone(), (Arc::new(img), Arc::new(linear)));
        }
        self.made.get(&key)
    }

    /// Gives the scene's ball materials their textures from memory, so that no file is
    /// read for them: those whose `<Texture>` names a ball's texture file.
    pub fn attach(&mut self, desc: &mut SceneDesc, balls: &[Ball]) {
        for b in balls {
            let Some(file) = texture_file(&b.id) else {
                continue;
            };
            let Some(linear) = self.get(b).map(|t| t.1.clone()) else {
                continue;
            };
            for m in &mut desc.materials {
                if let Some(TextureDesc::Image { file: f, image }) = &mut m.texture {
                    if image.is_none() && f.written == file {
                        *image = Some(linear.clone());
                    }
                }
            }
        }
    }

    /// Parses a moment's RAY text (`path` locates the files it refers to) and reads what
    /// it refers to, the balls' textures from memory and the rest from files.
    pub fn load(
        &mut self,
        path: &Path,
        text: &str,
        balls: &[Ball],
    ) -> Result<SceneDesc, crate::format::error::LoadError> {
        let mut desc = crate::format::parse_str(path, text)?;
        self.attach(&mut desc, balls);
        crate::scene::loader::load_assets(&mut desc)?;
        Ok(desc)
    }

    /// The textures of the marked balls among `balls`, by file name.
    pub fn files(&mut self, balls: &[Ball]) -> TextureFiles {
        balls
            .iter()
            .filter_map(|b| Some((texture_file(&b.id)?, self.get(b)?.0.clone())))
            .collect()
    }

    /// Writes the textures of the marked balls into `dir` (see [`write_textures`]).
    pub fn write(&mut self, dir: &Path, balls: &[Ball]) -> Result<Vec<PathBuf>, String> {
        write_textures(dir, &self.files(balls))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const CELL: f64 = TEXT_HEIGHT / 5.0;

    #[test]
    fn numbered_balls_are_marked_and_others_plain() {
        assert_eq!(marking("1"), Some((1, Kind::Solid)));
        assert_eq!(marking("8"), Some((8, Kind::Solid)));
        assert_eq!(marking("9"), Some((9, Kind::Stripe)));
        assert_eq!(marking("15"), Some((15, Kind::Stripe)));
        for id in ["cue", "white", "red", "0", "16", "07", "+7", ""] {
            assert_eq!(marking(id), None, "{id}");
            assert!(texture(id, CUE).is_none());
        }
        assert_eq!(texture_file("12").as_deref(), Some("billiard-ball-12.png"));
    }

    /// Whether a digit's strokes cover (x, y) of its box (units of the text's height).
    fn ink(digit: u32, x: f64, y: f64) -> bool {
        let n = if digit == 0 { 10 } else { digit };
        // A 0 is read as the right digit of 10.
        let shift = if digit == 0 { 0.8 } else { 0.0 };
        let total = if digit == 0 { 1.4 } else { 0.6 };
        glyph_covers(
            n,
            (x + shift - 0.5 * total) * TEXT_HEIGHT,
            (y - 0.5) * TEXT_HEIGHT,
        )
    }

    #[test]
    fn glyphs_read_as_their_digits() {
        // Points where a reader looks for each digit's strokes (true) and its openings.
        let marks: [&[(f64, f64, bool)]; 10] = [
            &[
                (0.1, 0.5, true),
                (0.3, 0.5, false),
                (0.3, 0.9, true),
                (0.3, 0.1, true),
            ],
            &[
                (0.32, 0.5, true),
                (0.32, 0.1, true),
                (0.1, 0.3, false),
                (0.5, 0.5, false),
            ],
            &[
                (0.3, 0.9, true),
                (0.5, 0.1, true),
                (0.1, 0.55, false),
                (0.5, 0.3, false),
            ],
            &[
                (0.3, 0.5, true),
                (0.5, 0.7, true),
                (0.5, 0.3, true),
                (0.1, 0.5, false),
            ],
            &[
                (0.42, 0.2, true),
                (0.1, 0.36, true),
                (0.1, 0.8, false),
                (0.2, 0.1, false),
            ],
            &[
                (0.3, 0.9, true),
                (0.12, 0.7, true),
                (0.5, 0.3, true),
                (0.5, 0.7, false),
            ],
            &[
                (0.1, 0.3, true),
                (0.45, 0.85, true),
                (0.3, 0.3, false),
                (0.5, 0.6, false),
            ],
            &[
                (0.3, 0.9, true),
                (0.2, 0.1, true),
                (0.5, 0.1, false),
                (0.1, 0.5, false),
            ],
            &[
                (0.3, 0.52, true),
                (0.1, 0.3, true),
                (0.3, 0.72, false),
                (0.3, 0.3, false),
            ],
            &[
                (0.5, 0.6, true),
                (0.3, 0.9, true),
                (0.3, 0.7, false),
                (0.1, 0.35, false),
            ],
        ];
        for (d, marks) in marks.iter().enumerate() {
            for &(x, y, want) in marks.iter() {
                assert_eq!(ink(d as u32, x, y), want, "{d} at ({x}, {y})");
            }
        }
        // No two digits alike: over a 30x50 grid of their box, any two differ in at least
        // a tenth of the points.
        let grid = |d: u32| -> Vec<bool> {
            (0..50)
                .flat_map(|j| {
                    (0..30).map(move |i| ink(d, (i as f64 + 0.5) / 50.0, (j as f64 + 0.5) / 50.0))
                })
                .collect()
        };
        let grids: Vec<Vec<bool>> = (0..10).map(grid).collect();
        for a in 0..10 {
            for b in a + 1..10 {
                let differ = grids[a]
                    .iter()
                    .zip(&grids[b])
                    .filter(|(x, y)| x != y)
                    .count();
                assert!(differ > 150, "{a} and {b} differ in {differ} of 1500");
            }
        }
        // In 12 the left box reads 1 and the right 2; nothing outside the text's box.
        let twelve =
            |x: f64, y: f64| glyph_covers(12, (x - 0.7) * TEXT_HEIGHT, (y - 0.5) * TEXT_HEIGHT);
        assert!(twelve(0.32, 0.5) && !twelve(0.1, 0.3));
        assert!(twelve(0.8 + 0.5, 0.1) && !twelve(0.8 + 0.1, 0.55));
        assert!(!glyph_covers(7, 0.31 * TEXT_HEIGHT, 0.0));
        assert!(!glyph_covers(12, 0.0, 0.51 * TEXT_HEIGHT));
    }

    #[test]
    fn the_text_fits_in_its_disc() {
        // Every covered point lies inside the disc (with a cell's margin for 15).
        let r = DISC.sin();
        for n in 1..=15 {
            for i in -100..=100 {
                for j in -100..=100 {
                    let (s, t) = (i as f64 * 0.005, j as f64 * 0.005);
                    if glyph_covers(n, s, t) {
                        assert!(s.hypot(t) < r, "{n} at ({s}, {t})");
                    }
                }
            }
        }
    }

    /// The texel the renderer's bilinear lookup centres on for unit direction `d`.
    fn texel_of(img: &image::RgbImage, d: DVec3) -> [u8; 3] {
        let u = 0.5 + d.z.atan2(d.x) / TAU;
        let v = d.y.clamp(-1.0, 1.0).acos() / PI;
        let (w, h) = img.dimensions();
        let i = ((u * w as f64).floor() as u32).min(w - 1);
        let j = (((1.0 - v) * h as f64).floor() as u32).min(h - 1);
        img.get_pixel(i, j).0
    }

    #[test]
    fn solids_stripes_and_discs_sit_where_the_sphere_maps_them() {
        let red = [0.85, 0.05, 0.05];
        let byte = |c: [f64; 3]| c.map(|x| (x * 255.0).round() as u8);
        let solid = texture("3", red).unwrap();
        let stripe = texture("11", red).unwrap();
        assert_eq!(solid.dimensions(), TEXTURE_SIZE);
        // Away from the discs: a solid is its colour everywhere, a stripe on its band.
        let side = DVec3::new(0.0, 0.2, 1.0).normalize();
        let pole = DVec3::new(0.1, 1.0, 0.0).normalize();
        assert_eq!(texel_of(&solid, side), byte(red));
        assert_eq!(texel_of(&solid, pole), byte(red));
        assert_eq!(texel_of(&stripe, side), byte(red));
        assert_eq!(texel_of(&stripe, pole), byte(CUE));
        assert_eq!(texel_of(&stripe, -pole), byte(CUE));
        // The discs face ±x: white at the rim, the number at the centre ("3"'s strokes
        // meet there; "11"'s gap is white).
        for img in [&solid, &stripe] {
            for x in [1.0, -1.0] {
                let rim = DVec3::new(x, 0.0, 0.0) + DVec3::Y * 0.8 * DISC.sin();
                assert_eq!(texel_of(img, rim.normalize()), byte(CUE));
            }
        }
        assert_eq!(texel_of(&solid, DVec3::X), [5, 5, 5]);
        assert_eq!(texel_of(&stripe, DVec3::X), byte(CUE));
        let one = DVec3::new(1.0, 0.0, 2.0 * CELL).normalize();
        assert_eq!(texel_of(&stripe, one), [5, 5, 5], "the left 1 of 11");
        // Upright: a 7's top bar is ink, its stem ends left of centre at the bottom.
        let seven = texture("7", red).unwrap();
        let at = |s: f64, t: f64| texel_of(&seven, DVec3::new(1.0, t, -s).normalize());
        assert_eq!(at(0.0, 2.0 * CELL), [5, 5, 5]);
        assert_eq!(at(-0.1 * TEXT_HEIGHT, -2.0 * CELL), [5, 5, 5]);
        assert_eq!(at(CELL, -2.0 * CELL), byte(CUE));
    }

    #[test]
    fn attached_textures_are_the_written_files_as_the_loader_reads_them() {
        let dir = std::env::temp_dir().join(format!("turboray-markings-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let balls = [
            Ball {
                id: "9".into(),
                color: [0.95, 0.75, 0.05],
                pos: Default::default(),
            },
            Ball {
                id: "cue".into(),
                color: CUE,
                pos: Default::default(),
            },
        ];
        let mut t = BallTextures::default();
        let written = t.write(&dir, &balls).unwrap();
        assert_eq!(written, [dir.join("billiard-ball-9.png")]);
        // The same image again: nothing to write.
        assert!(t.write(&dir, &balls).unwrap().is_empty());
        let text = r#"<TurboRAY><Materials><Material name="m"><Diffuse r="1" g="1" b="1"/>
            <Texture file="billiard-ball-9.png"/></Material></Materials>
            <Scene><Sphere radius="1" material="m"/></Scene>
            <Render width="4" height="4"><Camera fov="40"><Position x="0" y="0" z="-5"/>
            <LookAt x="0" y="0" z="0"/></Camera></Render></TurboRAY>"#;
        let at = dir.join("moment.ray");
        let from_file = crate::format::load_str(&at, text).unwrap();
        let mut attached = crate::format::parse_str(&at, text).unwrap();
        t.attach(&mut attached, &balls);
        let image = |d: &SceneDesc| match &d.materials[0].texture {
            Some(TextureDesc::Image { image, .. }) => image.clone().expect("present"),
            other => panic!("{other:?}"),
        };
        assert_eq!(*image(&attached), *image(&from_file));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
