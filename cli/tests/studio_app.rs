//! The studio without a terminal: its state machine (events in, effects out), the
//! toggles, the job naming rule, and the screens drawn on ratatui's TestBackend (snapshots).

#[path = "../../tests/common/mod.rs"]
mod common;
use common::parse;
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use ratatui::Terminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use turboray_cli::studio::app::{App, Watching, RETRY_AFTER};
use turboray_cli::studio::event::{Calibration, Effect, Event, JobState, KeyInput, PreviewStats};
use turboray_cli::studio::preview::{ColorMode, Preview, PreviewImage};
use turboray_cli::studio::toggles::{Effect as Toggle, Toggles};

fn scene_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/motion-mask.ray"
    ))
    .unwrap()
}

const WATCHING: Watching = Watching {
    notifications: true,
    poll: Some(Duration::from_secs(1)),
};

/// An app that has loaded motion-mask.ray, with the effects of doing so.
fn loaded(t0: Instant) -> (App, Vec<Effect>) {
    let mut app = App::new(
        PathBuf::from("/s/scene.ray"),
        ColorMode::TrueColor,
        WATCHING,
    );
    assert_eq!(
        app.update(Event::Started, t0),
        vec![Effect::CheckFiles { contents: true }]
    );
    let fx = app.update(Event::Loaded(Ok(Arc::new(parse(&scene_text())))), t0);
    (app, fx)
}

fn is_preview(e: &Effect) -> bool {
    matches!(e, Effect::RenderPreview { .. })
}

#[test]
fn loading_restarts_the_preview_and_an_error_keeps_the_last_scene() {
    let t0 = Instant::now();
    let (mut app, fx) = loaded(t0);
    assert_eq!(fx.len(), 1);
    let Effect::RenderPreview {
        generation,
        width,
        height,
        ..
    } = &fx[0]
    else {
        panic!("{fx:?}")
    };
    assert_eq!(*generation, 1);
    // The 640×480 scene fitted into the default 80×24 terminal's preview pane.
    assert_eq!((*width, *height), (46, 34));
    let fx = app.update(Event::Loaded(Err("s.ray:3:7: bad".into())), t0);
    assert!(fx.is_empty());
    assert_eq!(app.error(), Some("error: s.ray:3:7: bad"));
    assert!(app.desc().is_some(), "the last good scene stays");
    // The refused read is tried once more a moment later (a save may have been half done).
    assert!(app.update(Event::Tick, t0 + RETRY_AFTER / 2).is_empty());
    assert_eq!(
        app.update(Event::Tick, t0 + RETRY_AFTER),
        vec![Effect::CheckFiles { contents: true }]
    );
    // Polling: sizes and times every second, contents only after a notification.
    assert_eq!(
        app.update(Event::Tick, t0 + Duration::from_secs(1)),
        vec![Effect::CheckFiles { contents: false }]
    );
    assert_eq!(
        app.update(Event::FileChanged, t0),
        vec![Effect::CheckFiles { contents: true }]
    );
}

#[test]
fn previews_of_older_generations_are_ignored() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    let fx = app.update(Event::Key(KeyInput::Char('a')), t0);
    assert!(fx.iter().any(is_preview));
    assert_eq!(app.generation(), 2);
    let image = PreviewImage {
        width: 1,
        height: 1,
        rgb: vec![9, 9, 9],
    };
    app.update(
        Event::Preview {
            generation: 1,
            image: image.clone(),
            stats: Box::default(),
        },
        t0,
    );
    assert_eq!(app.image(), &PreviewImage::default());
    app.update(
        Event::Preview {
            generation: 2,
            image: image.clone(),
            stats: Box::default(),
        },
        t0,
    );
    assert_eq!(app.image(), &image);
}

#[test]
fn a_resize_restarts_the_preview_once_it_settles() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    let resize = Event::Resize {
        width: 120,
        height: 40,
    };
    assert!(app.update(resize.clone(), t0).is_empty());
    assert!(app
        .update(resize, t0 + Duration::from_millis(50))
        .is_empty());
    assert!(app
        .update(Event::Tick, t0 + Duration::from_millis(120))
        .is_empty());
    let fx = app.update(Event::Tick, t0 + Duration::from_millis(150));
    assert!(
        matches!(
            fx.as_slice(),
            [Effect::RenderPreview {
                width: 86,
                height: 64,
                ..
            }]
        ),
        "{fx:?}"
    );
}

#[test]
fn effect_keys_toggle_only_what_the_scene_uses() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    // motion-mask.ray uses AA, soft shadows, motion blur and the mask, but no DOF.
    assert!(app
        .update(Event::Key(KeyInput::Char('a')), t0)
        .iter()
        .any(is_preview));
    assert!(!app.toggles().is_on(Toggle::Antialiasing));
    assert!(app.update(Event::Key(KeyInput::Char('d')), t0).is_empty());
    assert!(app.toggles().is_on(Toggle::DepthOfField));
    assert!(app
        .update(Event::Key(KeyInput::Char('f')), t0)
        .iter()
        .any(is_preview));
    assert!(app
        .update(Event::Key(KeyInput::Char('a')), t0)
        .iter()
        .any(is_preview));
    assert!(app.toggles().is_on(Toggle::Antialiasing));
    assert!(app.update(Event::Key(KeyInput::Char('j')), t0).is_empty());
}

#[test]
fn toggles_change_a_copy_of_the_description() {
    let desc = parse(&scene_text());
    let mut t = Toggles::default();
    let (same, o) = t.apply(&desc);
    assert_eq!(same, desc);
    assert_eq!(o, turboray::render::RenderOptions::default());
    for e in [
        Toggle::Antialiasing,
        Toggle::MotionMask,
        Toggle::FiveD,
        Toggle::Accel,
        Toggle::SoftShadows,
    ] {
        t.toggle(e);
    }
    let (d, o) = t.apply(&desc);
    assert!(!d.render.aa && d.render.raytrace5d);
    assert_eq!(d.render.accel, turboray::accel::AccelKind::KdTree);
    t.toggle(Toggle::Accel);
    assert_eq!(
        t.apply(&desc).0.render.accel,
        turboray::accel::AccelKind::None
    );
    t.toggle(Toggle::Accel);
    assert_eq!(t.apply(&desc).0.render.accel, desc.render.accel);
    assert!(!d.render.motion_blur.as_ref().unwrap().fast);
    assert!(!o.soft_shadows);
    t.toggle(Toggle::MotionBlur);
    assert!(t.apply(&desc).0.render.motion_blur.is_none());
    // The original is untouched.
    assert!(desc.render.aa && desc.render.motion_blur.as_ref().unwrap().fast);
}

