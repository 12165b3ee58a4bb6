//! The billiard game without a terminal: its state machine (events in, effects out), the
//! table view's pixels, and its screens on ratatui's TestBackend (snapshots).

use glam::DVec2;
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use std::path::{Path, PathBuf};
use turboray::billiard::export::room_ray;
use turboray::billiard::{Motion, Params, Table};
use turboray_cli::game::app::{Game, Mode};
use turboray_cli::game::event::{Effect, Event, Key, Press};
use turboray_cli::game::shot_file;
use turboray_cli::game::table_view::{Layout, TableView};
use turboray_cli::studio::event::{JobState, PreviewStats};
use turboray_cli::studio::preview::{ColorMode, PreviewImage};

fn game() -> Game {
    let t = Table::default();
    let mut g = Game::new(
        None,
        room_ray(&t, &Params::default()),
        PathBuf::from("/tmp/billiard-room.ray"),
        ColorMode::TrueColor,
    );
    g.render_size = (64, 40);
    g.update(Event::Resize {
        width: 100,
        height: 30,
    });
    g
}

fn key(g: &mut Game, k: Key) -> Vec<Effect> {
    g.update(Event::Key(Press::key(k)))
}

fn char(g: &mut Game, c: char) -> Vec<Effect> {
    key(g, Key::Char(c))
}

/// Strikes and plays the shot to its end.
fn play(g: &mut Game) {
    char(g, ' ');
    assert!(g.playback.is_some());
    for _ in 0..10_000 {
        if g.playback.is_none() {
            return;
        }
        g.update(Event::Tick(0.05));
    }
    panic!("the shot never ended");
}

#[test]
fn the_game_opens_on_four_balls_and_aims_with_the_arrows() {
    let mut g = game();
    assert_eq!(g.balls.len(), 4);
    assert_eq!(g.balls[0].id, "cue");
    let a0 = g.aim;
    key(&mut g, Key::Left);
    assert_eq!(g.aim, a0 + 2.0);
    g.update(Event::Key(Press::fine(Key::Right)));
    assert!((g.aim - (a0 + 1.9)).abs() < 1e-12);
    for _ in 0..100 {
        key(&mut g, Key::Up);
    }
    assert_eq!(g.speed, 8.0);
    for _ in 0..100 {
        key(&mut g, Key::Down);
    }
    assert_eq!(g.speed, 0.25);
}

#[test]
fn a_shot_plays_back_and_leaves_the_balls_where_the_simulation_stopped_them() {
    let mut g = game();
    let before = g.balls.clone();
    play(&mut g);
    assert_eq!(g.shots.len(), 1);
    let tr = &g.shots[0].trajectory;
    let end = tr.end_time();
    for (i, b) in g.balls.iter().enumerate() {
        assert_eq!(b.pos, tr.state(i, end).pos);
    }
    assert_ne!(g.balls[0].pos, before[0].pos);
    assert!(g.message.contains("events"), "{}", g.message);
    // Replay does not move the table again; undo puts it back.
    char(&mut g, 'l');
    assert!(g.playback.is_some());
    let after = g.balls.clone();
    for _ in 0..2000 {
        g.update(Event::Tick(0.05));
    }
    assert_eq!(g.balls, after);
    char(&mut g, 'u');
    assert_eq!(g.balls, before);
    assert!(g.shots.is_empty());
}

#[test]
fn playback_speed_scales_the_clock() {
    let mut g = game();
    char(&mut g, '+');
    assert_eq!(g.rate, 2.0);
    char(&mut g, ' ');
    g.update(Event::Tick(0.1));
    assert!((g.playback.unwrap().t - 0.2).abs() < 1e-12);
    // Space again skips to the end.
    char(&mut g, ' ');
    assert!(g.playback.is_none());
    assert_eq!(g.shots.len(), 1);
}

