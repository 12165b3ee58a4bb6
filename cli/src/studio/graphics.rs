//! Pixel-true previews: which graphics protocol the terminal speaks (asked once at start,
//! or forced with `--graphics`), and drawing the preview through it with ratatui-image.
//! Terminals that answer with none keep the half-block preview.

use super::kitty::{self, KittyImages, Transfer};
use super::preview::PreviewImage;
use ratatui::layout::{Rect, Size};
use ratatui::Frame;
use ratatui_image::picker::cap_parser::{Parser, QueryStdioOptions, Response};
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{FontSize, Image, Resize};
use std::str::FromStr;
use std::time::Duration;

/// `--graphics`: ask the terminal, or use one protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraphicsChoice {
    Auto,
    Kitty,
    Sixel,
    Iterm2,
    Halfblocks,
}

impl FromStr for GraphicsChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "auto" => GraphicsChoice::Auto,
            "kitty" => GraphicsChoice::Kitty,
            "sixel" => GraphicsChoice::Sixel,
            "iterm2" => GraphicsChoice::Iterm2,
            "halfblocks" => GraphicsChoice::Halfblocks,
            _ => {
                return Err(format!(
                    "{s}: not one of auto, kitty, sixel, iterm2, halfblocks"
                ))
            }
        })
    }
}

/// What the environment says about the terminal, apart from its answer.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TermEnv {
    pub term: String,
    pub term_program: String,
    pub lc_terminal: String,
    /// WezTerm (its executable in the environment) and Konsole (KONSOLE_VERSION); see
    /// [`TermEnv::draws_kitty_and_sixel_badly`].
    pub wezterm: bool,
    pub konsole: bool,
    pub tmux: bool,
    pub ssh: bool,
}

impl TermEnv {
    pub fn from_env() -> TermEnv {
        let var = |k: &str| std::env::var(k).unwrap_or_default();
        TermEnv {
            term: var("TERM"),
            term_program: var("TERM_PROGRAM"),
            lc_terminal: var("LC_TERMINAL"),
            wezterm: !var("WEZTERM_EXECUTABLE").is_empty(),
            konsole: !var("KONSOLE_VERSION").is_empty(),
            tmux: !var("TMUX").is_empty() || var("TERM").starts_with("tmux"),
            ssh: !var("SSH_CONNECTION").is_empty() || !var("SSH_TTY").is_empty(),
        }
    }

    /// WezTerm and Konsole answer the kitty and sixel queries but draw them wrongly
    /// (ratatui-image's compatibility notes; Konsole 22.12 seen here to show kitty's
    /// placeholders as boxes under the image and sixels over the pane's border), so
    /// iTerm2's protocol there, which Konsole 22.12 draws in place.
    fn draws_kitty_and_sixel_badly(&self) -> bool {
        self.wezterm || self.konsole
    }

    fn iterm2(&self) -> bool {
        ["iTerm", "WezTerm", "mintty", "vscode", "Tabby", "rio"]
            .iter()
            .any(|t| self.term_program.contains(t))
            || self.lc_terminal.contains("iTerm")
            || self.konsole
    }
}

/// The protocol the preview is drawn with, a cell's size in pixels (None: half-blocks)
/// and, for kitty's, how the pixels travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decision {
    pub protocol: ProtocolType,
    pub cell_px: Option<(u16, u16)>,
    pub kitty: Transfer,
}

impl Decision {
    pub const HALFBLOCKS: Decision = Decision {
        protocol: ProtocolType::Halfblocks,
        cell_px: None,
        kitty: Transfer::Direct,
    };

    pub fn name(&self) -> &'static str {
        match self.protocol {
            ProtocolType::Halfblocks => "half-blocks",
            ProtocolType::Sixel => "sixel",
            ProtocolType::Kitty => match self.kitty {
                Transfer::Direct => "kitty",
                Transfer::Compressed => "kitty/zlib",
                Transfer::SharedMemory => "kitty/shm",
            },
            ProtocolType::Iterm2 => "iTerm2",
        }
    }
}

/// The terminal's answers to [`query_text`], parsed (its version apart: [`version`]).
pub fn parse_answer(answer: &str) -> Vec<Response> {
    let mut p = Parser::new();
    let rest = match version_span(answer) {
        Some((start, end)) => format!("{}{}", &answer[..start], &answer[end..]),
        None => answer.to_string(),
    };
    rest.chars().flat_map(|c| p.push(c)).collect()
}

