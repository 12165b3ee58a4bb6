//! Partial films: one shard's share of a render as an OpenEXR file, merged exactly by
//! `turboray merge`. The file is a linear float image (channels `R`, `G`, `B`: the share's
//! mean, so any EXR viewer shows it) carrying the exact sums as 32-bit integer channels:
//! `count`; `sum.R`, `sum.G`, `sum.B`, `sum.L` (the fixed-point sums of colour and
//! luminance, signed 64-bit, split into `.hi` and `.lo` words) and `sumsq.L` (the squared
//! luminances, unsigned 64-bit, `.hi` and `.lo`). The header says what the share belongs to:
//! `trScene` (the content hash of the scene and the files it reads), `trSettings` (the render
//! settings that change pixels), `trSeed`, `trShare` (`samples 2/7`: shared by samples,
//! index 2, counted from 0, of 7) and `trVersion`.

use super::{Film, PixelSums, Share, ShareBy};
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer, LayerAttributes,
    ReadChannels, ReadLayers, SmallVec, Text, WritableImage,
};
use std::path::Path;

/// What a partial belongs to: merging refuses partials that disagree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartialInfo {
    pub scene: String,
    pub settings: String,
    pub seed: u64,
    pub share: Share,
    pub version: String,
}

const CHANNELS: [&str; 14] = [
    "B",
    "G",
    "R",
    "count",
    "sum.B.hi",
    "sum.B.lo",
    "sum.G.hi",
    "sum.G.lo",
    "sum.L.hi",
    "sum.L.lo",
    "sum.R.hi",
    "sum.R.lo",
    "sumsq.L.hi",
    "sumsq.L.lo",
];

fn hi(v: u64) -> u32 {
    (v >> 32) as u32
}

fn lo(v: u64) -> u32 {
    v as u32
}

fn join(h: u32, l: u32) -> u64 {
    (h as u64) << 32 | l as u64
}

/// The EXR bytes of a partial.
pub fn encode(film: &Film, info: &PartialInfo) -> Result<Vec<u8>, String> {
    let n = film.sums.len();
    let mut columns: Vec<Vec<u32>> = (0..11).map(|_| Vec::with_capacity(n)).collect();
    let (mut r, mut g, mut b) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (s, p) in film.sums.iter().zip(&film.pixels) {
        r.push(p.mean.x);
        g.push(p.mean.y);
        b.push(p.mean.z);
        let words = [
            s.count,
            hi(s.rgb[2] as u64),
            lo(s.rgb[2] as u64),
            hi(s.rgb[1] as u64),
            lo(s.rgb[1] as u64),
            hi(s.lum as u64),
            lo(s.lum as u64),
            hi(s.rgb[0] as u64),
            lo(s.rgb[0] as u64),
            hi(s.lum2),
            lo(s.lum2),
        ];
        for (c, w) in columns.iter_mut().zip(words) {
            c.push(w);
        }
    }
    let mut list: Vec<AnyChannel<FlatSamples>> = vec![
        AnyChannel::new(CHANNELS[0], FlatSamples::F32(b)),
        AnyChannel::new(CHANNELS[1], FlatSamples::F32(g)),
        AnyChannel::new(CHANNELS[2], FlatSamples::F32(r)),
    ];
    for (name, c) in CHANNELS[3..].iter().zip(columns) {
        list.push(AnyChannel::new(*name, FlatSamples::U32(c)));
    }
    // Unknown header attributes belong to the layer (the exr crate reads them there).
    let mut attributes = LayerAttributes::named("turboray partial");
    let other = &mut attributes.other;
    let mut put = |k: &str, v: String| {
        other.insert(Text::from(k), AttributeValue::Text(Text::from(v.as_str())));
    };
    put("trScene", info.scene.clone());
    put("trSettings", info.settings.clone());
    put("trSeed", info.seed.to_string());
    put("trShare", info.share.describe());
    put("trVersion", info.version.clone());
    let layer = Layer::new(
        (film.width as usize, film.height as usize),
        attributes,
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(list)),
    );
    let image = Image::from_layer(layer);
    let mut buf = std::io::Cursor::new(Vec::new());
    // One thread: blocks in file order, so the same share gives the same bytes.
    image
        .write()
        .non_parallel()
        .to_buffered(&mut buf)
        .map_err(|e| e.to_string())?;
    Ok(buf.into_inner())
}

