//! The studio's kitty images as the terminal receives them: the real binary on a
//! pseudo-terminal that reports its pixel size, with `--graphics kitty`, its output read
//! byte for byte. kitty keeps at most 1 MiB of a synchronized update, and a preview's
//! pixels are megabytes: each image must be sent before the update that shows it.
#![cfg(unix)]

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{FromRawFd, RawFd};
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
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
    (master, slave)
}

/// The studio, killed if a failed assertion leaves it running (it would render on).
struct Studio(std::process::Child);

impl Drop for Studio {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn find(hay: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    hay.get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|p| p + from)
}

#[test]
fn kitty_images_are_sent_before_the_synchronized_update_that_shows_them() {
    let dir = std::env::temp_dir().join(format!("turboray-kitty-pty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("soft.ray");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/soft-shadows.ray"),
        &scene,
    )
    .unwrap();
    let (master, slave) = pty();
    // SAFETY: each descriptor is owned by exactly one File (the slave's are duplicates).
    let tty = |fd: RawFd| unsafe { File::from_raw_fd(libc::dup(fd)) };
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_turboray"));
    cmd.args([
        "studio",
        scene.to_str().unwrap(),
        "--graphics",
        "kitty",
        "--no-poll",
    ])
    .arg("--out-dir")
    .arg(&dir)
    .env("TERM", "xterm-256color")
    .env_remove("TMUX")
    .stdin(Stdio::from(tty(slave)))
    .stdout(Stdio::from(tty(slave)))
    .stderr(Stdio::from(tty(slave)));
    // SAFETY: between fork and exec only async-signal-safe calls: a new session whose
    // controlling terminal is the pseudo-terminal (the studio opens /dev/tty).
    unsafe {
        cmd.pre_exec(|| {
            libc::setsid();
            libc::ioctl(0, libc::TIOCSCTTY, 0);
            Ok(())
        });
    }
    let mut child = Studio(cmd.spawn().expect("the studio starts"));
    let child = &mut child.0;
    // SAFETY: the slave is no longer needed here; the master is owned by one File.
    unsafe { libc::close(slave) };
    let mut master = unsafe { File::from_raw_fd(master) };
    let mut reader = master.try_clone().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 1 << 16];
        while let Ok(n) = reader.read(&mut buf) {
            if n == 0 || tx.send(buf[..n].to_vec()).is_err() {
                break;
            }
        }
    });
    // Until three images have come, or 60 s.
    let mut out = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    let (mut seen, mut scanned) = (0, 0);
    while Instant::now() < deadline && seen < 3 {
        if let Ok(bytes) = rx.recv_timeout(Duration::from_millis(200)) {
            out.extend_from_slice(&bytes);
            // A transmission is hundreds of chunks: the first one names the image.
            while let Some(p) = find(&out, IMAGE, scanned) {
                if out.len() < p + 64 {
                    break;
                }
                seen += out[p..].starts_with(TRANSMIT) as usize;
                scanned = p + IMAGE.len();
            }
        }
    }
    // Pin B and show A and B side by side: the image moves, so the screen is cleared
    // and drawn again, still without asking the terminal anything (this pty answers
    // nothing, as kitty answers nothing before a synchronized update ends).
    let before = out.len();
    for key in [b"b", b"|", b"|"] {
        master.write_all(key).unwrap();
        let next = Instant::now() + Duration::from_millis(700);
        while Instant::now() < next {
            if let Ok(bytes) = rx.recv_timeout(Duration::from_millis(50)) {
                out.extend_from_slice(&bytes);
            }
        }
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the studio ended on b and |"
    );
    assert!(
        find(&out, CURSOR_QUERY, before).is_none(),
        "asked for the cursor"
    );
    assert!(
        find(&out, b"\x1b[2J", before).is_some(),
        "the screen is cleared for the side by side"
    );
    master.write_all(b"q").unwrap();
    let quit = Instant::now() + Duration::from_secs(10);
    while child.try_wait().unwrap().is_none() && Instant::now() < quit {
        while let Ok(bytes) = rx.recv_timeout(Duration::from_millis(50)) {
            out.extend_from_slice(&bytes);
        }
    }
    assert!(
        child.try_wait().unwrap().is_some(),
        "the studio did not quit on q"
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(seen >= 3, "{seen} images in {} bytes", out.len());

    // No image escape inside a synchronized update; each transmission followed by an
    // update that draws placeholders.
    let mut at = 0;
    let mut updates = 0;
    while let Some(begin) = find(&out, BEGIN, at) {
        let end = find(&out, END, begin).expect("every update ends");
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
    let first = find(&out, TRANSMIT, 0).unwrap();
    let next = find(&out, BEGIN, first).expect("an update after the first image");
    let end = find(&out, END, next).unwrap();
    assert!(
        find(&out[next..end], PLACEHOLDER, 0).is_some(),
        "the update after an image draws its placeholders"
    );
}