const VERSION_QUERY: &str = "\x1b[>0q";
const VERSION_START: &str = "\x1bP>|";
const STRING_END: &str = "\x1b\\";

/// Where the answer to the version query (XTVERSION: `ESC P > | name ESC \`) is.
fn version_span(answer: &str) -> Option<(usize, usize)> {
    let start = answer.find(VERSION_START)?;
    let len = answer[start..].find(STRING_END)?;
    Some((start, start + len + STRING_END.len()))
}

/// The terminal's name and version, as it answered the version query (`kitty(0.31.0)`).
pub fn version(answer: &str) -> Option<&str> {
    let (start, end) = version_span(answer)?;
    Some(&answer[start + VERSION_START.len()..end - STRING_END.len()])
}

/// kitty before 0.28 answers the graphics query but has no Unicode placeholders, which
/// ratatui-image places its images with: it would show a pane of empty placeholder boxes.
fn kitty_without_placeholders(version: &str) -> bool {
    let Some(v) = version.strip_prefix("kitty(") else {
        return false;
    };
    let mut parts = v.trim_end_matches(')').split('.').map(|p| p.parse::<u32>());
    match (parts.next(), parts.next()) {
        (Some(Ok(major)), Some(Ok(minor))) => (major, minor) < (0, 28),
        _ => false,
    }
}

/// A cell's size in pixels: from the terminal's answer, else `fallback`.
pub fn cell_size(answer: Option<&str>, fallback: Option<(u16, u16)>) -> Option<(u16, u16)> {
    cell_of(&answer.map(parse_answer).unwrap_or_default(), fallback)
}

fn cell_of(responses: &[Response], fallback: Option<(u16, u16)>) -> Option<(u16, u16)> {
    responses
        .iter()
        .find_map(|r| match r {
            Response::CellSize(Some(c)) => Some(*c),
            _ => None,
        })
        .or(fallback)
        .filter(|&(w, h)| w > 0 && h > 0)
}

/// The protocol for `choice` given the terminal's answer (None: it did not answer) and
/// its environment. A graphics protocol needs the cell size in pixels: from the answer,
/// else `fallback_cell` (the tty's pixel size over its cells); without one, half-blocks.
pub fn decide(
    choice: GraphicsChoice,
    answer: Option<&str>,
    env: &TermEnv,
    fallback_cell: Option<(u16, u16)>,
) -> Decision {
    let responses = answer.map(parse_answer).unwrap_or_default();
    let cell = cell_of(&responses, fallback_cell);
    let has = |want: &Response| responses.iter().any(|r| r == want);
    let placeholders = !answer
        .and_then(version)
        .is_some_and(kitty_without_placeholders);
    let protocol = match choice {
        GraphicsChoice::Halfblocks => ProtocolType::Halfblocks,
        GraphicsChoice::Kitty => ProtocolType::Kitty,
        GraphicsChoice::Sixel => ProtocolType::Sixel,
        GraphicsChoice::Iterm2 => ProtocolType::Iterm2,
        GraphicsChoice::Auto => {
            let trusted = !env.draws_kitty_and_sixel_badly();
            if trusted && placeholders && has(&Response::Kitty) {
                ProtocolType::Kitty
            } else if trusted && has(&Response::Sixel) {
                ProtocolType::Sixel
            } else if env.iterm2() {
                ProtocolType::Iterm2
            } else {
                ProtocolType::Halfblocks
            }
        }
    };
    match (protocol, cell) {
        (ProtocolType::Halfblocks, _) | (_, None) => Decision::HALFBLOCKS,
        (protocol, Some(c)) => Decision {
            protocol,
            cell_px: Some(c),
            kitty: Transfer::from_answers(&responses),
        },
    }
}

/// Asks the terminal (unless half-blocks are forced) and decides: the decision and the
/// cell's pixels as far as known (the half-block preview's shape needs them too). Call
/// in raw mode, before the input thread reads the terminal.
pub fn detect(choice: GraphicsChoice) -> (Decision, Option<(u16, u16)>) {
    let env = TermEnv::from_env();
    // Inside tmux, tmux answers itself at once: a query passed through to the outer
    // terminal goes unanswered in a detached or plain session, and would cost the whole
    // timeout at every start (kitty through tmux: `--graphics kitty`).
    let answer = match choice {
        GraphicsChoice::Halfblocks => None,
        _ => ask_terminal(env.tmux),
    };
    let cell = cell_size(answer.as_deref(), tty_cell_size());
    let decision = match choice {
        GraphicsChoice::Halfblocks => Decision::HALFBLOCKS,
        choice => decide(choice, answer.as_deref(), &env, cell),
    };
    (decision, cell)
}

