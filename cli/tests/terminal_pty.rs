//! The real binary on a pseudo-terminal that reports its pixel size, its output read byte
//! for byte: the studio's kitty images as the terminal receives them (kitty keeps at most
//! 1 MiB of a synchronized update, and a preview's pixels are megabytes: each image must be
//! sent before the update that shows it), and what a closed window does to the studio and
//! the game (the hang-up signal, then reads of nothing).
#![cfg(unix)]

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, RawFd};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::{Duration, Instant};

const BEGIN: &[u8] = b"\x1b[?2026h";
const END: &[u8] = b"\x1b[?2026l";
const IMAGE: &[u8] = b"\x1b_G";
/// The first chunk of a transmission (quiet, with the image's id).
const TRANSMIT: &[u8] = b"\x1b_Gq=2,i=";
/// Where is the cursor? (DSR 6)
const CURSOR_QUERY: &[u8] = b"\x1b[6n";
/// U+10EEEE, kitty's placeholder, in UTF-8.
const PLACEHOLDER: &[u8] = "\u{10EEEE}".as_bytes();

/// A pseudo-terminal of 100×30 cells of 10×20 pixels: (master, slave).
fn pty() -> (RawFd, RawFd) {
    let (mut master, mut slave) = (0, 0);
    let size = libc::winsize {
        ws_row: 30,
        ws_col: 100,
        ws_xpixel: 1000,
        ws_ypixel: 600,
    };
    // SAFETY: openpty writes the two descriptors it is given; no name, default termios.
    let ok = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            &size,
        )
    };
    assert_eq!(ok, 0, "openpty");
    // The program must not hold the master: closing the window would not close it.
    // SAFETY: fcntl on a descriptor just opened.
    unsafe { libc::fcntl(master, libc::F_SETFD, libc::FD_CLOEXEC) };
    (master, slave)
}

/// The program on its own pseudo-terminal, killed if a failed assertion leaves it running
/// (it would render on).
struct OnPty {
    child: std::process::Child,
    /// The terminal's side: dropping it (and the reader's copy) is closing the window.
    master: Option<File>,
    closing: Arc<AtomicBool>,
    reading: Option<std::thread::JoinHandle<()>>,
    /// What the program wrote, as it comes.
    output: Receiver<Vec<u8>>,
    out: Vec<u8>,
}

impl Drop for OnPty {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl OnPty {
    /// `turboray ARGS` in `dir`, in a new session whose controlling terminal is the pty.
    fn start(args: &[&str], dir: &Path) -> OnPty {
        let (master, slave) = pty();
        // SAFETY: each descriptor is owned by exactly one File (the slave's are duplicates).
        let tty = |fd: RawFd| unsafe { File::from_raw_fd(libc::dup(fd)) };
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_turboray"));
        cmd.args(args)
            .current_dir(dir)
            .env("TERM", "xterm-256color")
            .env_remove("TMUX")
            .stdin(Stdio::from(tty(slave)))
            .stdout(Stdio::from(tty(slave)))
            .stderr(Stdio::from(tty(slave)));
        // SAFETY: between fork and exec only async-signal-safe calls: a new session whose
        // controlling terminal is the pseudo-terminal (the program opens /dev/tty), so
        // that closing the master sends it the hang-up signal.
        unsafe {
            cmd.pre_exec(|| {
                libc::setsid();
                libc::ioctl(0, libc::TIOCSCTTY, 0);
                Ok(())
            });
        }
        let child = cmd.spawn().expect("the program starts");
        // SAFETY: the slave is no longer needed here; the master is owned by one File.
        unsafe { libc::close(slave) };
        let master = unsafe { File::from_raw_fd(master) };
        let mut reader = master.try_clone().unwrap();
        let (tx, output) = std::sync::mpsc::channel();
        let closing = Arc::new(AtomicBool::new(false));
        let stop = closing.clone();
        // It polls, so that it can let its copy of the master go when the window closes.
        let reading = std::thread::spawn(move || {
            let mut buf = vec![0u8; 1 << 16];
            while !stop.load(Ordering::Relaxed) {
                let mut fd = libc::pollfd {
                    fd: reader.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                };
                // SAFETY: one valid pollfd; poll only writes its `revents`.
                if unsafe { libc::poll(&mut fd, 1, 20) } != 1 {
                    continue;
                }
                match reader.read(&mut buf) {
                    Ok(n) if n > 0 && tx.send(buf[..n].to_vec()).is_ok() => {}
                    _ => break,
                }
            }
        });
        OnPty {
            child,
            master: Some(master),
            closing,
            reading: Some(reading),
            output,
            out: Vec::new(),
        }
    }

