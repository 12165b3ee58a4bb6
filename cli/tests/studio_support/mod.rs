//! What the studio's state-machine tests share: a loaded app, a drawn screen, a shown
//! preview, queued jobs and preview requests.
#![allow(dead_code)]

use super::common::parse;
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use turboray_cli::studio::app::{App, Watching};
use turboray_cli::studio::event::{Calibration, Effect, Event, JobState, KeyInput, PreviewStats};
use turboray_cli::studio::preview::{ColorMode, PreviewImage};

pub fn scene_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/motion-mask.ray"
    ))
    .unwrap()
}

pub const WATCHING: Watching = Watching {
    notifications: true,
    poll: Some(Duration::from_secs(1)),
};

/// An app that has loaded motion-mask.ray, with the effects of doing so.
pub fn loaded(t0: Instant) -> (App, Vec<Effect>) {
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

pub fn is_preview(e: &Effect) -> bool {
    matches!(e, Effect::RenderPreview { .. })
}

pub fn draw(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| app.draw(f)).unwrap();
    t
}

/// A loaded app with a small image and round figures in the stats, as a frame shows them.
pub fn shown(t0: Instant) -> App {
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
    // 45678 drawn beside 137034 integrated: 75 % exact.
    stats.counters.light_samples_integrated = 137_034;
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

/// Queues a job with Enter, names it `/s/scene-ID.png` and reports `state` for it.
pub fn queue_job(app: &mut App, id: u64, state: JobState, t0: Instant) {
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
pub fn queue_jobs(app: &mut App, states: impl IntoIterator<Item = JobState>, t0: Instant) {
    for (k, state) in states.into_iter().enumerate() {
        queue_job(app, k as u64 + 1, state, t0);
    }
}

/// The preview request of the effects (the last one).
pub fn preview_request(fx: &[Effect]) -> (u32, u32, Option<turboray::render::Crop>) {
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

/// A preview frame of the current generation.
pub fn preview_frame(app: &mut App, image: PreviewImage, relative_error: f64, t0: Instant) {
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