/// Draws a frame of `view` with the images of `gfx`, and again on a cleared screen when
/// an image moved or went (see [`Graphics::end_frame`]).
pub fn draw(
    term: &mut crate::tui::Terminal,
    mut gfx: Option<&mut Graphics>,
    mut view: impl FnMut(&mut Frame, Option<&mut Graphics>),
) -> std::io::Result<()> {
    if let Some(g) = gfx.as_deref_mut() {
        g.begin_frame();
    }
    term.draw_after(|f| {
        view(f, gfx.as_deref_mut());
        gfx.as_deref_mut().map(Graphics::take_prelude)
    })?;
    if !gfx.as_deref_mut().is_some_and(|g| g.end_frame()) {
        return Ok(());
    }
    if let Some(g) = gfx.as_deref_mut() {
        g.begin_frame();
    }
    term.draw_cleared(|f| {
        view(f, gfx.as_deref_mut());
        gfx.as_deref_mut().map(Graphics::take_prelude)
    })?;
    if let Some(g) = gfx {
        g.end_frame();
    }
    Ok(())
}

/// The queries sent to the terminal: its version, kitty graphics (with deflated pixels,
/// and, where `shared_memory` names a probe object, read from this machine's shared
/// memory), device attributes (sixel), cell size, and a status report that every terminal
/// answers, so the answer has an end. Inside tmux, which answers them itself, kitty's
/// queries are left out: tmux takes an APC string as the pane's title (it showed
/// `"Gi=31,s=1,v=1,a=q,t=d"` in the status line after the studio had gone) and cannot
/// answer them anyway.
pub fn query_text(inside_tmux: bool, shared_memory: Option<String>) -> String {
    let options = QueryStdioOptions {
        blacklist_protocols: if inside_tmux {
            vec![ProtocolType::Kitty]
        } else {
            Vec::new()
        },
        kitty_compression: true,
        kitty_shared_memory_object: shared_memory.filter(|_| !inside_tmux),
        ..QueryStdioOptions::default()
    };
    VERSION_QUERY.to_string() + &Parser::query(false, options)
}

/// How long the terminal has to answer.
pub const QUERY_TIMEOUT: Duration = Duration::from_millis(500);

/// Asks the terminal (in raw mode, before anything else reads its input) and returns its
/// answer up to the status report, or what came before the timeout (None: nothing).
#[cfg(unix)]
pub fn ask_terminal(inside_tmux: bool) -> Option<String> {
    let probe = kitty::probe_name();
    let answer = read_answer(&query_text(inside_tmux, probe.clone()));
    if let Some(name) = probe {
        kitty::remove_object(&name);
    }
    answer
}

/// Writes `query` and reads the answer up to the status report, or to the timeout.
#[cfg(unix)]
fn read_answer(query: &str) -> Option<String> {
    use std::io::Write;
    let mut out = std::io::stdout();
    out.write_all(query.as_bytes()).ok()?;
    out.flush().ok()?;
    let deadline = std::time::Instant::now() + QUERY_TIMEOUT;
    let mut answer = Vec::new();
    let mut buf = [0u8; 256];
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            break;
        }
        let mut fd = libc::pollfd {
            fd: 0,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd for the duration of the call.
        let ready = unsafe { libc::poll(&mut fd, 1, left.as_millis().max(1) as i32) };
        if ready <= 0 {
            break;
        }
        // SAFETY: reads at most buf.len() bytes into buf, which outlives the call.
        let n = unsafe { libc::read(0, buf.as_mut_ptr().cast(), buf.len()) };
        if n <= 0 {
            break;
        }
        answer.extend_from_slice(&buf[..n as usize]);
        if answer.windows(4).any(|w| w == b"\x1b[0n") {
            break;
        }
    }
    (!answer.is_empty()).then(|| String::from_utf8_lossy(&answer).into_owned())
}

#[cfg(not(unix))]
pub fn ask_terminal(_inside_tmux: bool) -> Option<String> {
    None
}

