//! Shards and frames of a render on the command line: `--shard I/N`, `slurm`, `k8s/N`;
//! `--frames A..B`; the identity a partial carries (scene content hash, settings, seed).

use crate::Failure;
use std::path::{Path, PathBuf};
use turboray::film::{Share, ShareBy};
use turboray::scene::SceneDesc;

/// The share named by `--shard` (and `--shard-by`), reading the job system's variables
/// through `env` for `slurm` and `k8s/N`.
pub fn parse_share(
    spec: &str,
    by: ShareBy,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Share, Failure> {
    let var = |name: &str| -> Result<u32, Failure> {
        env(name)
            .ok_or_else(|| Failure::bad_input(format!("--shard {spec}: {name} is not set")))?
            .trim()
            .parse()
            .map_err(|_| Failure::bad_input(format!("--shard {spec}: {name} is not a number")))
    };
    let share = if spec == "slurm" {
        // Array indices may start anywhere (--array=5-12): count from the first.
        let id = var("SLURM_ARRAY_TASK_ID")?;
        let min = match env("SLURM_ARRAY_TASK_MIN") {
            Some(_) => var("SLURM_ARRAY_TASK_MIN")?,
            None => 0,
        };
        let count = var("SLURM_ARRAY_TASK_COUNT")?;
        let index = id.checked_sub(min).ok_or_else(|| {
            Failure::bad_input("--shard slurm: SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")
        })?;
        Share { by, index, count }
    } else if let Some(n) = spec.strip_prefix("k8s/") {
        let count: u32 = n
            .parse()
            .map_err(|_| Failure::bad_input(format!("--shard {spec}: use k8s/N")))?;
        Share {
            by,
            index: var("JOB_COMPLETION_INDEX")?,
            count,
        }
    } else {
        Share::parse(by, spec).ok_or_else(|| {
            Failure::bad_input(format!(
                "--shard {spec}: use I/N with 0 <= I < N, slurm, or k8s/N"
            ))
        })?
    };
    if share.index >= share.count || share.count == 0 {
        return Err(Failure::bad_input(format!(
            "--shard {spec}: shard {} of {} does not exist",
            share.index, share.count
        )));
    }
    Ok(share)
}

/// `A..B` (inclusive).
pub fn parse_frames(s: &str) -> Result<std::ops::RangeInclusive<u32>, Failure> {
    let bad = || Failure::bad_input(format!("--frames {s}: use A..B, e.g. 1..24"));
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b): (u32, u32) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
    if a > b {
        return Err(bad());
    }
    Ok(a..=b)
}

/// Frame `f` of `desc`: the file's shutter is frame 0's; frame f's opens and closes f/fps
/// seconds later.
pub fn frame_of(desc: &SceneDesc, f: u32, fps: f64) -> Result<SceneDesc, Failure> {
    let mut d = desc.clone();
    let Some(m) = &mut d.render.motion_blur else {
        return Err(Failure::bad_input(format!(
            "{}: --frames moves the <MotionBlur> interval from frame to frame; the file has none",
            desc.source.display()
        )));
    };
    let shift = (f as f64 / fps) as f32;
    m.open += shift;
    m.close += shift;
    Ok(d)
}

/// The output path with `{frame}` (4 digits) and `{shard}` filled in.
pub fn output_path(pattern: &Path, frame: Option<u32>, shard: Option<u32>) -> PathBuf {
    let mut s = pattern.to_string_lossy().into_owned();
    if let Some(f) = frame {
        s = s.replace("{frame}", &format!("{f:04}"));
    }
    if let Some(i) = shard {
        s = s.replace("{shard}", &i.to_string());
    }
    PathBuf::from(s)
}

/// FNV-1a, 64 bits: a content hash that is the same on every machine and version.
/// FNV-1a over `bytes`, from `h` (0xcbf2_9ce4_8422_2325 to start).
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// The content hash of the scene file and every file it reads.
pub fn scene_identity(scene: &Path, desc: &SceneDesc) -> Result<String, Failure> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|e| Failure::bad_input(format!("{}: {e}", p.display())))
    };
    let mut h = fnv1a(0xcbf2_9ce4_8422_2325, &read(scene)?);
    for f in desc.referenced_files() {
        h = fnv1a(h, &read(&f)?);
    }
    Ok(format!("{h:016x}"))
}

/// The render settings that decide the pixels, as text (not the seed, carried apart, nor
/// threads and structure, which change no pixel).
pub fn settings_identity(desc: &SceneDesc) -> String {
    let mut r = desc.render.clone();
    r.threads = 0;
    r.seed = 0;
    r.accel = Default::default();
    r.loc = Default::default();
    format!("{r:?}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_come_from_the_job_systems() {
        let none = |_: &str| None;
        let s = parse_share("2/7", ShareBy::Tiles, none).unwrap();
        assert_eq!((s.index, s.count, s.by), (2, 7, ShareBy::Tiles));
        assert!(parse_share("7/7", ShareBy::Samples, none).is_err());
        assert!(parse_share("x", ShareBy::Samples, none).is_err());
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("12".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("10".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            _ => None,
        };
        let s = parse_share("slurm", ShareBy::Samples, slurm).unwrap();
        assert_eq!((s.index, s.count), (2, 4));
        let k8s = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "3".to_string());
        let s = parse_share("k8s/5", ShareBy::Samples, k8s).unwrap();
        assert_eq!((s.index, s.count), (3, 5));
        assert!(parse_share("k8s/3", ShareBy::Samples, k8s).is_err());
        assert!(parse_share("slurm", ShareBy::Samples, none).is_err());
    }

    #[test]
    fn frames_and_names() {
        assert_eq!(parse_frames("1..24").unwrap(), 1..=24);
        assert!(parse_frames("5..2").is_err());
        let p = output_path(Path::new("out/f-{frame}-s{shard}.exr"), Some(7), Some(3));
        assert_eq!(p, PathBuf::from("out/f-0007-s3.exr"));
    }
}
