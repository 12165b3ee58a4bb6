//! The studio end to end, as a person uses it: the real binary in tmux, driven with
//! send-keys and read with capture-pane.

use std::path::PathBuf;
mod tmux;

use std::process::Command;
use std::time::{Duration, Instant};
use tmux::Session;

/// The sharp-shadow scene with its floor (most of the picture) in `color`. (Its camera sees
/// no background, so the floor is what an edit must change.)
fn scene(color: &str) -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/sharp-shadows.ray"
    ))
    .unwrap()
    .replace(
        r#"<Diffuse r="0.10" g="0.45" b="0.15"/>"#,
        &format!(r#"<Diffuse {color}/>"#),
    )
    .replace(r#"width="640" height="480""#, r#"width="320" height="240""#)
}

/// soft-shadows.ray with antialiasing and depth of field, small: every pixel is a Monte
/// Carlo estimate, so a queued render equals the CLI's only if both use the same samples.
fn stochastic_scene() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/soft-shadows.ray"
    ))
    .unwrap()
    .replace(
        r#"<Render width="640" height="480" depth="3">"#,
        r#"<Render width="96" height="72" depth="3" aa="1">
    <DepthOfField distance="62" samples="4" fnumber="2"/>"#,
    )
}

/// Sums of the red, green and blue components of every truecolor escape in the preview.
fn channel_sums(colors: &str) -> [u64; 3] {
    let mut sums = [0u64; 3];
    for part in colors.split("8;2;").skip(1) {
        let v: Vec<u64> = part
            .split(|c: char| !c.is_ascii_digit())
            .take(3)
            .filter_map(|x| x.parse().ok())
            .collect();
        if v.len() == 3 {
            for k in 0..3 {
                sums[k] += v[k];
            }
        }
    }
    sums
}

/// The preview pane's cells: per row (half-block rows only), each cell's (foreground,
/// background) colour as tmux's capture shows them.
type Rgb = [u8; 3];
fn preview_cells(s: &Session) -> Vec<Vec<(Rgb, Rgb)>> {
    let mut rows = Vec::new();
    for line in s.screen_colors().lines().filter(|l| l.contains('▀')) {
        let (mut fg, mut bg) = ([0u8; 3], [0u8; 3]);
        let mut row = Vec::new();
        let mut rest = line;
        while let Some(c) = rest.chars().next() {
            if let Some(sgr) = rest.strip_prefix("\x1b[") {
                let end = sgr.find('m').unwrap_or(sgr.len());
                let v: Vec<u32> = sgr[..end]
                    .split(';')
                    .filter_map(|x| x.parse().ok())
                    .collect();
                let mut i = 0;
                while i < v.len() {
                    match v[i] {
                        38 | 48 if v.get(i + 1) == Some(&2) && i + 4 < v.len() => {
                            let c = [v[i + 2] as u8, v[i + 3] as u8, v[i + 4] as u8];
                            if v[i] == 38 {
                                fg = c
                            } else {
                                bg = c
                            }
                            i += 5;
                        }
                        _ => i += 1,
                    }
                }
                rest = &sgr[(end + 1).min(sgr.len())..];
                continue;
            }
            if c == '▀' {
                row.push((fg, bg));
            }
            rest = &rest[c.len_utf8()..];
        }
        rows.push(row);
    }
    rows
}

