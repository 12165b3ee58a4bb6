//! Watching the scene and the files it references. Editors save by writing a new file and
//! renaming it over the old one (vim, JetBrains "safe write", emacs), so the folders are
//! watched, not the files; events are filtered by path and debounced, and the studio
//! compares contents before re-rendering.

use notify::RecursiveMode;
use notify_debouncer_full::{new_debouncer, DebounceEventResult, Debouncer, RecommendedCache};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::Duration;

pub const DEBOUNCE: Duration = Duration::from_millis(20);

/// Absolute form of a path without requiring that it exists (files vanish during saves).
pub fn absolute(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    match (abs.parent(), abs.file_name()) {
        (Some(dir), Some(name)) => std::fs::canonicalize(dir)
            .unwrap_or(dir.to_path_buf())
            .join(name),
        _ => abs,
    }
}

pub struct SceneWatcher {
    debouncer: Debouncer<notify::RecommendedWatcher, RecommendedCache>,
    files: Arc<Mutex<BTreeSet<PathBuf>>>,
    dirs: BTreeSet<PathBuf>,
}

impl SceneWatcher {
    /// Calls `notify()` (via `tx`) whenever one of the watched files may have changed.
    pub fn new(tx: Sender<()>) -> notify::Result<SceneWatcher> {
        let files: Arc<Mutex<BTreeSet<PathBuf>>> = Arc::default();
        let f2 = files.clone();
        let debouncer = new_debouncer(DEBOUNCE, None, move |res: DebounceEventResult| {
            let Ok(events) = res else {
                // Errors (e.g. a watch lost): re-check anyway.
                let _ = tx.send(());
                return;
            };
            let watched = f2.lock().unwrap_or_else(|e| e.into_inner());
            let hit = events
                .iter()
                .any(|ev| ev.paths.iter().any(|p| watched.contains(&absolute(p))));
            if hit {
                let _ = tx.send(());
            }
        })?;
        Ok(SceneWatcher {
            debouncer,
            files,
            dirs: BTreeSet::new(),
        })
    }

    /// Watches exactly these files (through their folders).
    pub fn set_files(&mut self, files: &[PathBuf]) {
        let abs: BTreeSet<PathBuf> = files.iter().map(|f| absolute(f)).collect();
        let dirs: BTreeSet<PathBuf> = abs
            .iter()
            .filter_map(|f| f.parent().map(Path::to_path_buf))
            .collect();
        for d in dirs.difference(&self.dirs) {
            let _ = self.debouncer.watch(d, RecursiveMode::NonRecursive);
        }
        for d in self.dirs.difference(&dirs) {
            let _ = self.debouncer.unwatch(d);
        }
        self.dirs = dirs;
        *self.files.lock().unwrap_or_else(|e| e.into_inner()) = abs;
    }
}

/// A fingerprint of the files' contents (FNV-1a over bytes; a missing file hashes as such).
pub fn fingerprint(files: &[PathBuf]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: &[u8]| {
        for &x in b {
            h ^= x as u64;
            h = h.wrapping_mul(0x100_0000_01b3);
        }
    };
    for f in files {
        eat(f.to_string_lossy().as_bytes());
        match std::fs::read(f) {
            Ok(bytes) => eat(&bytes),
            Err(_) => eat(b"\0missing"),
        }
    }
    h
}

/// A cheap stamp of the files' sizes and modification times, polled as a safety net:
/// notifications can be lost (or never come, on network file systems such as NFS or sshfs),
/// and a changed stamp sends the studio to compare contents.
pub fn stamp(files: &[PathBuf]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x100_0000_01b3);
    };
    for f in files {
        match std::fs::metadata(f) {
            Ok(m) => {
                eat(m.len());
                let t = m
                    .modified()
                    .ok()
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map_or(0, |d| d.as_nanos() as u64);
                eat(t);
            }
            Err(_) => eat(u64::MAX),
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stamp_changes_with_size_and_presence() {
        let dir = std::env::temp_dir().join(format!("turboray-stamp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("s.ray");
        std::fs::write(&f, "a").unwrap();
        let files = [f.clone()];
        let a = stamp(&files);
        assert_eq!(a, stamp(&files));
        std::fs::write(&f, "ab").unwrap();
        let b = stamp(&files);
        assert_ne!(a, b);
        std::fs::remove_file(&f).unwrap();
        assert_ne!(b, stamp(&files));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