#[test]
fn queued_jobs_get_names_that_never_overwrite_and_cancel_marks_them() {
    let d = std::env::temp_dir().join(format!("turboray-studio-queue-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("scene-001.png"), b"earlier").unwrap();
    let first = turboray_cli::studio::worker::free_output(&d, "scene", &[]);
    assert_eq!(first, d.join("scene-002.png"));
    let second =
        turboray_cli::studio::worker::free_output(&d, "scene", std::slice::from_ref(&first));
    assert_eq!(second, d.join("scene-003.png"));
    let _ = std::fs::remove_dir_all(&d);

    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    let a = app.update(Event::Key(KeyInput::Enter), t0);
    let b = app.update(Event::Key(KeyInput::Enter), t0);
    assert!(
        matches!(a.as_slice(), [Effect::QueueJob { id: 1, .. }]),
        "{a:?}"
    );
    assert!(
        matches!(b.as_slice(), [Effect::QueueJob { id: 2, .. }]),
        "{b:?}"
    );
    app.update(
        Event::JobNamed {
            id: 2,
            output: second.clone(),
        },
        t0,
    );
    assert_eq!(app.jobs()[1].output.as_ref(), Some(&second));
    assert_eq!(app.selected(), 1);
    assert_eq!(
        app.update(Event::Key(KeyInput::Char('x')), t0),
        vec![Effect::CancelJob(2)]
    );
    assert_eq!(app.jobs()[1].state, JobState::Cancelled);
    // A late report from the worker does not revive a cancelled job.
    app.update(
        Event::Job {
            id: 2,
            state: JobState::Running {
                done: 0.5,
                eta_s: None,
            },
        },
        t0,
    );
    assert_eq!(app.jobs()[1].state, JobState::Cancelled);
    assert!(app.update(Event::Key(KeyInput::Up), t0).is_empty());
    assert_eq!(app.selected(), 0);
}

#[test]
fn quitting_with_unfinished_jobs_asks_first() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    app.update(Event::Key(KeyInput::Enter), t0);
    assert!(app.update(Event::Key(KeyInput::Char('q')), t0).is_empty());
    assert!(app.confirming_quit());
    assert!(app.update(Event::Key(KeyInput::Char('n')), t0).is_empty());
    assert!(!app.confirming_quit());
    app.update(Event::Key(KeyInput::Char('q')), t0);
    assert_eq!(
        app.update(Event::Key(KeyInput::Char('q')), t0),
        vec![Effect::Quit]
    );
    let (mut idle, _) = loaded(t0);
    assert_eq!(
        idle.update(Event::Key(KeyInput::Char('q')), t0),
        vec![Effect::Quit]
    );
}

#[test]
fn help_closes_on_any_key_without_acting() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    app.update(Event::Key(KeyInput::Char('?')), t0);
    assert!(app.help_shown());
    assert!(app.update(Event::Key(KeyInput::Char('a')), t0).is_empty());
    assert!(!app.help_shown());
    assert!(app.toggles().is_on(Toggle::Antialiasing));
}

// ---- screens -------------------------------------------------------------------------

fn draw(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| app.draw(f)).unwrap();
    t
}

/// A loaded app with a small image and round figures in the stats, as a frame shows them.
fn shown(t0: Instant) -> App {
    let (mut app, _) = loaded(t0);
    let mut stats = PreviewStats {
        spp: 16.0,
        error: 0.0123,
        relative_error: Some(0.0123),
        curve: vec![(0.05, 0.05), (0.2, 0.025), (0.5, 0.0123)],
        calibration: Some(Calibration {
            seconds: 0.1,
            error: 0.02,
            min_passes: 3,
        }),
        render_s: 0.5,
        build_s: 0.002,
        pixels: 1564,
        dynamic_pixels: 188,
        passes: 16,
        ..PreviewStats::default()
    };
    stats.counters.primary = 1234;
    stats.counters.shadow = 45678;
    stats.counters.saved = 321;
    stats.accel.nodes = 77;
    stats.accel.bytes = 2048;
    app.update(
        Event::Preview {
            generation: app.generation(),
            image: PreviewImage {
                width: 4,
                height: 2,
                rgb: vec![
                    255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255, 10, 20, 30, 40, 50, 60, 70, 80,
                    90, 1, 2, 3,
                ],
            },
            stats: Box::new(stats),
        },
        t0,
    );
    app
}

/// On cells of 8×18 pixels a half block is 8×9: the preview renders square pixels for
/// 9/8 more rows and draws them squeezed onto the half blocks, so the frame's 4:3 stays
/// 4:3 on screen (unknown cells: as before, a half block taken as square).
#[test]
fn half_blocks_of_a_known_cell_keep_the_frame_s_shape() {
    let t0 = Instant::now();
    let rows_drawn = |cell: Option<(u16, u16)>| {
        let mut app = App::new(
            PathBuf::from("/s/scene.ray"),
            ColorMode::TrueColor,
            WATCHING,
        )
        .with_block_cell(cell);
        app.update(Event::Started, t0);
        let fx = app.update(Event::Loaded(Ok(Arc::new(parse(&scene_text())))), t0);
        let (w, h, _) = preview_request(&fx);
        let image = PreviewImage::filled(w, h, [200; 3]);
        let generation = app.generation();
        app.update(
            Event::Preview {
                generation,
                image,
                stats: Box::default(),
            },
            t0,
        );
        let t = draw(&app, 80, 24);
        let buf = t.backend().buffer();
        let rows = (0..24)
            .filter(|&y| (0..48).any(|x| buf[(x, y)].symbol() == "\u{2580}"))
            .count();
        ((w, h), rows)
    };
    assert_eq!(rows_drawn(None), ((46, 34), 17));
    let ((w, h), rows) = rows_drawn(Some((8, 18)));
    assert_eq!((w, h), (46, 34));
    assert_eq!(rows, 15);
    // On screen: 46 cells of 8 px across, 15 rows of 18 px down, within a pixel row of 4:3.
    let shown = (46.0 * 8.0) / (rows as f64 * 18.0);
    assert!((shown - 640.0 / 480.0).abs() < 0.04, "{shown}");
}