/// Writes a partial atomically.
pub fn save(path: &Path, film: &Film, info: &PartialInfo) -> Result<(), String> {
    let bytes = encode(film, info)?;
    super::output::write_atomic(path, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn text(attributes: &LayerAttributes, key: &str) -> Result<String, String> {
    match attributes.other.get(&Text::from(key)) {
        Some(AttributeValue::Text(t)) => Ok(t.to_string()),
        _ => Err(format!("no {key} attribute: not a turboray partial")),
    }
}

fn parse_share(s: &str) -> Option<Share> {
    let (by, frac) = s.split_once(' ')?;
    Share::parse(ShareBy::from_name(by)?, frac)
}

/// Reads a partial; the error names what is wrong (never a panic, whatever the bytes).
pub fn read(path: &Path) -> Result<(PartialInfo, Film), String> {
    read_with(path, |info, w, h, pixel| {
        let sums = (0..(w * h) as usize).map(pixel).collect();
        Ok((info, Film::from_sums(w, h, sums)))
    })
}

/// Reads a partial and hands `f` what it belongs to, its size, and its pixels' sums one
/// by one (so a merge adds them up without a second copy of the image).
pub fn read_with<R>(
    path: &Path,
    f: impl FnOnce(PartialInfo, u32, u32, &dyn Fn(usize) -> PixelSums) -> Result<R, String>,
) -> Result<R, String> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| format!("not a readable EXR file ({e})"))?;
    let [layer] = &image.layer_data[..] else {
        return Err("a partial has exactly one layer".into());
    };
    let attrs = &layer.attributes;
    let share_text = text(attrs, "trShare")?;
    let info = PartialInfo {
        scene: text(attrs, "trScene")?,
        settings: text(attrs, "trSettings")?,
        seed: text(attrs, "trSeed")?
            .parse()
            .map_err(|_| "trSeed is not a number".to_string())?,
        share: parse_share(&share_text).ok_or(format!("trShare `{share_text}` is not a share"))?,
        version: text(attrs, "trVersion")?,
    };
    let size = layer.size;
    let n = size.width() * size.height();
    let mut words: Vec<&[u32]> = Vec::new();
    for name in &CHANNELS[3..] {
        let ch = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == **name)
            .ok_or(format!("channel {name} is missing"))?;
        match &ch.sample_data {
            FlatSamples::U32(v) if v.len() == n => words.push(v),
            _ => return Err(format!("channel {name} is not {n} 32-bit integers")),
        }
    }
    let pixel = |i: usize| {
        let w = |k: usize| words[k][i];
        PixelSums {
            count: w(0),
            rgb: [
                join(w(7), w(8)) as i64,
                join(w(3), w(4)) as i64,
                join(w(1), w(2)) as i64,
            ],
            lum: join(w(5), w(6)) as i64,
            lum2: join(w(9), w(10)),
        }
    };
    let (w, h) = (
        u32::try_from(size.width()).map_err(|_| "too wide")?,
        u32::try_from(size.height()).map_err(|_| "too high")?,
    );
    f(info, w, h, &pixel)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn a_partial_reads_back_exactly() {
        let mut f = Film::new(3, 2);
        for i in 0..6 {
            let mut s = PixelSums::default();
            for k in 0..=i {
                s.add(Vec3::new(k as f32 * 0.3, -0.5, 7.25e3));
            }
            f.set(i, s);
        }
        let info = PartialInfo {
            scene: "0123abcd".into(),
            settings: "aa=1".into(),
            seed: 42,
            share: Share {
                by: ShareBy::Tiles,
                index: 2,
                count: 7,
            },
            version: "0.1.0".into(),
        };
        let dir = std::env::temp_dir().join(format!("partial-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.exr");
        save(&path, &f, &info).unwrap();
        let (i2, f2) = read(&path).unwrap();
        assert_eq!(i2, info);
        assert_eq!(f2, f);
        // Damaged files are refused with a reason.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        assert!(read(&path).is_err());
        std::fs::write(&path, b"not an exr").unwrap();
        assert!(read(&path).is_err());
    }
}