#[test]
fn spin_stays_inside_the_miscue_limit() {
    let mut g = game();
    char(&mut g, 'e');
    assert_eq!(g.mode, Mode::Spin);
    for _ in 0..40 {
        key(&mut g, Key::Up);
        key(&mut g, Key::Right);
    }
    let (a, b) = g.spin;
    assert!(a.hypot(b) <= turboray::billiard::MISCUE_LIMIT + 1e-12);
    assert!(a > 0.3 && b > 0.3);
    char(&mut g, 'e');
    assert_eq!(g.mode, Mode::Aim);
    // The strike carries the spin.
    assert_eq!(g.shot().strike.a, a);
}

#[test]
fn the_panel_adds_removes_and_places_balls() {
    let mut g = game();
    char(&mut g, 'p');
    char(&mut g, 'a');
    assert_eq!(g.balls.len(), 5);
    // The new ball is selected: Enter places it, arrows move it by 1 cm, Shift by 1 mm.
    let p0 = g.balls[4].pos;
    key(&mut g, Key::Enter);
    key(&mut g, Key::Left);
    g.update(Event::Key(Press::fine(Key::Up)));
    let p1 = g.balls[4].pos;
    assert!((p1 - (p0 + DVec2::new(-0.01, 0.001))).length() < 1e-12);
    key(&mut g, Key::Enter);
    char(&mut g, 'x');
    assert_eq!(g.balls.len(), 4);
    // The cue ball cannot be removed.
    for _ in 0..5 {
        key(&mut g, Key::Up);
    }
    char(&mut g, 'x');
    assert_eq!(g.balls.len(), 4);
    assert!(g.message.contains("cue"));
    // A ball cannot be pushed into another.
    key(&mut g, Key::Down);
    key(&mut g, Key::Enter);
    let red = g.balls[1].pos;
    let purple = g.balls[2].pos;
    for _ in 0..200 {
        g.update(Event::Key(Press::key(if purple.x > red.x {
            Key::Right
        } else {
            Key::Left
        })));
        g.update(Event::Key(Press::key(if purple.y > red.y {
            Key::Up
        } else {
            Key::Down
        })));
    }
    let r = Params::default().r;
    assert!((g.balls[1].pos - g.balls[2].pos).length() >= 2.0 * r);
    // Pockets switch on, and a shot on that table may pocket balls.
    key(&mut g, Key::Enter);
    assert!(!g.table.pockets);
    char(&mut g, 'o');
    assert!(g.table.pockets);
    assert!(g.shot().table.pockets);
}

#[test]
fn the_render_dialog_previews_scrubs_and_queues() {
    let mut g = game();
    char(&mut g, 'r');
    assert!(g.message.contains("play a shot first"));
    play(&mut g);
    let fx = char(&mut g, 'r');
    assert!(matches!(g.mode, Mode::Dialog(_)));
    let Some(Effect::RenderPreview {
        generation, desc, ..
    }) = fx.first()
    else {
        panic!("{fx:?}")
    };
    let g1 = *generation;
    assert!(
        desc.has_dynamic_objects(),
        "the cue ball moves at the opening moment"
    );
    // A stale preview is ignored, the current one shown.
    let img = PreviewImage {
        width: 2,
        height: 2,
        rgb: vec![9; 12],
    };
    let preview = |generation| Event::Preview {
        generation,
        image: img.clone(),
        stats: Box::new(PreviewStats::default()),
        since_asked_s: 0.04,
    };
    g.update(preview(g1 - 1));
    let Mode::Dialog(d) = &g.mode else { panic!() };
    assert!(d.stats.is_none());
    g.update(preview(g1));
    let Mode::Dialog(d) = &g.mode else { panic!() };
    assert_eq!(d.preview, img);
    assert_eq!(d.first_frame_s, Some(0.04));
    // Scrubbing asks for a new preview; the table follows the moment.
    let t0 = d.time;
    let fx = key(&mut g, Key::Right);
    let Mode::Dialog(d) = &g.mode else { panic!() };
    assert!(d.time > t0);
    assert!(
        matches!(fx.first(), Some(Effect::RenderPreview { generation, .. }) if *generation > g1)
    );
    let tr = &g.shots[0].trajectory;
    assert_eq!(g.ball_view()[0].0, tr.state(0, d.time).pos);
    // Effects and camera are switches of the moment.
    assert!(!char(&mut g, 'm').is_empty());
    let Mode::Dialog(d) = &g.mode else { panic!() };
    assert!(!d.blur);
    char(&mut g, 'm');
    char(&mut g, 'c');
    // Enter queues the moment's scene, which parses and moves.
    let fx = key(&mut g, Key::Enter);
    let Some(Effect::QueueJob { id, scene_text, .. }) = fx.first() else {
        panic!("{fx:?}")
    };
    let parsed = turboray::format::parse_str(Path::new("m.ray"), scene_text).unwrap();
    assert!(parsed.has_dynamic_objects());
    assert_eq!(parsed.render.width, 64);
    assert_eq!(g.jobs.len(), 1);
    g.update(Event::Job {
        id: *id,
        state: JobState::Done {
            path: PathBuf::from("/tmp/x.png"),
            seconds: 1.5,
            rays: 1_234_567,
            error: Some(0.0123),
            moved: None,
        },
    });
    assert!(g.message.contains("1.5 s"));
    key(&mut g, Key::Esc);
    assert_eq!(g.mode, Mode::Aim);
}