#[test]
fn screen_preview_with_stats_at_80x24() {
    let app = shown(Instant::now());
    let t = draw(&app, 80, 24);
    insta::assert_snapshot!(t.backend());
    // The 4×2 image is one row of half-blocks, centred in the preview pane: top pixels in
    // the foreground, bottom pixels in the background.
    let buf = t.backend().buffer();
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
fn screen_help() {
    let t0 = Instant::now();
    let mut app = shown(t0);
    app.update(Event::Key(KeyInput::Char('?')), t0);
    insta::assert_snapshot!(draw(&app, 80, 24).backend());
}

/// Queues a job with Enter, names it `/s/scene-ID.png` and reports `state` for it.
fn queue_job(app: &mut App, id: u64, state: JobState, t0: Instant) {
    app.update(Event::Key(KeyInput::Enter), t0);
    app.update(
        Event::JobNamed {
            id,
            output: format!("/s/scene-{id:03}.png").into(),
        },
        t0,
    );
    app.update(Event::Job { id, state }, t0);
}

/// Jobs 1, 2, ... in these states.
fn queue_jobs(app: &mut App, states: impl IntoIterator<Item = JobState>, t0: Instant) {
    for (k, state) in states.into_iter().enumerate() {
        queue_job(app, k as u64 + 1, state, t0);
    }
}

#[test]
fn screen_job_queue() {
    let t0 = Instant::now();
    let mut app = shown(t0);
    let states = [
        JobState::Done {
            path: "/s/scene-001.png".into(),
            seconds: 12.5,
            rays: 1_234_567,
            error: Some(0.0123),
        },
        JobState::Running {
            done: 0.42,
            eta_s: Some(31.0),
        },
        JobState::Queued,
        JobState::Failed("disk full".into()),
    ];
    queue_jobs(&mut app, states, t0);
    app.update(Event::Key(KeyInput::Enter), t0);
    app.update(Event::Key(KeyInput::Char('x')), t0);
    app.update(Event::Key(KeyInput::Up), t0);
    insta::assert_snapshot!(draw(&app, 80, 30).backend());
}

#[test]
fn screen_error_line_and_quit_question() {
    let t0 = Instant::now();
    let mut app = shown(t0);
    app.update(
        Event::Loaded(Err(
            "scene.ray:3:7: unknown element <Sphree> in <Scene> (did you mean <Sphere>?)".into(),
        )),
        t0,
    );
    insta::assert_snapshot!("error_line", draw(&app, 80, 24).backend());
    app.update(Event::Key(KeyInput::Enter), t0);
    app.update(Event::Key(KeyInput::Char('q')), t0);
    insta::assert_snapshot!("quit_question", draw(&app, 80, 24).backend());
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
    use turboray::render::{RenderJob, Renderer};
    let mut renderer = Renderer::new(2).unwrap();
    for name in ["glossy.ray", "matte-glass.ray"] {
        let desc = turboray::format::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../scenes")
                .join(name),
        )
        .unwrap();
        let (d, o) = turboray_cli::studio::worker::preview_desc(&desc, &Toggles::default(), 64, 48);
        renderer.set_scene(&d, &o);
        let pass = |pass| {
            let job = RenderJob {
                pass,
                ..RenderJob::default()
            };
            renderer.render(&job).unwrap().film
        };
        let (a, b) = (pass(0), pass(1));
        assert_ne!(a, b, "{name}: passes must differ (the lobe is sampled)");
    }
}

/// The preview worker keeps one renderer for its life: one thread pool across every pass
/// and request, and geometry rebuilt only by a toggle that changes it (the structure), not
/// by shading toggles, which still change the image.
#[test]
fn the_preview_keeps_its_pool_and_geometry_across_passes_and_toggles() {
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    use turboray_cli::studio::worker::{preview_loop, PreviewRequest};
    let (requests, inbox) = std::sync::mpsc::channel();
    let (events, reports) = std::sync::mpsc::channel();
    let current = Arc::new(AtomicU64::new(0));
    let busy = Arc::new(AtomicBool::new(false));
    let worker = {
        let current = Arc::clone(&current);
        std::thread::spawn(move || preview_loop(inbox, current, busy, 2, events))
    };
    let desc = Arc::new(parse(&scene_text()));
    let mut toggles = Toggles::default();
    // Sends a request and returns the stats and image of its second batch of passes.
    let preview = |generation: u64, toggles: Toggles| {
        current.store(generation, Ordering::Relaxed);
        requests
            .send(PreviewRequest {
                generation,
                desc: Arc::clone(&desc),
                toggles,
                width: 40,
                height: 30,
                crop: None,
            })
            .unwrap();
        loop {
            match reports.recv_timeout(Duration::from_secs(60)).unwrap() {
                Event::Preview {
                    generation: g,
                    image,
                    stats,
                } if g == generation && stats.passes >= 2 => return (stats, image),
                _ => {}
            }
        }
    };
    let (first, image) = preview(1, toggles);
    assert_eq!((first.builds.pools, first.builds.worlds), (1, 1));
    toggles.toggle(Toggle::Antialiasing);
    toggles.toggle(Toggle::SoftShadows);
    let (shading, other) = preview(2, toggles);
    assert_ne!(image, other, "the toggles change the image");
    assert_eq!((shading.builds.pools, shading.builds.worlds), (1, 1));
    toggles.toggle(Toggle::Accel);
    let (kd, _) = preview(3, toggles);
    assert_eq!(kd.accel.kind, turboray::accel::AccelKind::KdTree);
    assert_eq!((kd.builds.pools, kd.builds.worlds), (1, 2));
    toggles.toggle(Toggle::Antialiasing);
    let (last, _) = preview(4, toggles);
    assert_eq!((last.builds.pools, last.builds.worlds), (1, 2));
    assert_eq!(last.builds.scenes, 4);
    drop(requests);
    worker.join().unwrap();
}

