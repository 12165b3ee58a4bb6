//! The studio without a terminal: its state machine, the toggles, and the layout drawn on
//! ratatui's TestBackend.

#[path = "../../tests/common/mod.rs"]
mod common;
use common::parse;
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use ratatui::Terminal;
use std::sync::Arc;
use turboray_cli::studio::app::{Action, App, JobState, KeyInput};
use turboray_cli::studio::preview::{ColorMode, Preview, PreviewImage};
use turboray_cli::studio::toggles::{Effect, Toggles};

fn scene_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/motion-mask.ray"
    ))
    .unwrap()
}

fn app_with_scene(dir: &std::path::Path) -> App {
    let mut app = App::new(
        dir.join("scene.ray"),
        dir.to_path_buf(),
        ColorMode::TrueColor,
    );
    app.desc = Some(Arc::new(parse(&scene_text())));
    app
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("turboray-studio-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn effect_keys_toggle_only_what_the_scene_uses() {
    let d = tmpdir("keys");
    let mut app = app_with_scene(&d);
    // motion-mask.ray uses AA, soft shadows, motion blur and the mask, but no DOF.
    assert_eq!(
        app.on_key(KeyInput::Char('a')),
        vec![Action::RestartPreview]
    );
    assert!(!app.toggles.is_on(Effect::Antialiasing));
    assert_eq!(app.on_key(KeyInput::Char('d')), vec![]);
    assert!(app.toggles.is_on(Effect::DepthOfField));
    assert_eq!(
        app.on_key(KeyInput::Char('f')),
        vec![Action::RestartPreview]
    );
    assert_eq!(
        app.on_key(KeyInput::Char('a')),
        vec![Action::RestartPreview]
    );
    assert!(app.toggles.is_on(Effect::Antialiasing));
    assert_eq!(app.on_key(KeyInput::Char('z')), vec![]);
}

#[test]
fn toggles_change_a_copy_of_the_description() {
    let desc = parse(&scene_text());
    let mut t = Toggles::default();
    let (same, o) = t.apply(&desc);
    assert_eq!(same, desc);
    assert_eq!(o, turboray::render::RenderOptions::default());
    for e in [
        Effect::Antialiasing,
        Effect::MotionMask,
        Effect::FiveD,
        Effect::KdTree,
        Effect::SoftShadows,
    ] {
        t.toggle(e);
    }
    let (d, o) = t.apply(&desc);
    assert!(!d.render.aa && d.render.raytrace5d && !d.render.kdtree);
    assert!(!d.render.motion_blur.as_ref().unwrap().fast);
    assert!(!o.soft_shadows);
    t.toggle(Effect::MotionBlur);
    assert!(t.apply(&desc).0.render.motion_blur.is_none());
    // The original is untouched.
    assert!(desc.render.aa && desc.render.motion_blur.as_ref().unwrap().fast);
}

#[test]
fn queue_names_never_overwrite_and_cancel_marks_the_job() {
    let d = tmpdir("queue");
    std::fs::write(d.join("scene-001.png"), b"earlier").unwrap();
    let mut app = app_with_scene(&d);
    let a = app.on_key(KeyInput::Enter);
    let b = app.on_key(KeyInput::Enter);
    let out = |v: &[Action]| match &v[0] {
        Action::QueueJob { output, .. } => output.clone(),
        other => panic!("{other:?}"),
    };
    assert_eq!(out(&a), d.join("scene-002.png"));
    assert_eq!(out(&b), d.join("scene-003.png"));
    assert_eq!(app.selected, 1);
    assert_eq!(app.on_key(KeyInput::Char('x')), vec![Action::CancelJob(2)]);
    assert_eq!(app.jobs[1].state, JobState::Cancelled);
    // A late report from the worker does not revive a cancelled job.
    app.set_job_state(
        2,
        JobState::Running {
            done: 0.5,
            eta_s: None,
        },
    );
    assert_eq!(app.jobs[1].state, JobState::Cancelled);
    assert_eq!(app.on_key(KeyInput::Up), vec![]);
    assert_eq!(app.selected, 0);
}

#[test]
fn quitting_with_unfinished_jobs_asks_first() {
    let d = tmpdir("quit");
    let mut app = app_with_scene(&d);
    app.on_key(KeyInput::Enter);
    assert_eq!(app.on_key(KeyInput::Char('q')), vec![]);
    assert!(app.confirm_quit);
    assert_eq!(app.on_key(KeyInput::Char('n')), vec![]);
    assert!(!app.confirm_quit);
    app.on_key(KeyInput::Char('q'));
    assert_eq!(app.on_key(KeyInput::Char('q')), vec![Action::Quit]);
    let mut idle = app_with_scene(&d);
    assert_eq!(idle.on_key(KeyInput::Char('q')), vec![Action::Quit]);
}

fn screen(app: &App, w: u16, h: u16) -> (Vec<String>, ratatui::buffer::Buffer) {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| app.draw(f)).unwrap();
    let buf = t.backend().buffer().clone();
    let lines = (0..h)
        .map(|y| {
            (0..w)
                .map(|x| buf[(x, y)].symbol().to_string())
                .collect::<String>()
        })
        .collect();
    (lines, buf)
}