#[test]
fn a_closed_terminal_ends_the_game_when_its_renders_are_done() {
    let mut g = game();
    play(&mut g);
    char(&mut g, 'r');
    let fx = key(&mut g, Key::Enter);
    let Some(Effect::QueueJob { id, .. }) = fx.first() else {
        panic!("{fx:?}")
    };
    let id = *id;
    assert!(g.update(Event::TerminalClosed).is_empty());
    assert!(g.terminal_closed());
    let running = JobState::Running {
        done: 0.5,
        eta_s: Some(1.0),
    };
    assert!(g.update(Event::Job { id, state: running }).is_empty());
    let done = JobState::Done {
        path: PathBuf::from("/tmp/x.png"),
        seconds: 1.5,
        rays: 1,
        error: None,
        moved: None,
    };
    assert_eq!(g.update(Event::Job { id, state: done }), vec![Effect::Quit]);
    // With nothing queued it ends at once.
    assert_eq!(game().update(Event::TerminalClosed), vec![Effect::Quit]);
}

#[test]
fn quitting_asks_while_renders_are_queued() {
    let mut g = game();
    play(&mut g);
    char(&mut g, 'r');
    key(&mut g, Key::Enter);
    key(&mut g, Key::Esc);
    assert!(char(&mut g, 'q').is_empty());
    assert_eq!(g.mode, Mode::ConfirmQuit);
    assert_eq!(char(&mut g, 'y'), vec![Effect::Quit]);
}

#[test]
fn the_saved_shot_reads_back_as_the_same_shot() {
    let mut g = game();
    key(&mut g, Key::Left);
    let fx = char(&mut g, 'w');
    let Some(Effect::SaveShot { text }) = fx.first() else {
        panic!("{fx:?}")
    };
    let spec = shot_file::parse(Path::new("s.json"), text).unwrap();
    assert_eq!(spec.shot, g.shot());
    // Loaded into a new game, it is the same table and aim.
    let h = Game::new(
        Some(spec),
        String::new(),
        PathBuf::new(),
        ColorMode::TrueColor,
    );
    assert_eq!(h.balls, g.balls);
    assert_eq!(h.aim, g.aim);
}