/// From PREVIEW_ADAPTIVE_FROM passes on, the preview's passes go to the noisier pixels:
/// the mean samples per pixel fall behind the passes.
#[test]
fn the_preview_refines_where_the_noise_is() {
    use std::sync::atomic::{AtomicBool, AtomicU64};
    use turboray_cli::studio::worker::{preview_loop, PreviewRequest, PREVIEW_ADAPTIVE_FROM};
    let (requests, inbox) = std::sync::mpsc::channel();
    let (events, reports) = std::sync::mpsc::channel();
    let current = Arc::new(AtomicU64::new(1));
    let busy = Arc::new(AtomicBool::new(false));
    let worker = {
        let current = Arc::clone(&current);
        std::thread::spawn(move || preview_loop(inbox, current, busy, 2, events))
    };
    requests
        .send(PreviewRequest {
            generation: 1,
            desc: Arc::new(parse(&scene_text())),
            toggles: Toggles::default(),
            width: 40,
            height: 30,
            crop: None,
        })
        .unwrap();
    loop {
        let Event::Preview { stats, .. } = reports.recv_timeout(Duration::from_secs(60)).unwrap()
        else {
            continue;
        };
        if stats.passes <= PREVIEW_ADAPTIVE_FROM {
            assert_eq!(stats.spp, stats.passes as f64, "uniform at first");
        } else if stats.passes >= 4 * PREVIEW_ADAPTIVE_FROM {
            assert!(stats.spp < 0.9 * stats.passes as f64, "{} spp", stats.spp);
            break;
        }
    }
    current.store(2, std::sync::atomic::Ordering::Relaxed);
    drop(requests);
    worker.join().unwrap();
}

#[test]
fn screen_convergence_chart_at_120x40() {
    let app = shown(Instant::now());
    insta::assert_debug_snapshot!(draw(&app, 120, 40).backend());
}

#[test]
fn the_forecast_scales_the_calibration_by_error_squared_and_pixels() {
    let app = shown(Instant::now());
    let d = app.desc().unwrap();
    let pixels = (d.render.width * d.render.height) as f64;
    // Two passes of the file's settings took 0.1 s for 2 % on 1564 pixels: 1 % needs
    // (2 / 1)² × 2 = 8 passes of 0.05 s each, scaled to the file's pixels.
    let per_pass = 0.05 * pixels / 1564.0;
    assert!((app.forecast_seconds().unwrap() - 8.0 * per_pass).abs() < 1e-9 * per_pass);
    let jobs = shown(Instant::now()).with_target_error(Some(0.002));
    assert_eq!(jobs.forecast_target(), 0.002);
    assert!((jobs.forecast_seconds().unwrap() - 200.0 * per_pass).abs() < 1e-9 * per_pass);
    // A target the calibration already meets still takes a job's minimum passes.
    let easy = shown(Instant::now()).with_target_error(Some(0.5));
    let min = 3.0;
    assert!((easy.forecast_seconds().unwrap() - min * per_pass).abs() < 1e-9 * per_pass);
    // No calibration yet: no forecast.
    let (bare, _) = loaded(Instant::now());
    assert_eq!(bare.forecast_seconds(), None);
}