/// A cell's pixels from the tty's window size, where the terminal reports it.
#[cfg(unix)]
pub fn tty_cell_size() -> Option<(u16, u16)> {
    // SAFETY: TIOCGWINSZ fills the winsize it is given.
    let mut ws: libc::winsize = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::ioctl(1, libc::TIOCGWINSZ, &mut ws) } == 0;
    (ok && ws.ws_col > 0 && ws.ws_row > 0 && ws.ws_xpixel > 0 && ws.ws_ypixel > 0)
        .then(|| (ws.ws_xpixel / ws.ws_col, ws.ws_ypixel / ws.ws_row))
}

#[cfg(not(unix))]
pub fn tty_cell_size() -> Option<(u16, u16)> {
    None
}

/// Redraws a second: capped lower over SSH and inside tmux, where a slow link or the
/// multiplexer would otherwise fall behind a stream of progressive passes.
pub fn default_max_fps(env: &TermEnv) -> u32 {
    if env.ssh || env.tmux {
        15
    } else {
        60
    }
}

/// The preview drawn through a graphics protocol; the image is encoded again only when
/// it changed.
pub struct Graphics {
    picker: Picker,
    decision: Decision,
    kitty: KittyImages,
    /// Kitty transmissions of this frame's images, to be written before its synchronized
    /// update (see [`super::kitty`]).
    prelude: String,
    shown: Option<(PreviewImage, Rect, Protocol)>,
    /// Where this frame drew the image, and whether a frame drew it elsewhere than the
    /// one before (see [`Graphics::end_frame`]).
    drawn: Option<Rect>,
    reframed: bool,
}

impl Graphics {
    /// None for half-blocks (drawn by the studio's own widget).
    pub fn new(decision: Decision) -> Option<Graphics> {
        let (cw, ch) = decision.cell_px?;
        if decision.protocol == ProtocolType::Halfblocks {
            return None;
        }
        // The picker that takes a known cell size (the query was ours); it also turns
        // tmux's passthrough on when inside tmux.
        #[allow(deprecated)]
        let mut picker = Picker::from_fontsize(FontSize::new(cw, ch));
        picker.set_protocol_type(decision.protocol);
        let kitty = KittyImages::new(decision.kitty, picker.tmux_detected());
        Some(Graphics {
            picker,
            decision,
            kitty,
            prelude: String::new(),
            shown: None,
            drawn: None,
            reframed: false,
        })
    }

    /// The terminal asked and the preview's protocol decided (None: half-blocks).
    pub fn ask(choice: GraphicsChoice) -> Option<Graphics> {
        Graphics::new(detect(choice).0)
    }

    /// Called before each frame is drawn.
    pub fn begin_frame(&mut self) {
        self.drawn = None;
    }

    /// Called after each frame: true when the image moved, changed its size or was not
    /// drawn at all after being shown, so that the screen must be cleared and drawn again.
    /// Some terminals keep an image's pixels until the whole screen is cleared (Konsole
    /// 22.12 kept them under written text, ECH, EL and ED 0 alike, so a whole preview's
    /// strips stayed around the smaller side-by-side compare).
    pub fn end_frame(&mut self) -> bool {
        let gone = self.drawn.is_none() && self.shown.is_some();
        if gone {
            self.shown = None;
        }
        std::mem::take(&mut self.reframed) || gone
    }

    pub fn decision(&self) -> Decision {
        self.decision
    }

    /// What must reach the terminal before this frame's synchronized update (kitty
    /// transmissions), taken.
    pub fn take_prelude(&mut self) -> String {
        std::mem::take(&mut self.prelude)
    }

