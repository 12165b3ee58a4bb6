//! `turboray merge PARTS... -o OUT`: adds shards' partials into one image. The film's sums
//! are exact, so all the shards give the whole render bit for bit; a subset gives a valid,
//! noisier image and the missing shards are named. Partials are read one at a time (memory
//! of one image and one partial, not of all of them).

use crate::Failure;
use serde_json::json;
use std::path::PathBuf;
use turboray::film::partial::{self, PartialInfo};
use turboray::film::{Film, PixelSums};

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Partial .exr files written by `turboray render --shard`.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The image (.png or .exr).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write what was merged as JSON: shards merged and missing, samples per pixel, the error
    /// estimate.
    #[arg(long)]
    pub stats: Option<PathBuf>,
}

/// Why a partial cannot join the first one, if it cannot.
fn mismatch(
    first: &PartialInfo,
    size: (u32, u32),
    p: &PartialInfo,
    psize: (u32, u32),
) -> Option<String> {
    if p.scene != first.scene {
        return Some(format!(
            "a partial of another scene (content {} here, {} in the first)",
            p.scene, first.scene
        ));
    }
    if p.seed != first.seed {
        return Some(format!(
            "a partial of another seed ({} here, {} in the first)",
            p.seed, first.seed
        ));
    }
    if p.settings != first.settings || psize != size {
        return Some("a partial rendered with other settings".into());
    }
    if p.share.by != first.share.by || p.share.count != first.share.count {
        return Some(format!(
            "a shard of another split ({} here, {} in the first)",
            p.share.describe(),
            first.share.describe()
        ));
    }
    None
}

/// What has been merged so far: the sums only (the statistics are read once, at the end).
struct Total {
    first: PartialInfo,
    width: u32,
    height: u32,
    sums: Vec<PixelSums>,
    seen: Vec<bool>,
}

pub fn run(a: MergeArgs) -> Result<(), Failure> {
    super::image_extension(&a.output)?;
    let mut total: Option<Total> = None;
    for p in &a.parts {
        let at = |e: String| Failure::bad_input(format!("{}: {e}", p.display()));
        partial::read_with(p, |info, w, h, pixel| {
            let t = total.get_or_insert_with(|| Total {
                seen: vec![false; info.share.count as usize],
                first: info.clone(),
                width: w,
                height: h,
                sums: vec![PixelSums::default(); (w * h) as usize],
            });
            if let Some(why) = mismatch(&t.first, (t.width, t.height), &info, (w, h)) {
                return Err(why);
            }
            let i = info.share.index as usize;
            if t.seen[i] {
                return Err(format!("shard {} is given twice", info.share.describe()));
            }
            t.seen[i] = true;
            for (k, s) in t.sums.iter_mut().enumerate() {
                let add = pixel(k);
                if add.count > 0 {
                    s.merge(&add);
                }
            }
            Ok(())
        })
        .map_err(at)?;
    }
    let Some(Total {
        first,
        width,
        height,
        sums,
        seen,
    }) = total
    else {
        return Err(Failure::bad_input("no partials to merge"));
    };
    let total = Film::from_sums(width, height, sums);
    let missing: Vec<u32> = (0..first.share.count)
        .filter(|&i| !seen[i as usize])
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "warning: merged {} of {} shards (by {}); missing {:?}: the image is noisier{}",
            first.share.count as usize - missing.len(),
            first.share.count,
            first.share.by.name(),
            missing,
            if first.share.by == turboray::film::ShareBy::Tiles {
                " and has empty tiles"
            } else {
                ""
            }
        );
    }
    turboray::film::output::save(&total, &a.output).map_err(Failure::failed)?;
    if let Some(path) = &a.stats {
        let counts: Vec<u32> = total.pixels.iter().map(|p| p.count).collect();
        let min = counts.iter().copied().min().unwrap_or(0);
        let max = counts.iter().copied().max().unwrap_or(0);
        let j = json!({
            "shards": {
                "by": first.share.by.name(),
                "count": first.share.count,
                "merged": (0..first.share.count).filter(|&i| seen[i as usize]).collect::<Vec<_>>(),
                "missing": missing,
            },
            "width": total.width,
            "height": total.height,
            "seed": first.seed,
            "samples_per_pixel": {"min": min, "mean": total.mean_spp(), "max": max},
            "error_estimate": total.estimated_error(),
        });
        let text = serde_json::to_string_pretty(&j).map_err(|e| Failure::failed(e.to_string()))?;
        turboray::film::output::write_atomic(path, text.as_bytes())
            .map_err(|e| Failure::failed(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok(())
}