/// The preview's error is the two-half estimate of `render --target-error`, and its curve
/// grows with every frame; a job with a target error renders what `render_to_error` does.
#[test]
fn the_preview_estimates_like_render_and_a_job_renders_to_its_target() {
    use std::sync::atomic::{AtomicBool, AtomicU64};
    use turboray::render::progressive::{self, render_to_error, ErrorTarget};
    use turboray::render::Renderer;
    use turboray_cli::studio::worker::{self, JobRequest, PreviewRequest};
    let mut desc = parse(&scene_text());
    desc.render.width = 48;
    desc.render.height = 36;
    let desc = Arc::new(desc);
    let (requests, inbox) = std::sync::mpsc::channel();
    let (events, reports) = std::sync::mpsc::channel();
    let current = Arc::new(AtomicU64::new(1));
    let busy = Arc::new(AtomicBool::new(false));
    let w = std::thread::spawn({
        let (current, busy, events) = (current.clone(), busy.clone(), events.clone());
        move || worker::preview_loop(inbox, current, busy, 2, events)
    });
    requests
        .send(PreviewRequest {
            generation: 1,
            desc: Arc::clone(&desc),
            toggles: Toggles::default(),
            width: 24,
            height: 18,
            crop: None,
        })
        .unwrap();
    let mut last: Option<Box<PreviewStats>> = None;
    while last.as_ref().is_none_or(|s| s.passes < 8) {
        if let Event::Preview { stats, .. } = reports.recv_timeout(Duration::from_secs(60)).unwrap()
        {
            if stats.passes < 2 {
                assert_eq!(stats.relative_error, None);
            }
            if let Some(prev) = &last {
                assert!(stats.curve.len() >= prev.curve.len());
            }
            last = Some(stats);
        }
    }
    let stats = last.unwrap();
    // Once converged, two passes of the file's own settings calibrate the forecast.
    let calibration = loop {
        if let Event::Preview { stats, .. } =
            reports.recv_timeout(Duration::from_secs(120)).unwrap()
        {
            if let Some(c) = stats.calibration {
                break c;
            }
        }
    };
    let mut full = (*desc).clone();
    full.render.width = 24;
    full.render.height = 18;
    let (fd, fo) = Toggles::default().apply(&full);
    let mut cr = Renderer::new(2).unwrap();
    cr.set_scene(&fd, &fo);
    let two = render_to_error(
        &cr,
        &ErrorTarget {
            target: 0.0,
            min_passes: Some(2),
            max_passes: 2,
            adaptive: false,
        },
    )
    .unwrap();
    assert_eq!(Some(calibration.error), two.error_by_pass.last().copied());
    assert_eq!(
        calibration.min_passes,
        progressive::default_min_passes(cr.scene().unwrap(), false)
    );
    // The same passes rendered here give the same estimate.
    let (d, o) = worker::preview_desc(&desc, &Toggles::default(), 24, 18);
    let mut r = Renderer::new(2).unwrap();
    r.set_scene(&d, &o);
    let p = render_to_error(
        &r,
        &ErrorTarget {
            target: 0.0,
            min_passes: Some(stats.passes),
            max_passes: stats.passes,
            adaptive: false,
        },
    )
    .unwrap();
    assert_eq!(stats.relative_error, p.error_by_pass.last().copied());
    assert_eq!(stats.curve.last().map(|c| c.1), stats.relative_error);
    drop(requests);
    w.join().unwrap();
    // A job to 5 %: the image of render_to_error at that target.
    let out = std::env::temp_dir().join(format!("turboray-job-target-{}.png", std::process::id()));
    let (jobs, jinbox) = std::sync::mpsc::channel();
    let jw = std::thread::spawn(move || worker::job_loop(jinbox, busy, events));
    jobs.send(JobRequest {
        id: 7,
        desc: Arc::clone(&desc),
        toggles: Toggles::default(),
        output: out.clone(),
        cancel: Arc::new(AtomicBool::new(false)),
        target_error: Some(0.05),
    })
    .unwrap();
    let mut fractions = Vec::new();
    loop {
        match reports.recv_timeout(Duration::from_secs(120)).unwrap() {
            Event::Job {
                state: JobState::Running { done, .. },
                ..
            } => fractions.push(done),
            Event::Job {
                state: JobState::Done { .. },
                ..
            } => break,
            Event::Job { state, .. } => panic!("{state:?}"),
            _ => {}
        }
    }
    drop(jobs);
    jw.join().unwrap();
    let (d, o) = Toggles::default().apply(&desc);
    r.set_scene(&d, &o);
    let least = progressive::default_min_passes(r.scene().unwrap(), false);
    assert!(fractions.len() >= least as usize, "{fractions:?}");
    // The last pass met the target: its progress is whole.
    assert_eq!(fractions.last(), Some(&1.0), "{fractions:?}");
    let t = ErrorTarget {
        target: 0.05,
        min_passes: None,
        max_passes: worker::JOB_MAX_PASSES,
        adaptive: false,
    };
    let direct = render_to_error(&r, &t).unwrap();
    let png = image::open(&out).unwrap().to_rgb8();
    assert_eq!(png.as_raw(), &direct.film.to_rgb8());
    let _ = std::fs::remove_file(&out);
}

/// The preview request of the effects (the last one).
fn preview_request(fx: &[Effect]) -> (u32, u32, Option<turboray::render::Crop>) {
    fx.iter()
        .rev()
        .find_map(|e| match e {
            Effect::RenderPreview {
                width,
                height,
                crop,
                ..
            } => Some((*width, *height, *crop)),
            _ => None,
        })
        .expect("a preview request")
}

#[test]
fn zoom_keys_render_a_window_of_a_larger_frame() {
    use turboray::render::Crop;
    let t0 = Instant::now();
    let (mut app, fx) = loaded(t0);
    let (w, h, crop) = preview_request(&fx);
    assert_eq!(crop, None);
    // z: the frame twice as large, the pane's window at its centre.
    let (fw, fh, c) = preview_request(&app.update(Event::Key(KeyInput::Char('z')), t0));
    assert_eq!((fw, fh), (2 * w, 2 * h));
    let c = c.unwrap();
    assert_eq!((c.width, c.height), (w, h));
    assert!((c.x as i64 - (w / 2) as i64).abs() <= 1 && (c.y as i64 - (h / 2) as i64).abs() <= 1);
    // +: four times; an arrow moves the window by a quarter of it.
    let (fw, _, c4) = preview_request(&app.update(Event::Key(KeyInput::Char('+')), t0));
    assert_eq!(fw, 4 * w);
    let (_, _, moved) = preview_request(&app.update(Event::Key(KeyInput::Right), t0));
    let (c4, moved) = (c4.unwrap(), moved.unwrap());
    assert!(
        (moved.x as i64 - c4.x as i64 - (w / 4) as i64).abs() <= 1,
        "{c4:?} {moved:?}"
    );
    assert_eq!(moved.y, c4.y);
    // Panning stops at the frame's edge.
    for _ in 0..40 {
        app.update(Event::Key(KeyInput::Left), t0);
        app.update(Event::Key(KeyInput::Up), t0);
    }
    let (_, _, edge) = preview_request(&app.update(Event::Key(KeyInput::Up), t0));
    assert_eq!(edge.map(|c| (c.x, c.y)), Some((0, 0)));
    // While zoomed, ↑ ↓ pan rather than select a job.
    assert_eq!(app.selected(), 0);
    // -: back to ×2, again: the whole frame; 0 from any zoom too.
    let (fw, _, _) = preview_request(&app.update(Event::Key(KeyInput::Char('-')), t0));
    assert_eq!(fw, 2 * w);
    let (fw, _, none) = preview_request(&app.update(Event::Key(KeyInput::Char('-')), t0));
    assert_eq!((fw, none), (w, None));
    app.update(Event::Key(KeyInput::Char('z')), t0);
    app.update(Event::Key(KeyInput::Char('+')), t0);
    let (fw, _, none) = preview_request(&app.update(Event::Key(KeyInput::Char('0')), t0));
    assert_eq!((fw, none), (w, None));
    assert_eq!(app.zoom(), None);
    // The biggest zoom still fits the window in its frame.
    app.update(Event::Key(KeyInput::Char('z')), t0);
    for _ in 0..10 {
        app.update(Event::Key(KeyInput::Char('+')), t0);
    }
    let (fw, fh, c) = preview_request(&app.update(Event::Key(KeyInput::Right), t0));
    let c: Crop = c.unwrap();
    assert_eq!(fw, w * turboray_cli::studio::app::ZOOM_MAX as u32);
    assert!(c.x + c.width <= fw && c.y + c.height <= fh);
}