#[test]
fn the_table_view_draws_balls_in_their_colours_and_the_aim() {
    let t = Table::default();
    let p = Params::default();
    let balls = vec![
        (DVec2::new(0.5, 0.6), [1.0, 1.0, 1.0], true),
        (DVec2::new(1.8, 0.6), [1.0, 0.0, 0.0], true),
        (DVec2::new(1.0, 1.0), [0.0, 0.0, 1.0], false),
    ];
    let view = TableView {
        table: &t,
        params: &p,
        balls: &balls,
        aim: Some(0.0),
        selected: None,
        mode: ColorMode::TrueColor,
    };
    let (w, h) = (240, 120);
    let img = view.pixels(w, h);
    let lay = Layout::fit(&t, w, h);
    let at = |q: DVec2| {
        let px = lay.to_pixel(q);
        img[(px.y as u32 * w + px.x as u32) as usize]
    };
    assert_eq!(at(DVec2::new(0.5, 0.6)), [255, 255, 255]);
    assert_eq!(at(DVec2::new(1.8, 0.6)), [255, 0, 0]);
    // The hidden (pocketed) ball is not drawn: felt there.
    let felt = at(DVec2::new(1.0, 0.3));
    assert_eq!(at(DVec2::new(1.0, 1.0)), felt);
    // The aim line runs from the cue ball to the red one.
    let on_line = (0..20)
        .filter(|k| {
            let x = 0.6 + 1.1 * *k as f64 / 20.0;
            at(DVec2::new(x, 0.6)) != felt
        })
        .count();
    assert!(on_line >= 8, "{on_line}");
    // Aspect: the table's length is twice its width in pixels too.
    let (a, b) = (
        lay.to_pixel(DVec2::ZERO),
        lay.to_pixel(DVec2::new(t.length, t.width)),
    );
    let ratio = (b.x - a.x) / (a.y - b.y);
    assert!((ratio - 2.0).abs() < 1e-9, "{ratio}");
}

/// At a terminal's pixels a ball has a darker rim blended into the felt; inside it, and
/// in half-blocks, a ball is its own colour only.
#[test]
fn the_table_in_pixels_has_smooth_ball_edges() {
    let t = Table::default();
    let p = Params::default();
    let balls = vec![(DVec2::new(1.0, 0.6), [1.0, 0.0, 0.0], true)];
    let view = TableView {
        table: &t,
        params: &p,
        balls: &balls,
        aim: None,
        selected: None,
        mode: ColorMode::TrueColor,
    };
    let (w, h) = (900, 480);
    let image = view.image(w, h);
    assert_eq!(
        (image.width, image.height, image.rgb.len()),
        (w, h, (w * h * 3) as usize)
    );
    let hard = view.pixels(w, h).concat();
    let lay = Layout::fit(&t, w, h);
    let c = lay.to_pixel(DVec2::new(1.0, 0.6));
    let rp = p.r * lay.scale;
    let (mut edge, mut differ) = (0, 0);
    for py in (c.y - rp - 2.0) as u32..(c.y + rp + 2.0) as u32 {
        for px in (c.x - rp - 2.0) as u32..(c.x + rp + 2.0) as u32 {
            let k = ((py * w + px) * 3) as usize;
            let (soft, sharp) = (&image.rgb[k..k + 3], &hard[k..k + 3]);
            let d = ((px as f64 + 0.5 - c.x).powi(2) + (py as f64 + 0.5 - c.y).powi(2)).sqrt();
            if d < rp - 2.0 || d > rp + 1.0 {
                assert_eq!(soft, sharp, "away from the rim at {px},{py}");
            } else if d >= rp - 1.0 && d <= rp {
                // The rim: darker than the ball, blended into the felt outside it.
                edge += 1;
                differ += (soft != sharp && soft[0] < 255) as u32;
            }
        }
    }
    // Most rim pixels are neither the ball's red nor the half-blocks' pixel.
    assert!(edge > 20 && differ * 2 > edge, "{differ} of {edge}");
}