/// Zoom in and pan (the pixels change, the title says the window), show the finished job,
/// pin it as B, and toggle an effect: A changes, B right of the wipe does not.
fn zoom_view_and_compare(s: &Session) {
    let title = |t: &str| t.lines().next().unwrap_or("").to_string();
    let settle = || {
        let t = Instant::now();
        loop {
            let a = preview_cells(s);
            std::thread::sleep(Duration::from_millis(400));
            if preview_cells(s) == a {
                return a;
            }
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "the preview never settled"
            );
        }
    };
    // Waits for the pixels to change from `from` (what a key asked for), then to settle.
    let changed = |what: &str, from: &Vec<Vec<(Rgb, Rgb)>>| {
        let t = Instant::now();
        while preview_cells(s) == *from {
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "{what} changed no pixel"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        settle()
    };
    let whole = settle();
    s.keys("z");
    let zoomed_title = s.wait("the zoom", 10, |t| title(t).contains("×2 at"));
    let zoomed = changed("zooming in", &whole);
    s.keys("Left");
    s.wait("the pan", 10, |t| {
        title(t).contains("×2 at") && title(t) != title(&zoomed_title)
    });
    let panned = changed("panning", &zoomed);
    // The studio asked for the mouse, and a drag (SGR reports, as the terminal then writes
    // them) moves the window back right: the image follows the pointer leftwards.
    let flags = s.tmux(&["display", "-p", "-t", &s.name, "#{mouse_any_flag}"]);
    assert_eq!(flags.trim(), "1", "mouse reporting is on");
    let before = title(&s.screen());
    s.tmux(&["send-keys", "-t", &s.name, "-l", "\x1b[<0;40;10M"]);
    s.tmux(&["send-keys", "-t", &s.name, "-l", "\x1b[<32;20;10M"]);
    s.tmux(&["send-keys", "-t", &s.name, "-l", "\x1b[<0;20;10m"]);
    s.wait("the drag", 10, |t| {
        title(t).contains("×2 at") && title(t) != before
    });
    changed("dragging", &panned);
    s.keys("0");
    s.wait("the whole frame", 10, |t| !title(t).contains("×2"));

    // The finished job, with its stats under the pane.
    s.keys("v");
    // (Waited for with its stats: a capture can fall between a frame's first and last row.)
    s.wait("the finished render with its stats", 10, |t| {
        title(t).contains("s-001.png · Esc back") && t.contains("rays · err")
    });
    s.keys("b");
    s.wait("B pinned", 10, |t| t.contains("B s-001.png"));
    s.keys("Escape");
    s.wait("A live against B", 10, |t| t.contains("A live"));
    let before = settle();
    // The white divider column: A to its left, B to its right.
    let split = before[0]
        .iter()
        .position(|&(f, b)| f == [255; 3] && b == [255; 3])
        .expect("the wipe's divider");
    let halves = |cells: &Vec<Vec<(Rgb, Rgb)>>| {
        let a: Vec<_> = cells.iter().map(|r| r[..split].to_vec()).collect();
        let b: Vec<_> = cells.iter().map(|r| r[split..].to_vec()).collect();
        (a, b)
    };
    s.keys("d");
    s.wait("depth of field off", 10, |t| {
        t.lines()
            .find(|l| l.contains("d depth of field"))
            .is_some_and(|l| l.contains(" off"))
    });
    let after = changed("the toggle", &before);
    let ((a0, b0), (a1, b1)) = (halves(&before), halves(&after));
    assert!(a0 != a1, "the toggle changes A");
    assert!(b0 == b1, "the toggle leaves B as it was");
    s.keys("b");
    s.wait("B unpinned", 10, |t| !t.contains("A live"));
}