#[test]
fn dragging_a_zoomed_preview_moves_its_window_with_the_pointer() {
    use turboray_cli::studio::event::MouseInput::{self, Drag, Press, Release};
    let t0 = Instant::now();
    let (mut app, fx) = loaded(t0);
    let (w, h, _) = preview_request(&fx);
    let mut mouse = |m: MouseInput| app.update(Event::Mouse(m), t0);
    // Not zoomed: a drag moves nothing and renders nothing.
    mouse(Press { col: 10, row: 10 });
    assert!(mouse(Drag { col: 14, row: 12 }).is_empty());
    mouse(Release);
    // The wheel zooms in as `z` does, then as `+`.
    let (fw, _, _) = preview_request(&mouse(MouseInput::ScrollUp));
    assert_eq!(fw, 2 * w);
    let (fw, fh, c4) = preview_request(&mouse(MouseInput::ScrollUp));
    assert_eq!((fw, fh), (4 * w, 4 * h));
    let c4 = c4.unwrap();
    // A drag inside the pane, a quarter of its width to the right and a quarter of its
    // height down: the image follows the pointer, so the window moves left and up by a
    // quarter of itself.
    let (pw, ph) = App::preview_cells(80, 24);
    mouse(Press { col: 5, row: 5 });
    let (_, _, moved) = preview_request(&mouse(Drag {
        col: 5 + pw / 4,
        row: 5 + ph / 4,
    }));
    let moved = moved.unwrap();
    let near = |a: u32, b: f64| (a as f64 - b).abs() <= 1.5;
    assert!(
        near(
            moved.x,
            c4.x as f64 - (w as f64) * (pw / 4) as f64 / pw as f64
        ),
        "{c4:?} {moved:?}"
    );
    assert!(
        near(
            moved.y,
            c4.y as f64 - (h as f64) * (ph / 4) as f64 / ph as f64
        ),
        "{c4:?} {moved:?}"
    );
    // Back to where it started: the window is back too (steps add up).
    let (_, _, back) = preview_request(&mouse(Drag { col: 5, row: 5 }));
    assert_eq!(back, Some(c4));
    // Released, or pressed outside the pane (on the side panel): drags move nothing.
    mouse(Release);
    assert!(mouse(Drag { col: 9, row: 9 }).is_empty());
    mouse(Press { col: 79, row: 5 });
    assert!(mouse(Drag { col: 60, row: 5 }).is_empty());
    // The wheel back down: ×2, then the whole frame.
    let (fw, _, _) = preview_request(&mouse(MouseInput::ScrollDown));
    assert_eq!(fw, 2 * w);
    let (fw, _, none) = preview_request(&mouse(MouseInput::ScrollDown));
    assert_eq!((fw, none), (w, None));
    assert!(mouse(MouseInput::ScrollDown).is_empty());
}

#[test]
fn one_renders_the_files_own_frame_around_the_zoom_centre() {
    let t0 = Instant::now();
    let (mut app, fx) = loaded(t0);
    let (w, h, _) = preview_request(&fx);
    let desc = app.desc().unwrap().clone();
    let (dw, dh) = (desc.render.width, desc.render.height);
    assert!(dw > w, "the 80x24 pane is smaller than the file's frame");
    // 1: the file's frame, the pane's window of it; the window keeps the centre.
    app.update(Event::Key(KeyInput::Char('z')), t0);
    app.update(Event::Key(KeyInput::Right), t0);
    let centre = app.zoom().map(|z| (z.cx, z.cy)).unwrap();
    let (fw, fh, c) = preview_request(&app.update(Event::Key(KeyInput::Char('1')), t0));
    assert_eq!((fw, fh), (dw, dh));
    let c = c.unwrap();
    assert_eq!((c.width, c.height), (w, h));
    let z = app.zoom().unwrap();
    assert_eq!((z.cx, z.cy), centre);
    assert_eq!(z.scale, dw as f64 / w as f64);
    // Again: nothing changes, nothing renders.
    assert!(app.update(Event::Key(KeyInput::Char('1')), t0).is_empty());
    // + from 1:1 doubles it; 1 comes back to the file's frame exactly.
    let (fw, _, _) = preview_request(&app.update(Event::Key(KeyInput::Char('+')), t0));
    assert_eq!(fw, 2 * dw);
    let (fw, fh, _) = preview_request(&app.update(Event::Key(KeyInput::Char('1')), t0));
    assert_eq!((fw, fh), (dw, dh));
    // A pane larger than the file's frame already shows more than its pixels: 1 is the
    // whole frame.
    app.update(
        Event::Resize {
            width: 800,
            height: 400,
        },
        t0,
    );
    app.update(Event::Tick, t0 + Duration::from_secs(1));
    let (fw, fh, none) = preview_request(&app.update(Event::Key(KeyInput::Char('1')), t0));
    assert_eq!(none, None);
    assert!(fw > dw && fh > dh);
}

#[test]
fn screen_zoomed() {
    let t0 = Instant::now();
    let mut app = shown(t0);
    app.update(Event::Key(KeyInput::Char('z')), t0);
    app.update(Event::Key(KeyInput::Char('+')), t0);
    insta::assert_debug_snapshot!(draw(&app, 80, 24).backend());
}