    /// Draws `image` centred in `area` (the image is at most the area's pixels).
    pub fn draw(&mut self, f: &mut Frame, area: Rect, image: &PreviewImage) {
        if image.width == 0 || image.height == 0 || area.width == 0 || area.height == 0 {
            return;
        }
        let (cw, ch) = self.decision.cell_px.unwrap_or((1, 1));
        let (cw, ch) = (cw.max(1) as u32, ch.max(1) as u32);
        // An image larger than the area is shrunk to fit it, its proportions kept.
        let (aw, ah) = (area.width as u32 * cw, area.height as u32 * ch);
        let (iw, ih) = if image.width > aw || image.height > ah {
            let s = (aw as f64 / image.width as f64).min(ah as f64 / image.height as f64);
            let side = |v: u32| ((v as f64 * s).floor() as u32).max(1);
            (side(image.width), side(image.height))
        } else {
            (image.width, image.height)
        };
        let cols = (iw.div_ceil(cw) as u16).min(area.width);
        let rows = (ih.div_ceil(ch) as u16).min(area.height);
        let at = Rect::new(
            area.x + (area.width - cols) / 2,
            area.y + (area.height - rows) / 2,
            cols,
            rows,
        );
        let before = self.shown.as_ref().map(|(_, r, _)| *r);
        let stale = self
            .shown
            .as_ref()
            .is_none_or(|(img, r, _)| img != image || *r != at);
        if stale {
            let Some(rgb) = image::RgbImage::from_raw(image.width, image.height, image.rgb.clone())
            else {
                return;
            };
            let mut rgb = image::DynamicImage::ImageRgb8(rgb);
            if (iw, ih) != (image.width, image.height) {
                rgb = rgb.resize_exact(iw, ih, image::imageops::FilterType::Triangle);
            }
            let size = Size::new(cols, rows);
            let made = if self.decision.protocol == ProtocolType::Kitty {
                self.kitty.encode(rgb, size).map(|(p, transmit)| {
                    self.prelude.push_str(&transmit);
                    p
                })
            } else {
                self.picker.new_protocol(rgb, size, Resize::Fit(None))
            };
            match made {
                Ok(p) => self.shown = Some((image.clone(), at, p)),
                Err(_) => return,
            }
        }
        if let Some((_, r, p)) = &self.shown {
            f.render_widget(Image::new(p), *r);
            self.drawn = Some(*r);
            self.reframed |= before.is_some_and(|old| old != *r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KITTY_OK: &str = "\x1b_Gi=31;OK\x1b\\";
    const DA1_SIXEL: &str = "\x1b[?62;4;22c";
    const DA1_PLAIN: &str = "\x1b[?1;2c";
    const CELL_10X20: &str = "\x1b[6;20;10t";
    const STATUS: &str = "\x1b[0n";

    fn auto(answer: &str, env: &TermEnv) -> Decision {
        decide(GraphicsChoice::Auto, Some(answer), env, None)
    }

    /// kitty before 0.28 (Debian 12 has 0.26.5) cannot show ratatui-image's placeholders;
    /// later kitty and other terminals answering for kitty graphics keep it.
    #[test]
    fn an_old_kitty_keeps_the_half_blocks() {
        let env = TermEnv::default();
        let with = |version: &str| {
            let v = format!("\x1bP>|{version}\x1b\\");
            auto(
                &format!("{v}{KITTY_OK}{DA1_PLAIN}{CELL_10X20}{STATUS}"),
                &env,
            )
        };
        assert_eq!(with("kitty(0.26.5)"), Decision::HALFBLOCKS);
        assert_eq!(with("kitty(0.27.1)"), Decision::HALFBLOCKS);
        assert_eq!(with("kitty(0.28.0)").protocol, ProtocolType::Kitty);
        assert_eq!(with("kitty(0.39.1)").protocol, ProtocolType::Kitty);
        assert_eq!(with("ghostty 1.1.3").protocol, ProtocolType::Kitty);
        // The version's answer is taken out before the rest is parsed.
        assert_eq!(with("kitty(0.31.0)").cell_px, Some((10, 20)));
        let v = "\x1bP>|kitty(0.26.5)\x1b\\";
        assert_eq!(
            version(&format!("{KITTY_OK}{v}{STATUS}")),
            Some("kitty(0.26.5)")
        );
        assert_eq!(version(KITTY_OK), None);
        // Forced, it is kitty whatever the version.
        let answer = format!("{v}{KITTY_OK}{CELL_10X20}{STATUS}");
        let forced = decide(GraphicsChoice::Kitty, Some(&answer), &env, None);
        assert_eq!(forced.protocol, ProtocolType::Kitty);
    }

    #[test]
    fn the_protocol_follows_the_answer() {
        let env = TermEnv::default();
        let kitty = auto(&format!("{KITTY_OK}{DA1_SIXEL}{CELL_10X20}{STATUS}"), &env);
        assert_eq!(kitty.protocol, ProtocolType::Kitty, "kitty is preferred");
        assert_eq!(kitty.cell_px, Some((10, 20)));
        assert_eq!((kitty.kitty, kitty.name()), (Transfer::Direct, "kitty"));
        // Its answers to the deflated and the shared-memory probes choose the transfer.
        let zlib = auto(
            &format!("{KITTY_OK}\x1b_Gi=32;OK\x1b\\{CELL_10X20}{STATUS}"),
            &env,
        );
        assert_eq!(
            (zlib.kitty, zlib.name()),
            (Transfer::Compressed, "kitty/zlib")
        );
        let shm = format!("{KITTY_OK}\x1b_Gi=32;OK\x1b\\\x1b_Gi=33;OK\x1b\\{CELL_10X20}{STATUS}");
        assert_eq!(auto(&shm, &env).kitty, Transfer::SharedMemory);
        let refused =
            format!("{KITTY_OK}\x1b_Gi=33;ENOENT:no such object\x1b\\{CELL_10X20}{STATUS}");
        assert_eq!(auto(&refused, &env).kitty, Transfer::Direct);
        let sixel = auto(&format!("{DA1_SIXEL}{CELL_10X20}{STATUS}"), &env);
        assert_eq!(sixel.protocol, ProtocolType::Sixel);
        let plain = auto(&format!("{DA1_PLAIN}{CELL_10X20}{STATUS}"), &env);
        assert_eq!(plain, Decision::HALFBLOCKS);
        // No answer at all, or only the status report: half-blocks.
        assert_eq!(
            decide(GraphicsChoice::Auto, None, &env, Some((8, 16))),
            Decision::HALFBLOCKS
        );
        assert_eq!(auto(STATUS, &env), Decision::HALFBLOCKS);
    }

    #[test]
    fn graphics_need_a_cell_size() {
        let env = TermEnv::default();
        // Sixel but no cell size in the answer: the tty's, else half-blocks.
        let answer = format!("{DA1_SIXEL}{STATUS}");
        assert_eq!(auto(&answer, &env), Decision::HALFBLOCKS);
        let d = decide(GraphicsChoice::Auto, Some(&answer), &env, Some((9, 18)));
        assert_eq!(
            (d.protocol, d.cell_px),
            (ProtocolType::Sixel, Some((9, 18)))
        );
    }

    #[test]
    fn terminals_that_draw_badly_and_iterm2_are_told_apart_by_the_environment() {
        let wezterm = TermEnv {
            term_program: "WezTerm".into(),
            wezterm: true,
            ..TermEnv::default()
        };
        let answer = format!("{KITTY_OK}{DA1_SIXEL}{CELL_10X20}{STATUS}");
        assert_eq!(auto(&answer, &wezterm).protocol, ProtocolType::Iterm2);
        let konsole = TermEnv {
            konsole: true,
            ..TermEnv::default()
        };
        assert_eq!(auto(&answer, &konsole).protocol, ProtocolType::Iterm2);
        // WezTerm that does not say so in TERM_PROGRAM: not known to take iTerm2's images.
        let untrusted = TermEnv {
            wezterm: true,
            ..TermEnv::default()
        };
        assert_eq!(auto(&answer, &untrusted), Decision::HALFBLOCKS);
        let iterm = TermEnv {
            lc_terminal: "iTerm2".into(),
            ..TermEnv::default()
        };
        let d = auto(&format!("{DA1_PLAIN}{CELL_10X20}{STATUS}"), &iterm);
        assert_eq!(d.protocol, ProtocolType::Iterm2);
    }

    #[test]
    fn a_forced_protocol_is_used_with_any_answer() {
        let env = TermEnv::default();
        let answer = format!("{DA1_PLAIN}{CELL_10X20}{STATUS}");
        for (choice, p) in [
            (GraphicsChoice::Kitty, ProtocolType::Kitty),
            (GraphicsChoice::Sixel, ProtocolType::Sixel),
            (GraphicsChoice::Iterm2, ProtocolType::Iterm2),
        ] {
            assert_eq!(decide(choice, Some(&answer), &env, None).protocol, p);
        }
        let kitty = format!("{KITTY_OK}{CELL_10X20}{STATUS}");
        assert_eq!(
            decide(GraphicsChoice::Halfblocks, Some(&kitty), &env, None),
            Decision::HALFBLOCKS
        );
        assert!("sixel".parse::<GraphicsChoice>().is_ok());
        assert!("png".parse::<GraphicsChoice>().is_err());
    }

    #[test]
    fn an_image_that_moves_or_goes_asks_for_a_cleared_screen() {
        let decision = Decision {
            protocol: ProtocolType::Iterm2,
            cell_px: Some((10, 20)),
            kitty: Transfer::Direct,
        };
        let mut g = Graphics::new(decision).expect("an image protocol");
        let mut term = ratatui::Terminal::new(ratatui::backend::TestBackend::new(40, 12)).unwrap();
        let area = Rect::new(0, 0, 40, 12);
        let mut frame = |g: &mut Graphics, image: Option<&PreviewImage>| {
            g.begin_frame();
            term.draw(|f| {
                if let Some(image) = image {
                    g.draw(f, area, image);
                }
            })
            .unwrap();
            g.end_frame()
        };
        let full = PreviewImage::filled(400, 240, [0, 90, 0]);
        let wide = PreviewImage::filled(400, 100, [0, 90, 0]);
        assert!(!frame(&mut g, Some(&full)), "the first image");
        assert!(!frame(&mut g, Some(&full)), "the same place");
        let other = PreviewImage::filled(400, 240, [9, 90, 0]);
        assert!(
            !frame(&mut g, Some(&other)),
            "another image in the same place"
        );
        assert!(frame(&mut g, Some(&wide)), "a smaller image, centred lower");
        assert!(!frame(&mut g, Some(&wide)));
        assert!(frame(&mut g, None), "no image where one was");
        assert!(!frame(&mut g, None));
        assert!(!frame(&mut g, Some(&full)), "an image where none was");
    }

    /// A kitty image is sent before the frame (the prelude), at most the area's pixels in
    /// its own proportions, on as many cells as it covers.
    #[test]
    fn a_kitty_image_fits_the_area_and_is_sent_apart() {
        let decision = Decision {
            protocol: ProtocolType::Kitty,
            cell_px: Some((10, 20)),
            kitty: Transfer::Direct,
        };
        let mut g = Graphics::new(decision).expect("an image protocol");
        let mut term = ratatui::Terminal::new(ratatui::backend::TestBackend::new(10, 10)).unwrap();
        let area = Rect::new(0, 0, 10, 10);
        for ((w, h), want) in [
            ((800, 800), "s=100,v=100,c=10,r=5"),
            ((60, 60), "s=60,v=60,c=6,r=3"),
            ((100, 400), "s=50,v=200,c=5,r=10"),
        ] {
            let image = PreviewImage::filled(w, h, [0, 90, 0]);
            term.draw(|f| g.draw(f, area, &image)).unwrap();
            let prelude = g.take_prelude();
            let head = &prelude[..prelude.len().min(80)];
            assert!(prelude.contains(want), "{w}x{h}: {head:?}");
            let cells = &term.backend().buffer().content;
            assert!(cells.iter().all(|c| !c.symbol().contains('\x1b')));
        }
    }

    #[test]
    fn the_redraw_cap_is_lower_over_ssh_and_in_tmux() {
        let local = TermEnv::default();
        assert_eq!(default_max_fps(&local), 60);
        for env in [
            TermEnv {
                ssh: true,
                ..TermEnv::default()
            },
            TermEnv {
                tmux: true,
                ..TermEnv::default()
            },
        ] {
            assert_eq!(default_max_fps(&env), 15);
        }
    }

    #[test]
    fn the_query_asks_for_kitty_sixel_the_cell_size_and_a_status() {
        let q = query_text(false, None);
        assert!(q.contains("\x1b_Gi=31"), "{q:?}");
        assert!(q.contains("\x1b[c") && q.contains("\x1b[16t") && q.ends_with("\x1b[5n"));
        assert!(q.starts_with("\x1b[>0q"));
        // Deflated pixels asked for always, shared memory only with a probe object.
        assert!(q.contains("\x1b_Gi=32,") && q.contains("o=z;"), "{q:?}");
        assert!(!q.contains("t=s"), "{q:?}");
        #[cfg(unix)]
        {
            let name = kitty::probe_name().expect("a probe name");
            let q = query_text(false, Some(name.clone()));
            assert!(q.contains("\x1b_Gi=33,s=1,v=1,a=q,t=s,f=32;"), "{q:?}");
            let object = std::path::Path::new("/dev/shm").join(&name[1..]);
            let written = object.exists();
            kitty::remove_object(&name);
            assert!(!object.exists(), "the probe object is removed");
            assert!(written || !std::path::Path::new("/dev/shm").is_dir());
        }
        // Inside tmux, no APC string (tmux would make it the pane's title).
        let t = query_text(true, Some("/rtui-probe".into()));
        assert!(!t.contains("\x1b_"), "{t:?}");
        assert!(t.starts_with("\x1b[>0q") && t.contains("\x1b[c") && t.ends_with("\x1b[5n"));
    }
}