fn preview_colors(s: &Session) -> String {
    // Only the preview pane's escapes: the lines carry the half-blocks.
    s.screen_colors()
        .lines()
        .filter(|l| l.contains('▀'))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn studio_in_tmux() {
    if Command::new("tmux").arg("-V").output().is_err() {
        panic!("tmux is needed for this test (.ci/run installs it)");
    }
    let dir: PathBuf = std::env::temp_dir().join(format!("turboray-tmux-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("s.ray");
    std::fs::write(&file, scene(r#"r="0.9" g="0.1" b="0.1""#)).unwrap();
    let bin = env!("CARGO_BIN_EXE_turboray");
    let s = Session {
        name: format!("turboray-{}", std::process::id()),
    };
    let cmd = format!(
        // No polling: every change below must come through the file-system watcher.
        "cd {} && COLORTERM=truecolor {} studio s.ray --threads 1 --no-poll",
        dir.display(),
        bin
    );
    let ok = Command::new("tmux")
        .args([
            "new-session",
            "-d",
            "-s",
            &s.name,
            "-x",
            "100",
            "-y",
            "30",
            &cmd,
        ])
        .status()
        .unwrap();
    assert!(ok.success());

    // The first preview appears.
    s.wait("first preview", 20, |t| {
        t.contains('▀') && t.contains("watching")
    });
    // The terminal's questions did not become the pane's title.
    let title = s.tmux(&["display-message", "-p", "-t", &s.name, "#{pane_title}"]);
    assert!(!title.contains("Gi="), "pane title {title:?}");
    let red = channel_sums(&preview_colors(&s));
    assert!(red[0] > 2 * red[2], "a red floor: {red:?}");

    // An edit changes it: the floor turns blue.
    std::fs::write(&file, scene(r#"r="0.1" g="0.1" b="0.9""#)).unwrap();
    let t = Instant::now();
    loop {
        let c = channel_sums(&preview_colors(&s));
        if c[2] > 2 * c[0] {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the edit did not change the preview: {c:?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Let refinement finish before the image is compared below.
    s.wait("the blue preview to converge", 20, |t| {
        t.contains("error 0.00 %")
    });
    // And the screen to settle (a capture can fall between a frame's writes).
    let t = Instant::now();
    let blue = loop {
        let a = preview_colors(&s);
        std::thread::sleep(Duration::from_millis(300));
        if preview_colors(&s) == a {
            break a;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the preview never settled"
        );
    };

    // An invalid edit shows FILE:LINE:COL and keeps the last good preview.
    std::fs::write(
        &file,
        scene(r#"r="0.1" g="0.1" b="0.9""#).replace(
            r#"<Sphere radius="2.85" material="red">"#,
            r#"<Sphere radius="2.85" material="rde">"#,
        ),
    )
    .unwrap();
    let screen = s.wait("the error line", 20, |t| {
        t.contains("undefined material `rde`")
    });
    let err_line = screen
        .lines()
        .find(|l| l.contains("undefined material"))
        .unwrap();
    assert!(
        err_line.contains("s.ray:") && err_line.contains(":38:27:"),
        "{err_line}"
    );
    assert_eq!(
        preview_colors(&s),
        blue,
        "the last good preview stays on screen"
    );

    // A save by rename (write a temporary file, rename it over the scene) is picked up.
    let tmp = dir.join(".s.ray.swp");
    std::fs::write(&tmp, scene(r#"r="0.1" g="0.8" b="0.1""#)).unwrap();
    std::fs::rename(&tmp, &file).unwrap();
    s.wait("recovery after the rename", 20, |t| {
        t.contains("watching") && !t.contains("undefined material")
    });
    let t = Instant::now();
    loop {
        let c = channel_sums(&preview_colors(&s));
        if c[1] > 2 * c[0] && c[1] > 2 * c[2] {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the renamed file did not change the preview: {c:?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }

    // A hotkey changes the stats.
    let five_d_on = |t: &str| {
        t.lines()
            .find(|l| l.contains("5 5D"))
            .map(|l| l.contains(" on "))
            .unwrap_or(false)
    };
    assert!(!five_d_on(&s.screen()));
    s.keys("5");
    s.wait("5D on", 10, five_d_on);
    s.keys("5");
    s.wait("5D off", 10, |t| !five_d_on(t));

    // A queued render writes a PNG equal to the CLI's, on a scene where every pixel is a
    // Monte Carlo estimate (soft shadows, antialiasing, depth of field).
    std::fs::write(&file, stochastic_scene()).unwrap();
    s.wait("the stochastic scene", 20, |t| {
        t.lines()
            .find(|l| l.contains("d depth of field"))
            .is_some_and(|l| l.contains(" on "))
    });
    s.keys("Enter");
    s.wait("the job to finish", 120, |t| t.contains("s-001.png done"));
    let cli = dir.join("cli.png");
    let o = Command::new(bin)
        .arg("render")
        .arg(&file)
        .arg("-o")
        .arg(&cli)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success());
    let (job, cli) = (
        std::fs::read(dir.join("s-001.png")).unwrap(),
        std::fs::read(&cli).unwrap(),
    );
    assert!(job == cli, "the studio's render differs from the CLI's");

    zoom_view_and_compare(&s);

    // Quit restores the terminal and ends the program.
    s.keys("q");
    let t = Instant::now();
    while s.alive() && s.screen().contains("watching") {
        assert!(t.elapsed() < Duration::from_secs(10), "q did not quit");
        std::thread::sleep(Duration::from_millis(100));
    }
}