#[test]
fn layout_at_80x24_shows_preview_stats_effects_and_status() {
    let d = tmpdir("layout");
    let mut app = app_with_scene(&d);
    app.image = PreviewImage {
        width: 4,
        height: 2,
        rgb: vec![
            255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255, 10, 20, 30, 40, 50, 60, 70, 80, 90, 1,
            2, 3,
        ],
    };
    app.stats.counters.primary = 1234;
    app.stats.spp = 16.0;
    let (lines, buf) = screen(&app, 80, 24);
    assert!(lines[0].starts_with("┌ scene.ray "), "{}", lines[0]);
    assert!(lines[0].contains("┌ stats "));
    assert!(lines
        .iter()
        .any(|l| l.contains("primary") && l.contains("1234")));
    assert!(lines
        .iter()
        .any(|l| l.contains("a antialiasing") && l.contains("on")));
    assert!(lines
        .iter()
        .any(|l| l.contains("d depth of field") && l.contains("n/a")));
    assert!(lines[23].starts_with("watching · 16 spp"), "{}", lines[23]);
    // The 4×2 image is one row of half-blocks, centred in the preview pane: top pixels
    // in the foreground, bottom pixels in the background.
    let row: Vec<(u16, u16)> = (0..80)
        .flat_map(|x| (0..24).map(move |y| (x, y)))
        .filter(|&(x, y)| buf[(x, y)].symbol() == "▀")
        .collect();
    assert_eq!(row.len(), 4);
    let (x0, y0) = row[0];
    assert_eq!(buf[(x0, y0)].fg, Color::Rgb(255, 0, 0));
    assert_eq!(buf[(x0, y0)].bg, Color::Rgb(10, 20, 30));
    assert_eq!(buf[(x0 + 3, y0)].bg, Color::Rgb(1, 2, 3));
}

#[test]
fn errors_and_help_are_shown() {
    let d = tmpdir("err");
    let mut app = app_with_scene(&d);
    app.error = Some("error: scene.ray:3:7: unknown element <Sphree>".into());
    let (lines, _) = screen(&app, 80, 24);
    assert!(lines[23].starts_with("error: scene.ray:3:7:"));
    app.on_key(KeyInput::Char('?'));
    let (lines, _) = screen(&app, 100, 30);
    assert!(lines
        .iter()
        .any(|l| l.contains("Enter  queue a full render")));
    assert!(lines.iter().any(|l| l.contains("5  toggle 5D")));
    // Any key closes the help without acting.
    assert_eq!(app.on_key(KeyInput::Char('a')), vec![]);
    assert!(!app.help);
}

#[test]
fn preview_falls_back_to_256_colours() {
    let img = PreviewImage {
        width: 1,
        height: 2,
        rgb: vec![255, 0, 0, 0, 0, 0],
    };
    let mut buf = ratatui::buffer::Buffer::empty(ratatui::layout::Rect::new(0, 0, 1, 1));
    ratatui::widgets::Widget::render(
        Preview {
            image: &img,
            mode: ColorMode::Ansi256,
        },
        buf.area,
        &mut buf,
    );
    assert_eq!(buf[(0, 0)].fg, Color::Indexed(196));
    assert_eq!(buf[(0, 0)].bg, Color::Indexed(16));
}

#[test]
fn capped_preview_keeps_glossy_and_translucent_lobes_distributed() {
    // One sample per effect must still be drawn from the lobe, or the preview would show
    // a sharp mirror where the file asks for a glossy one.
    use turboray::render::{render, RenderJob, RenderScene};
    for name in ["glossy.ray", "matte-glass.ray"] {
        let desc = turboray::format::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../scenes")
                .join(name),
        )
        .unwrap();
        let (d, o) = turboray_cli::studio::worker::preview_desc(&desc, &Toggles::default(), 64, 48);
        let scene = RenderScene::build(&d, &o);
        let pass = |pass| {
            let job = RenderJob {
                threads: 2,
                pass,
                ..RenderJob::default()
            };
            render(&scene, &job).unwrap().film
        };
        let (a, b) = (pass(0), pass(1));
        assert_ne!(a, b, "{name}: passes must differ (the lobe is sampled)");
    }
}
