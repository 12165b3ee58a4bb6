//! The billiard game end to end, as a person plays it: the real binary in tmux, driven with
//! send-keys and read with capture-pane.

use std::path::PathBuf;
mod tmux;

use std::process::Command;
use std::time::{Duration, Instant};
use tmux::Session;

fn render(bin: &str, scene: &PathBuf, out: &PathBuf) -> Vec<u8> {
    let o = Command::new(bin)
        .arg("render")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    image::open(out).unwrap().to_rgb8().into_raw()
}

#[test]
fn billiard_in_tmux() {
    if Command::new("tmux").arg("-V").output().is_err() {
        panic!("tmux is needed for this test (.ci/run installs it)");
    }
    let dir = std::env::temp_dir().join(format!("turboray-game-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_turboray");
    let s = Session {
        name: format!("turboray-game-{}", std::process::id()),
    };
    let cmd = format!(
        "cd {} && COLORTERM=truecolor {bin} billiard --size 120x72",
        dir.display()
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
    s.wait("the table", 10, |t| {
        t.contains("turboray billiard") && t.contains("4 balls")
    });

    // Aim a little up the table, more power, and strike at 8 times real time.
    s.press(&["Left", "Up", "Up", "+", "+", "+"]);
    s.wait("the aim", 5, |t| t.contains("aim      2.0°"));
    // Save the shot, to rebuild the moment headless below.
    s.press(&["w"]);
    s.wait("the saved shot", 5, |t| {
        t.contains("saved") && t.contains("billiard-shot-001.json")
    });
    let before = s.screen_colors();
    s.press(&["Space"]);
    s.wait("playback", 5, |t| t.contains("playing ×8"));
    std::thread::sleep(Duration::from_millis(300));
    assert_ne!(s.screen_colors(), before, "the balls move");
    let end = s.wait("the balls to stop", 30, |t| {
        t.contains("shot 1:") && t.contains("events")
    });
    assert!(end.contains("shot 2 · 4 balls"), "{end}");

    // The render dialog: a preview, scrubbing, a queued render.
    s.press(&["r"]);
    s.wait("the dialog's preview", 30, |t| {
        t.contains("render a moment") && t.contains("spp")
    });
    s.press(&["Right", "Right", "Right"]);
    s.wait("the scrubbed moment", 10, |t| t.contains("t 0.400"));
    s.press(&["Enter"]);
    let done = s.wait("the render", 120, |t| {
        t.contains("done") && t.contains("billiard-moment-001.png")
    });
    assert!(!done.contains("failed"), "{done}");
    // Esc closes the dialog whatever its state; a lone Esc from send-keys was once lost on a
    // loaded CI machine, so it is sent again (harmless on the table) before failing.
    let back = |t: &str| t.contains("turboray billiard");
    for _ in 0..3 {
        s.press(&["Escape"]);
        if s.poll(4, back).is_some() {
            break;
        }
    }
    s.wait("the table again", 1, back);
    s.press(&["q"]);
    let t = Instant::now();
    while s.alive() {
        assert!(t.elapsed() < Duration::from_secs(10), "q did not quit");
        std::thread::sleep(Duration::from_millis(100));
    }

    // The PNG and its scene are there; the scene parses, moves, and the picture shows the
    // blur: rendered without its MotionBlur it differs by much more than noise.
    let png = dir.join("billiard-moment-001.png");
    let ray = dir.join("billiard-moment-001.ray");
    let text = std::fs::read_to_string(&ray).unwrap();
    assert!(text.contains("<Motion>") && text.contains("<MotionBlur"));
    let blurred = image::open(&png).unwrap().to_rgb8().into_raw();
    let again = render(bin, &ray, &dir.join("again.png"));
    assert_eq!(
        again, blurred,
        "the queued render is the CLI's render of its scene"
    );
    // The same moment exported headless from the saved shot is the same scene; without a
    // shutter it is the still the blur is measured against.
    let export = |shutter: &str, out: &PathBuf| {
        let o = Command::new(bin)
            .args(["billiard", "--shot"])
            .arg(dir.join("billiard-shot-001.json"))
            .arg("--export")
            .arg(out)
            .args(["--moment", "0.4", "--shutter", shutter, "--size", "120x72"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let headless = dir.join("headless.ray");
    export("0.1", &headless);
    assert_eq!(std::fs::read_to_string(&headless).unwrap(), text);
    // The blur is the shutter's average: the picture is much closer to the mean of stills
    // taken across the shutter than to the still at its close (soft-shadow noise is in
    // both comparisons alike).
    let still_at = |t: f64, k: usize| {
        let out = dir.join(format!("still-{k}.ray"));
        let o = Command::new(bin)
            .args(["billiard", "--shot"])
            .arg(dir.join("billiard-shot-001.json"))
            .arg("--export")
            .arg(&out)
            .args(["--moment", &format!("{t}"), "--size", "120x72"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        render(bin, &out, &dir.join(format!("still-{k}.png")))
    };
    let close = still_at(0.4, 99);
    let n = 8;
    let stills: Vec<Vec<u8>> = (0..n)
        .map(|k| still_at(0.3 + 0.1 * (k as f64 + 0.5) / n as f64, k))
        .collect();
    // Only where the ball passed: the stills disagree there by far more than noise.
    let swept: Vec<usize> = (0..close.len())
        .filter(|&i| {
            let (lo, hi) = stills
                .iter()
                .fold((255u8, 0u8), |(lo, hi), s| (lo.min(s[i]), hi.max(s[i])));
            hi - lo > 60
        })
        .collect();
    assert!(
        swept.len() >= 10,
        "the ball sweeps {} pixel channels",
        swept.len()
    );
    let mean = |i: usize| stills.iter().map(|s| s[i] as f64).sum::<f64>() / n as f64;
    let to_mean: f64 = swept
        .iter()
        .map(|&i| (blurred[i] as f64 - mean(i)).abs())
        .sum();
    let to_close: f64 = swept
        .iter()
        .map(|&i| (blurred[i] as f64 - close[i] as f64).abs())
        .sum();
    assert!(
        to_mean < 0.5 * to_close,
        "blurred vs the shutter's mean {to_mean}, vs the still at the close {to_close}"
    );
}