#[test]
fn v_shows_a_finished_render_and_esc_goes_back() {
    let t0 = Instant::now();
    let mut app = shown(t0);
    for (id, state) in [
        (
            1,
            JobState::Done {
                path: "/s/scene-001.png".into(),
                seconds: 12.5,
                rays: 1_234_567,
                error: Some(0.0123),
            },
        ),
        (2, JobState::Queued),
    ] {
        queue_job(&mut app, id, state, t0);
    }
    // The selected job (the last) is not finished: nothing to show.
    assert!(app.update(Event::Key(KeyInput::Char('v')), t0).is_empty());
    app.update(Event::Key(KeyInput::Up), t0);
    assert_eq!(
        app.update(Event::Key(KeyInput::Char('v')), t0),
        vec![Effect::LoadImage {
            id: 1,
            path: "/s/scene-001.png".into()
        }]
    );
    // An 8×4 render: red left half, blue right half.
    let rgb = (0..32)
        .flat_map(|i| if i % 8 < 4 { [255, 0, 0] } else { [0, 0, 255] })
        .collect();
    let image = Arc::new(PreviewImage {
        width: 8,
        height: 4,
        rgb,
    });
    app.update(
        Event::ImageLoaded {
            id: 1,
            image: Ok(image.clone()),
        },
        t0,
    );
    let v = app.viewing().expect("viewing");
    assert_eq!(
        (v.name.as_str(), v.seconds, &v.image),
        ("scene-001.png", 12.5, &image)
    );
    insta::assert_debug_snapshot!(draw(&app, 80, 24).backend());
    // Esc goes back to the preview, and does not quit.
    assert!(app.update(Event::Key(KeyInput::Esc), t0).is_empty());
    assert!(app.viewing().is_none());
    // A file that cannot be read says so.
    app.update(
        Event::ImageLoaded {
            id: 1,
            image: Err("/s/scene-001.png: gone".into()),
        },
        t0,
    );
    assert_eq!(
        app.error(),
        Some("cannot show the render: /s/scene-001.png: gone")
    );
}

/// A preview frame of the current generation.
fn preview_frame(app: &mut App, image: PreviewImage, relative_error: f64, t0: Instant) {
    let stats = PreviewStats {
        relative_error: Some(relative_error),
        ..PreviewStats::default()
    };
    app.update(
        Event::Preview {
            generation: app.generation(),
            image,
            stats: Box::new(stats),
        },
        t0,
    );
}

#[test]
fn b_pins_what_is_shown_and_a_toggle_changes_a_but_not_b() {
    use turboray_cli::studio::app::compare::CompareMode;
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    let (w, h) = (46, 34);
    let grey = PreviewImage::filled(w, h, [100, 100, 100]);
    preview_frame(&mut app, grey.clone(), 0.02, t0);
    // b pins the preview, renders nothing, and shows a wipe.
    assert!(app.update(Event::Key(KeyInput::Char('b')), t0).is_empty());
    let c = app.compare().expect("pinned");
    assert_eq!((c.b.label.as_str(), c.b.error), ("preview", Some(0.02)));
    assert_eq!(*c.b.image, grey);
    assert_eq!(c.mode, CompareMode::Wipe);
    // A toggle renders a new A; B stays as it was.
    let fx = app.update(Event::Key(KeyInput::Char('a')), t0);
    assert!(fx.iter().any(is_preview));
    let white = PreviewImage::filled(w, h, [250, 250, 250]);
    preview_frame(&mut app, white.clone(), 0.05, t0);
    assert_eq!(app.image(), &white);
    assert_eq!(*app.compare().unwrap().b.image, grey);
    let shown = app.shown_image(46, 34);
    assert_eq!(shown.at(0, 0), [250; 3], "A on the left");
    assert_eq!(shown.at(45, 33), [100; 3], "B on the right");
    // | cycles: side by side, difference ×4 (|250 − 100|·4 clamps to 255), wipe.
    app.update(Event::Key(KeyInput::Char('|')), t0);
    assert_eq!(app.compare().unwrap().mode, CompareMode::SideBySide);
    app.update(Event::Key(KeyInput::Char('|')), t0);
    assert_eq!(app.compare().unwrap().mode, CompareMode::Difference);
    assert!(app.shown_image(46, 34).rgb.iter().all(|&v| v == 255));
    insta::assert_debug_snapshot!("screen_compare_difference", draw(&app, 80, 24).backend());
    app.update(Event::Key(KeyInput::Char('|')), t0);
    assert_eq!(app.compare().unwrap().mode, CompareMode::Wipe);
    insta::assert_debug_snapshot!("screen_compare_wipe", draw(&app, 80, 24).backend());
    // b again unpins; pinned again, Esc unpins without quitting.
    app.update(Event::Key(KeyInput::Char('b')), t0);
    assert!(app.compare().is_none());
    app.update(Event::Key(KeyInput::Char('b')), t0);
    assert_eq!(app.update(Event::Key(KeyInput::Esc), t0), vec![]);
    assert!(app.compare().is_none());
    assert_eq!(
        app.update(Event::Key(KeyInput::Esc), t0),
        vec![Effect::Quit]
    );
}

#[test]
fn a_finished_render_pinned_as_b_is_compared_with_the_preview() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    preview_frame(
        &mut app,
        PreviewImage::filled(46, 34, [100, 100, 100]),
        0.02,
        t0,
    );
    let done = JobState::Done {
        path: "/s/scene-001.png".into(),
        seconds: 3.0,
        rays: 10,
        error: Some(0.004),
    };
    queue_job(&mut app, 1, done, t0);
    app.update(Event::Key(KeyInput::Char('v')), t0);
    let image = Arc::new(PreviewImage::filled(92, 68, [20, 40, 60]));
    app.update(
        Event::ImageLoaded {
            id: 1,
            image: Ok(image),
        },
        t0,
    );
    app.update(Event::Key(KeyInput::Char('b')), t0);
    let c = app.compare().unwrap();
    assert_eq!(
        (c.b.label.as_str(), c.b.error),
        ("scene-001.png", Some(0.004))
    );
    // Shown at the pane's pixels, as the view showed it.
    assert_eq!((c.b.image.width, c.b.image.height), (46, 34));
    // Back to the live preview: A is the preview, B the render.
    app.update(Event::Key(KeyInput::Esc), t0);
    assert!(app.viewing().is_none() && app.compare().is_some());
    let shown = app.shown_image(46, 34);
    assert_eq!((shown.at(0, 0), shown.at(45, 0)), ([100; 3], [20, 40, 60]));
}

