//! Watching the scene and the files it references. Editors save by writing a new file and
//! renaming it over the old one (vim, JetBrains "safe write", emacs), so the folders are
//! watched, not the files; events are filtered by path and passed on at once (no
//! debouncing: a save by rename is complete when its event comes, and the wait was most of
//! what a save cost before the preview changed: a 20 ms debounce measured 34 ms from save
//! to screen, none about 17 ms), and the studio compares contents before re-rendering, so
//! the burst of events of one save loads the scene once. A file written in place, in
//! pieces, may be read half written: the studio then shows the parse error until the
//! next event, moments later.

use notify::event::{AccessKind, AccessMode, EventKind};
use notify::{RecommendedWatcher, RecursiveMode, Watcher};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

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

/// False for the events of a file being opened, read or closed unwritten: the studio reads
/// the files it watches after every event, and counting its own reads would have it read
/// them again forever (a core kept busy, and a save seen only once the queue drained).
fn may_change_contents(kind: &EventKind) -> bool {
    match kind {
        EventKind::Access(AccessKind::Close(AccessMode::Write)) => true,
        EventKind::Access(_) => false,
        _ => true,
    }
}

pub struct SceneWatcher {
    watcher: RecommendedWatcher,
    files: Arc<Mutex<BTreeSet<PathBuf>>>,
    dirs: BTreeSet<PathBuf>,
}

impl SceneWatcher {
    /// Calls `notify` whenever one of the watched files may have changed.
    pub fn new(notify: impl Fn() + Send + 'static) -> notify::Result<SceneWatcher> {
        let files: Arc<Mutex<BTreeSet<PathBuf>>> = Arc::default();
        let f2 = files.clone();
        let watcher = notify::recommended_watcher(move |res: notify::Result<notify::Event>| {
            let Ok(event) = res else {
                // Errors (e.g. a watch lost): re-check anyway.
                notify();
                return;
            };
            if !may_change_contents(&event.kind) {
                return;
            }
            let watched = f2.lock().unwrap_or_else(|e| e.into_inner());
            if event.paths.iter().any(|p| watched.contains(&absolute(p))) {
                notify();
            }
        })?;
        Ok(SceneWatcher {
            watcher,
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
            let _ = self.watcher.watch(d, RecursiveMode::NonRecursive);
        }
        for d in self.dirs.difference(&dirs) {
            let _ = self.watcher.unwatch(d);
        }
        self.dirs = dirs;
        *self.files.lock().unwrap_or_else(|e| e.into_inner()) = abs;
    }
}

/// What a file looked like when last read: its size and modification time (cheap to
/// poll) and a hash of its contents (`None`: the file could not be read).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Seen {
    stamp: Option<(u64, std::time::SystemTime)>,
    contents: Option<u64>,
}

fn stamp(f: &Path) -> Option<(u64, std::time::SystemTime)> {
    let m = std::fs::metadata(f).ok()?;
    Some((m.len(), m.modified().ok()?))
}

fn contents_hash(f: &Path) -> Option<u64> {
    Some(turboray::scene::loader::contents_hash(
        &std::fs::read(f).ok()?,
    ))
}

/// The one place that decides whether the watched files changed. Polling compares sizes
/// and modification times (notifications can be lost, and never come on network file
/// systems such as NFS or sshfs) and reads contents only when those moved; after a
/// notification the contents are compared anyway (a quick save can keep size and time).
/// Only a change of contents counts, so an editor that rewrites a file unchanged does not
/// restart the preview.
pub struct ChangeDetector {
    files: Vec<PathBuf>,
    /// `None`: not read yet.
    seen: Vec<Option<Seen>>,
}

impl ChangeDetector {
    /// A detector for which every file has changed (the first check reads them).
    pub fn new(files: &[PathBuf]) -> ChangeDetector {
        ChangeDetector {
            files: files.to_vec(),
            seen: vec![None; files.len()],
        }
    }

    /// Watches these files from now on, as they are now.
    pub fn set_files(&mut self, files: &[PathBuf]) {
        self.files = files.to_vec();
        self.seen = files
            .iter()
            .map(|f| {
                Some(Seen {
                    stamp: stamp(f),
                    contents: contents_hash(f),
                })
            })
            .collect();
    }

    /// True when some file's contents differ from the last check's. `contents`: compare
    /// contents even where size and modification time are unchanged.
    pub fn changed(&mut self, contents: bool) -> bool {
        let mut changed = false;
        for (f, seen) in self.files.iter().zip(&mut self.seen) {
            let st = stamp(f);
            if let Some(s) = seen {
                if !contents && st == s.stamp && st.is_some() {
                    continue;
                }
            }
            let now = Seen {
                stamp: st,
                contents: contents_hash(f),
            };
            if seen.as_ref().is_none_or(|s| s.contents != now.contents) {
                changed = true;
            }
            *seen = Some(now);
        }
        changed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saves_by_rename_and_in_place_notify_and_other_files_do_not() {
        let dir = std::env::temp_dir().join(format!("turboray-watch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("scene.ray");
        std::fs::write(&scene, "a").unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let mut w = SceneWatcher::new(move || {
            let _ = tx.send(());
        })
        .unwrap();
        w.set_files(std::slice::from_ref(&scene));
        let quiet = std::time::Duration::from_millis(300);
        let drain = || while rx.recv_timeout(quiet).is_ok() {};
        drain();
        // Another file of the folder: nothing.
        std::fs::write(dir.join("other.txt"), "x").unwrap();
        assert!(rx.recv_timeout(quiet).is_err(), "another file notified");
        // Reading the scene (as the studio does after every event): nothing.
        std::fs::read(&scene).unwrap();
        assert!(rx.recv_timeout(quiet).is_err(), "a read notified");
        // Written to a temporary name and renamed over the scene, as editors save.
        let tmp = dir.join("scene.ray.tmp");
        std::fs::write(&tmp, "b").unwrap();
        std::fs::rename(&tmp, &scene).unwrap();
        assert!(
            rx.recv_timeout(std::time::Duration::from_secs(5)).is_ok(),
            "rename"
        );
        drain();
        std::fs::write(&scene, "c").unwrap();
        assert!(
            rx.recv_timeout(std::time::Duration::from_secs(5)).is_ok(),
            "in place"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_changed_contents_count() {
        let dir = std::env::temp_dir().join(format!("turboray-detect-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("s.ray");
        std::fs::write(&f, "a").unwrap();
        let mut d = ChangeDetector::new(std::slice::from_ref(&f));
        assert!(d.changed(false), "the first check reads the file");
        assert!(!d.changed(false) && !d.changed(true));
        // Rewritten unchanged: size and time may move, the contents did not.
        std::fs::write(&f, "a").unwrap();
        assert!(!d.changed(true));
        std::fs::write(&f, "ab").unwrap();
        assert!(d.changed(false), "a new size is seen by polling");
        // Same size, new contents: a notification's check compares contents.
        std::fs::write(&f, "cd").unwrap();
        assert!(d.changed(true));
        std::fs::remove_file(&f).unwrap();
        assert!(d.changed(false), "a vanished file is a change");
        assert!(!d.changed(false));
        std::fs::write(&f, "cd").unwrap();
        assert!(d.changed(false), "and so is its return");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
