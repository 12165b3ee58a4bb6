//! The studio's zoom and pan, finished renders shown (`v`), A/B compare (`b`) and the
//! graphics path's first frames, as state-machine tests and screen snapshots.

#[path = "../../tests/common/mod.rs"]
mod common;
mod studio_support;
use common::parse;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use studio_support::*;
use turboray_cli::studio::app::App;
use turboray_cli::studio::event::{Effect, Event, JobState, KeyInput};
use turboray_cli::studio::preview::{ColorMode, PreviewImage};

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
                moved: None,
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
        moved: None,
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
        moved: None,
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