#[test]
fn a_finished_render_zooms_and_pans_without_rendering() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    let done = JobState::Done {
        path: "/s/scene-001.png".into(),
        seconds: 3.0,
        rays: 10,
        error: None,
    };
    queue_job(&mut app, 1, done, t0);
    app.update(Event::Key(KeyInput::Char('v')), t0);
    // 184×136: each pixel's red is its x, green its y.
    let rgb = (0..136u32)
        .flat_map(|y| (0..184u32).flat_map(move |x| [x as u8, y as u8, 0]))
        .collect();
    let image = Arc::new(PreviewImage {
        width: 184,
        height: 136,
        rgb,
    });
    app.update(
        Event::ImageLoaded {
            id: 1,
            image: Ok(image),
        },
        t0,
    );
    // Whole: 184×136 reduced into the 46×34 pane.
    assert_eq!(app.shown_image(46, 34).width, 46);
    for (key, scale) in [('z', 2.0), ('+', 4.0)] {
        assert!(app.update(Event::Key(KeyInput::Char(key)), t0).is_empty());
        assert_eq!(app.viewing().unwrap().zoom.map(|z| z.scale), Some(scale));
    }
    // ×4: the middle 46×34 of the render at 1:1.
    let s = app.shown_image(46, 34);
    assert_eq!((s.width, s.height), (46, 34));
    assert_eq!(s.at(0, 0), [69, 51, 0]);
    // A pan moves by a quarter of the window.
    assert!(app.update(Event::Key(KeyInput::Left), t0).is_empty());
    assert_eq!(app.shown_image(46, 34).at(0, 0), [58, 51, 0]);
    // A drag to the right by half the pane's width shows what lay left of it, half a
    // window (23 pixels) over, and renders nothing.
    use turboray_cli::studio::event::MouseInput;
    let (pw, _) = App::preview_cells(80, 24);
    assert_eq!(pw % 2, 0);
    app.update(Event::Mouse(MouseInput::Press { col: 3, row: 3 }), t0);
    let drag = MouseInput::Drag {
        col: 3 + pw / 2,
        row: 3,
    };
    assert!(app.update(Event::Mouse(drag), t0).is_empty());
    app.update(Event::Mouse(MouseInput::Release), t0);
    assert_eq!(app.shown_image(46, 34).at(0, 0), [35, 51, 0]);
    assert!(app.update(Event::Key(KeyInput::Right), t0).is_empty());
    assert!(app.update(Event::Key(KeyInput::Right), t0).is_empty());
    // ×8 enlarges: each render pixel two pane pixels across.
    app.update(Event::Key(KeyInput::Char('+')), t0);
    let s = app.shown_image(46, 34);
    assert_eq!(s.at(0, 0), s.at(1, 0));
    assert_ne!(s.at(1, 0), s.at(2, 0));
    insta::assert_debug_snapshot!(
        "screen_finished_render_zoomed",
        draw(&app, 80, 24).backend()
    );
    // 1: one render pixel per pane pixel, ×4 here, where the pan left it.
    assert!(app.update(Event::Key(KeyInput::Char('1')), t0).is_empty());
    assert_eq!(app.viewing().unwrap().zoom.map(|z| z.scale), Some(4.0));
    assert_eq!(app.shown_image(46, 34).at(0, 0), [58, 51, 0]);
    app.update(Event::Key(KeyInput::Char('0')), t0);
    assert!(app.viewing().unwrap().zoom.is_none());
}

#[test]
fn with_a_graphics_protocol_the_first_frame_is_coarse_then_the_pane_s_pixels_follow() {
    let t0 = Instant::now();
    let mut app = App::new(
        PathBuf::from("/s/scene.ray"),
        ColorMode::TrueColor,
        WATCHING,
    )
    .with_cell_pixels(Some((10, 20)));
    app.update(Event::Started, t0);
    let fx = app.update(Event::Loaded(Ok(Arc::new(parse(&scene_text())))), t0);
    let size = |fx: &[Effect]| match fx {
        [Effect::RenderPreview { width, height, .. }] => (*width, *height),
        other => panic!("{other:?}"),
    };
    // 80×24: a 46×21-cell pane; first at half-block size, as without graphics.
    assert_eq!(size(&fx), (46, 34));
    assert_eq!(app.pane_pixels(80, 24), (460, 420));
    let fx = app.update(
        Event::Preview {
            generation: 1,
            image: PreviewImage::filled(46, 34, [7, 8, 9]),
            stats: Box::default(),
        },
        t0,
    );
    // Shown enlarged to the pane while the pane's pixels are rendered.
    assert_eq!(size(&fx), (460, 345));
    let shown = app.shown_image(460, 420);
    assert_eq!((shown.width, shown.height), (460, 340));
    assert_eq!(shown.at(459, 339), [7, 8, 9]);
    let fx = app.update(
        Event::Preview {
            generation: 2,
            image: PreviewImage::filled(460, 345, [1, 2, 3]),
            stats: Box::default(),
        },
        t0,
    );
    assert!(fx.is_empty(), "{fx:?}");
    assert_eq!(app.shown_image(460, 420).width, 460);
}

#[test]
fn a_closed_terminal_quits_once_the_queued_renders_are_done() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    assert_eq!(app.update(Event::TerminalClosed, t0), vec![Effect::Quit]);
    let (mut app, _) = loaded(t0);
    let running = JobState::Running {
        done: 0.5,
        eta_s: None,
    };
    queue_job(&mut app, 1, running, t0);
    assert!(app.update(Event::TerminalClosed, t0).is_empty());
    assert!(app.terminal_closed());
    let done = JobState::Done {
        path: "/s/scene-001.png".into(),
        seconds: 1.0,
        rays: 1,
        error: None,
    };
    assert_eq!(
        app.update(Event::Job { id: 1, state: done }, t0),
        vec![Effect::Quit]
    );
}
