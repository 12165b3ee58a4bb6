//! The studio without a terminal: its state machine (events in, effects out), the
//! toggles, the job naming rule, help and quitting.

#[path = "../../tests/common/mod.rs"]
mod common;
mod studio_support;
use common::parse;
use std::sync::Arc;
use std::time::{Duration, Instant};
use studio_support::*;
use turboray_cli::studio::app::RETRY_AFTER;
use turboray_cli::studio::event::{Effect, Event, JobState, KeyInput};
use turboray_cli::studio::preview::PreviewImage;
use turboray_cli::studio::toggles::{Effect as Toggle, Toggles};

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

#[test]
fn a_signal_to_stop_quits_at_once_even_with_renders_queued() {
    let t0 = Instant::now();
    let (mut app, _) = loaded(t0);
    let running = JobState::Running {
        done: 0.5,
        eta_s: None,
    };
    queue_job(&mut app, 1, running, t0);
    assert_eq!(app.update(Event::Terminated, t0), vec![Effect::Quit]);
    assert_eq!(app.unfinished_jobs(), 1, "reported as not finished");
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
    // A save meanwhile is read, but nobody would see its preview: the cores go to the job.
    let fx = app.update(Event::Loaded(Ok(Arc::new(parse(&scene_text())))), t0);
    assert!(
        !fx.iter().any(|e| matches!(e, Effect::RenderPreview { .. })),
        "{fx:?}"
    );
    let done = JobState::Done {
        path: "/s/scene-001.png".into(),
        seconds: 1.0,
        rays: 1,
        error: None,
        moved: None,
    };
    assert_eq!(
        app.update(Event::Job { id: 1, state: done }, t0),
        vec![Effect::Quit]
    );
}
