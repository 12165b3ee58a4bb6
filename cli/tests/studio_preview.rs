//! The studio's preview on ratatui's TestBackend (snapshots of its screens), its colours
//! and half blocks, and its worker: one renderer across passes, refinement where the
//! noise is, the estimate and the forecast.

#[path = "../../tests/common/mod.rs"]
mod common;
mod studio_support;
use common::parse;
use ratatui::style::Color;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use studio_support::*;
use turboray_cli::studio::app::App;
use turboray_cli::studio::event::{Event, JobState, KeyInput, PreviewStats};
use turboray_cli::studio::preview::{ColorMode, Preview, PreviewImage};
use turboray_cli::studio::toggles::{Effect as Toggle, Toggles};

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
            moved: None,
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

/// A render whose folder has gone by the time it is written is kept in the temporary
/// folder, and the status line says where and why.
#[test]
fn a_render_that_cannot_be_written_is_kept_and_the_status_line_says_so() {
    use std::sync::atomic::AtomicBool;
    use turboray_cli::studio::worker::{self, JobRequest};
    let mut desc = parse(&scene_text());
    desc.render.width = 16;
    desc.render.height = 12;
    let gone = std::env::temp_dir().join(format!("turboray-gone-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&gone);
    let wanted = gone.join("scene-001.png");
    let kept = worker::fallback_output(&wanted);
    assert_eq!(kept.parent(), Some(std::env::temp_dir().as_path()));
    let (jobs, inbox) = std::sync::mpsc::channel();
    let (events, reports) = std::sync::mpsc::channel();
    let busy = Arc::new(AtomicBool::new(false));
    let jw = std::thread::spawn(move || worker::job_loop(inbox, busy, events));
    jobs.send(JobRequest {
        id: 1,
        desc: Arc::new(desc),
        toggles: Toggles::default(),
        output: wanted.clone(),
        cancel: Arc::new(AtomicBool::new(false)),
        target_error: None,
    })
    .unwrap();
    let state = loop {
        match reports.recv_timeout(Duration::from_secs(60)).unwrap() {
            Event::Job {
                state: JobState::Running { .. },
                ..
            } => {}
            Event::Job { state, .. } => break state,
            _ => {}
        }
    };
    drop(jobs);
    jw.join().unwrap();
    let JobState::Done { path, moved, .. } = &state else {
        panic!("{state:?}");
    };
    assert_eq!(path, &kept);
    let why = moved.as_deref().expect("the reason");
    assert!(
        why.contains("cannot write") && why.contains("kept as"),
        "{why}"
    );
    assert_eq!(image::open(&kept).unwrap().width(), 16);
    // Taken: the next one goes beside it.
    assert_ne!(worker::fallback_output(&wanted), kept);
    let _ = std::fs::remove_file(&kept);
    // The app shows it on the status line.
    let t0 = Instant::now();
    let mut app = shown(t0);
    queue_jobs(&mut app, [state], t0);
    let screen = format!("{:?}", draw(&app, 80, 24).backend());
    assert!(screen.contains("scene-001.png: cannot write"), "{screen}");
}