    fn key(&mut self, bytes: &[u8]) {
        self.master.as_mut().unwrap().write_all(bytes).unwrap();
    }

    /// Reads what comes for `d`.
    fn read_for(&mut self, d: Duration) {
        let until = Instant::now() + d;
        while Instant::now() < until {
            if let Ok(bytes) = self.output.recv_timeout(Duration::from_millis(50)) {
                self.out.extend_from_slice(&bytes);
            }
        }
    }

    /// Reads until `needle` has come (false after `limit`).
    fn read_until(&mut self, needle: &[u8], limit: Duration) -> bool {
        let until = Instant::now() + limit;
        while find(&self.out, needle, 0).is_none() && Instant::now() < until {
            if let Ok(bytes) = self.output.recv_timeout(Duration::from_millis(50)) {
                self.out.extend_from_slice(&bytes);
            }
        }
        find(&self.out, needle, 0).is_some()
    }

    /// Closes the window: the terminal's side of the pty goes (every copy of it).
    fn hang_up(&mut self) {
        self.closing.store(true, Ordering::Relaxed);
        if let Some(r) = self.reading.take() {
            let _ = r.join();
        }
        drop(self.master.take());
    }

    /// The exit status, waiting at most `limit`.
    fn exit_within(&mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        let until = Instant::now() + limit;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return Some(s);
            }
            if Instant::now() >= until {
                return None;
            }
            while let Ok(bytes) = self.output.try_recv() {
                self.out.extend_from_slice(&bytes);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Asserts that the program exits with 0 within `limit` (not by a signal).
    fn ends_well_within(&mut self, limit: Duration, what: &str) {
        let status = self
            .exit_within(limit)
            .unwrap_or_else(|| panic!("{what}: still running after {limit:?}"));
        assert!(
            status.success(),
            "{what}: ended with {status:?} (signal {:?})",
            status.signal()
        );
    }
}

fn find(hay: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    hay.get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|p| p + from)
}

/// A fresh folder holding soft-shadows.ray, its `Render` at `size` (None: as bundled).
fn scene_dir(name: &str, size: Option<(u32, u32)>) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("turboray-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("soft.ray");
    let mut text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/soft-shadows.ray"
    ))
    .unwrap();
    if let Some((w, h)) = size {
        let bundled = r#"width="640" height="480""#;
        assert!(text.contains(bundled), "soft-shadows.ray is 640×480");
        text = text.replace(bundled, &format!(r#"width="{w}" height="{h}""#));
    }
    std::fs::write(&scene, text).unwrap();
    (dir, scene)
}

#[test]
fn kitty_images_are_sent_before_the_synchronized_update_that_shows_them() {
    let (dir, scene) = scene_dir("kitty-pty", None);
    let mut studio = OnPty::start(
        &[
            "studio",
            scene.to_str().unwrap(),
            "--graphics",
            "kitty",
            "--no-poll",
            "--out-dir",
            dir.to_str().unwrap(),
        ],
        &dir,
    );
    // Until three images have come, or 60 s.
    let deadline = Instant::now() + Duration::from_secs(60);
    let (mut seen, mut scanned) = (0, 0);
    while Instant::now() < deadline && seen < 3 {
        studio.read_for(Duration::from_millis(200));
        let out = &studio.out;
        // A transmission is hundreds of chunks: the first one names the image.
        while let Some(p) = find(out, IMAGE, scanned) {
            if out.len() < p + 64 {
                break;
            }
            seen += out[p..].starts_with(TRANSMIT) as usize;
            scanned = p + IMAGE.len();
        }
    }
    // Pin B and show A and B side by side: the image moves, so the screen is cleared
    // and drawn again, still without asking the terminal anything (this pty answers
    // nothing, as kitty answers nothing before a synchronized update ends).
    let before = studio.out.len();
    for key in [b"b", b"|", b"|"] {
        studio.key(key);
        studio.read_for(Duration::from_millis(700));
    }
    assert!(
        studio.child.try_wait().unwrap().is_none(),
        "the studio ended on b and |"
    );
    assert!(
        find(&studio.out, CURSOR_QUERY, before).is_none(),
        "asked for the cursor"
    );
    assert!(
        find(&studio.out, b"\x1b[2J", before).is_some(),
        "the screen is cleared for the side by side"
    );
    studio.key(b"q");
    assert!(
        studio.exit_within(Duration::from_secs(10)).is_some(),
        "the studio did not quit on q"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let out = &studio.out;
    assert!(seen >= 3, "{seen} images in {} bytes", out.len());

    // No image escape inside a synchronized update; each transmission followed by an
    // update that draws placeholders.
    let mut at = 0;
    let mut updates = 0;
    while let Some(begin) = find(out, BEGIN, at) {
        let end = find(out, END, begin).expect("every update ends");
        let update = &out[begin..end];
        assert!(
            find(update, IMAGE, 0).is_none(),
            "an image escape inside the update at byte {begin}"
        );
        updates += 1;
        at = end;
    }
    assert!(updates >= 3, "{updates} updates");
    // (The query's own kitty escapes come before any update.)
    let first = find(out, TRANSMIT, 0).unwrap();
    let next = find(out, BEGIN, first).expect("an update after the first image");
    let end = find(out, END, next).unwrap();
    assert!(
        find(&out[next..end], PLACEHOLDER, 0).is_some(),
        "the update after an image draws its placeholders"
    );
}

/// A closed window must not lose a queued render: the studio finishes it, writes its
/// image, and only then ends (with success: nothing failed that the user asked for).
#[test]
fn a_render_queued_before_the_window_closes_is_finished_and_written() {
    // Large enough that the render is still running when the window goes.
    let (dir, scene) = scene_dir("hangup-studio", Some((1600, 1200)));
    let out_dir = dir.join("renders");
    let mut studio = OnPty::start(
        &[
            "studio",
            scene.to_str().unwrap(),
            "--graphics",
            "halfblocks",
            "--out-dir",
            out_dir.to_str().unwrap(),
        ],
        &dir,
    );
    assert!(
        studio.read_until("spp".as_bytes(), Duration::from_secs(60)),
        "no preview came"
    );
    studio.key(b"\r");
    assert!(
        studio.read_until("queued".as_bytes(), Duration::from_secs(30)),
        "the render was not queued"
    );
    let png = out_dir.join("soft-001.png");
    assert!(
        !png.exists(),
        "the render was done before the window closed: the test needs a larger one"
    );
    studio.hang_up();
    studio.ends_well_within(Duration::from_secs(120), "the studio, its render done");
    let size = image::image_dimensions(&png).unwrap_or_else(|e| panic!("{png:?}: {e}"));
    assert_eq!(size, (1600, 1200));
    let _ = std::fs::remove_dir_all(&dir);
}

/// With nothing queued, the game ends at once when its window closes (not killed by the
/// signal, so that its kitty images' shared memory is removed on the way out).
#[test]
fn the_game_ends_cleanly_when_its_window_closes() {
    let (dir, _) = scene_dir("hangup-game", None);
    let mut game = OnPty::start(&["billiard", "--graphics", "halfblocks"], &dir);
    assert!(
        game.read_until("help".as_bytes(), Duration::from_secs(60)),
        "the game did not draw"
    );
    game.hang_up();
    game.ends_well_within(Duration::from_secs(10), "the game, hung up");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `kill` (SIGTERM) ends the studio at once with its terminal given back: the alternate
/// screen left (and raw mode with it), not a terminal left raw by a killed process.
#[test]
fn a_signal_to_stop_gives_the_terminal_back() {
    let (dir, scene) = scene_dir("sigterm-studio", None);
    let mut studio = OnPty::start(
        &[
            "studio",
            scene.to_str().unwrap(),
            "--graphics",
            "halfblocks",
        ],
        &dir,
    );
    assert!(
        studio.read_until("spp".as_bytes(), Duration::from_secs(60)),
        "no preview came"
    );
    let before = studio.out.len();
    // SAFETY: a signal to our own child, which has not been waited for.
    unsafe { libc::kill(studio.child.id() as i32, libc::SIGTERM) };
    studio.ends_well_within(Duration::from_secs(10), "the studio, on SIGTERM");
    studio.read_for(Duration::from_millis(200));
    assert!(
        find(&studio.out, b"\x1b[?1049l", before).is_some(),
        "the alternate screen was not left"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