/// With a graphics protocol the table is an image; under the help, half-blocks.
#[test]
fn with_a_graphics_protocol_the_table_is_an_image() {
    use ratatui_image::picker::ProtocolType;
    use turboray_cli::studio::graphics::{Decision, Graphics};
    use turboray_cli::studio::kitty::Transfer;
    let mut g = game();
    g.update(Event::Resize {
        width: 100,
        height: 30,
    });
    let mut gfx = Graphics::new(Decision {
        protocol: ProtocolType::Iterm2,
        cell_px: Some((10, 20)),
        kitty: Transfer::Direct,
    })
    .unwrap();
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    let mut screen = |g: &Game, gfx: &mut Graphics| {
        t.draw(|f| g.draw_with(f, Some(gfx))).unwrap();
        let buf = t.backend().buffer().clone();
        let image = buf
            .content
            .iter()
            .any(|c| c.symbol().contains("\x1b]1337;File="));
        let blocks = buf.content.iter().filter(|c| c.symbol() == "▀").count();
        (image, blocks)
    };
    let (image, blocks) = screen(&g, &mut gfx);
    assert!(image && blocks == 0, "{image} {blocks}");
    char(&mut g, '?');
    let (image, blocks) = screen(&g, &mut gfx);
    assert!(!image && blocks > 100, "{image} {blocks}");
}

fn draw(g: &Game, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| g.draw(f)).unwrap();
    t
}

#[test]
fn screens() {
    let mut g = game();
    g.update(Event::Resize {
        width: 80,
        height: 24,
    });
    insta::assert_snapshot!("table", draw(&g, 80, 24).backend());
    char(&mut g, '?');
    insta::assert_snapshot!("help", draw(&g, 80, 24).backend());
    char(&mut g, 'x');
    char(&mut g, 'p');
    insta::assert_snapshot!("panel", draw(&g, 80, 24).backend());
    char(&mut g, 'p');
    play(&mut g);
    char(&mut g, 'r');
    insta::assert_snapshot!("dialog", draw(&g, 80, 24).backend());
    // Pocketed balls leave the table: not in this shot, but the state is drawn.
    assert!(g.ball_view().iter().all(|b| b.2));
    let tr = &g.shots[0].trajectory;
    assert!(tr
        .states(tr.end_time())
        .iter()
        .all(|s| s.motion != Motion::Pocketed));
}

#[test]
fn a_generated_room_follows_each_shots_table() {
    let mut g = game();
    g.room_for_table = true;
    char(&mut g, 'p');
    char(&mut g, 'o');
    key(&mut g, Key::Esc);
    assert!(g.table.pockets, "{}", g.message);
    play(&mut g);
    let Mode::Aim = g.mode else { panic!() };
    let m = turboray::billiard::export::Moment {
        time: 0.0,
        shutter: 0.0,
        camera: turboray::billiard::export::Preset::Top.camera(&g.table),
        width: 8,
        height: 5,
        aa: false,
        motion_samples: 1,
        mask: false,
        five_d: 0,
        ramp: 0.0,
    };
    let has_pockets = |g: &Game| {
        let (_, desc) = g.moment_scene(&m, 0).unwrap();
        desc.materials.iter().any(|m| m.name == "pocket")
    };
    assert!(has_pockets(&g));
    // A room of the user's own is kept as it is.
    g.room_for_table = false;
    assert!(!has_pockets(&g));
}

#[test]
fn with_an_image_protocol_the_dialog_previews_at_the_panes_pixels() {
    // Render size 64 × 40 (8:5); terminal 100 × 30: the preview pane is 48 × 21 cells.
    let preview_size = |cell: Option<(u16, u16)>| {
        let mut g = game();
        g.render_size = (800, 500);
        g.cell_px = cell;
        play(&mut g);
        let fx = char(&mut g, 'r');
        let Some(&Effect::RenderPreview { width, height, .. }) = fx.first() else {
            panic!("{fx:?}")
        };
        (width, height)
    };
    // Half-blocks: a pixel a cell across, two down (48 × 42 at most).
    assert_eq!(preview_size(None), (48, 30));
    // 10 × 20-pixel cells: 480 × 420 pixels at most, the render's 8:5 kept.
    assert_eq!(preview_size(Some((10, 20))), (480, 300));
}
