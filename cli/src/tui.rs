//! The terminal of the studio and the billiard game: raw mode and the alternate screen for
//! as long as the program runs (undone in one place, `Drop`, whichever way it ends), the
//! input thread, and drawing.

use ratatui::crossterm::event::{self, Event as TermEvent, KeyEventKind};
pub use ratatui::crossterm::event::{
    KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::Duration;

pub struct Terminal {
    inner: ratatui::DefaultTerminal,
    stop: Arc<AtomicBool>,
    /// Set by the hang-up signal (once the input thread runs).
    hung_up: Arc<AtomicBool>,
    /// Set by SIGTERM or SIGINT from outside (in raw mode Ctrl-C is a key).
    terminated: Arc<AtomicBool>,
    /// The input is read from standard input, a terminal when the input thread started.
    on_stdin: bool,
    input: Option<std::thread::JoinHandle<()>>,
    restored: bool,
    mouse: bool,
}

/// What the input thread passes on: key presses, new sizes, and the terminal gone (a hang-up
/// signal, or its input cannot be read any more: a closed window or a dropped SSH link).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    Key(KeyEvent),
    /// Only after [`Terminal::capture_mouse`].
    Mouse(MouseEvent),
    Resize(u16, u16),
    Closed,
    /// Asked to stop by a signal (`kill`): the program ends now, its terminal restored.
    Terminated,
}

impl Terminal {
    /// Takes over the terminal and starts sending its keys and resizes to `events`, as
    /// `map` turns them into the program's events (None: ignored).
    pub fn start<E: Send + 'static>(
        events: Sender<E>,
        map: fn(Input) -> Option<E>,
    ) -> std::io::Result<Terminal> {
        let mut t = Terminal::open()?;
        t.listen(events, map)?;
        Ok(t)
    }

    /// Takes over the terminal (raw mode, the alternate screen) without reading its input
    /// yet, so that the program can ask the terminal something first.
    pub fn open() -> std::io::Result<Terminal> {
        Ok(Terminal {
            inner: ratatui::try_init()?,
            stop: Arc::new(AtomicBool::new(false)),
            hung_up: Arc::new(AtomicBool::new(false)),
            terminated: Arc::new(AtomicBool::new(false)),
            on_stdin: false,
            input: None,
            restored: false,
            mouse: false,
        })
    }

    /// Starts the input thread (once).
    pub fn listen<E: Send + 'static>(
        &mut self,
        events: Sender<E>,
        map: fn(Input) -> Option<E>,
    ) -> std::io::Result<()> {
        if self.input.is_some() {
            return Ok(());
        }
        let flag = self.stop.clone();
        // A closed window or a dropped link sends the hang-up signal, whose default action
        // ends the process at once: queued renders would be lost. Caught, it is the
        // terminal gone, and the program decides (the studio finishes its renders).
        let hung_up = self.hung_up.clone();
        // Killed by their default action, the terminal would stay raw, on the alternate
        // screen, with the mouse captured.
        let terminated = self.terminated.clone();
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
            signal_hook::flag::register(SIGHUP, hung_up.clone())?;
            signal_hook::flag::register(SIGTERM, terminated.clone())?;
            signal_hook::flag::register(SIGINT, terminated.clone())?;
        }
        use std::io::IsTerminal;
        // The input source reads standard input when it is the terminal.
        let on_stdin = std::io::stdin().is_terminal();
        self.on_stdin = on_stdin;
        let outputs = [
            (std::io::stdout().is_terminal(), 1),
            (std::io::stderr().is_terminal(), 2),
        ];
        let input = std::thread::Builder::new()
            .name("input".into())
            .spawn(move || {
                let gone = || {
                    silence(&outputs);
                    if let Some(ev) = map(Input::Closed) {
                        let _ = events.send(ev);
                    }
                };
                while !flag.load(Ordering::Relaxed) {
                    if hung_up.load(Ordering::Relaxed) || (on_stdin && stdin_hung_up()) {
                        return gone();
                    }
                    if terminated.load(Ordering::Relaxed) {
                        if let Some(ev) = map(Input::Terminated) {
                            let _ = events.send(ev);
                        }
                        return;
                    }
                    let ev = match event::poll(Duration::from_millis(50)).and_then(|ready| {
                        if ready {
                            event::read().map(Some)
                        } else {
                            Ok(None)
                        }
                    }) {
                        Ok(None) => continue,
                        Ok(Some(TermEvent::Key(k))) if k.kind != KeyEventKind::Release => {
                            map(Input::Key(k))
                        }
                        Ok(Some(TermEvent::Resize(width, height))) => {
                            map(Input::Resize(width, height))
                        }
                        Ok(Some(TermEvent::Mouse(m))) => map(Input::Mouse(m)),
                        Ok(Some(_)) => None,
                        // Reading again would fail at once, for ever (a busy loop).
                        Err(_) => return gone(),
                    };
                    if let Some(ev) = ev {
                        if events.send(ev).is_err() {
                            return;
                        }
                    }
                }
            });
        match input {
            Ok(h) => {
                self.input = Some(h);
                Ok(())
            }
            Err(e) => {
                self.stop();
                Err(e)
            }
        }
    }

    /// Whether the terminal hung up (a failed draw is then no failure of the program).
    pub fn hung_up(&self) -> bool {
        self.hung_up.load(Ordering::Relaxed) || (self.on_stdin && stdin_hung_up())
    }

    /// Whether a signal asked the program to stop.
    pub fn terminated(&self) -> bool {
        self.terminated.load(Ordering::Relaxed)
    }

    /// The size in cells.
    pub fn size(&self) -> (u16, u16) {
        self.inner
            .size()
            .map(|s| (s.width, s.height))
            .unwrap_or((80, 24))
    }

    /// Draws the whole screen as one synchronized update (no tearing over slow links).
    /// `view` composes the frame and returns what must reach the terminal before the
    /// update begins (kitty image transmissions, larger than kitty keeps of an update).
    pub fn draw_after(
        &mut self,
        view: impl FnOnce(&mut ratatui::Frame) -> Option<String>,
    ) -> std::io::Result<()> {
        self.present(false, view)
    }

    /// [`Terminal::draw_after`] on a cleared screen (images too), every cell drawn anew,
    /// in the same synchronized update as the clearing.
    pub fn draw_cleared(
        &mut self,
        view: impl FnOnce(&mut ratatui::Frame) -> Option<String>,
    ) -> std::io::Result<()> {
        self.present(true, view)
    }

    fn present(
        &mut self,
        cleared: bool,
        view: impl FnOnce(&mut ratatui::Frame) -> Option<String>,
    ) -> std::io::Result<()> {
        use ratatui::crossterm::{execute, terminal};
        use std::io::Write;
        // ratatui's `draw` split in two: the frame composed, the prelude written, then
        // the buffer's changes sent (the studio and the game show no cursor).
        self.inner.autoresize()?;
        if cleared {
            // Both buffers blank, so that every cell of the frame is sent onto the cleared
            // screen. (Not ratatui's `clear`: it asks for the cursor's position, which a
            // terminal holding a synchronized update answers only at its end: kitty's 2 s
            // timeout, and the studio gave up.)
            self.inner.swap_buffers();
            self.inner.swap_buffers();
        }
        let prelude = view(&mut self.inner.get_frame());
        let mut out = std::io::stdout();
        if let Some(p) = prelude.filter(|p| !p.is_empty()) {
            out.write_all(p.as_bytes())?;
        }
        let _ = execute!(out, terminal::BeginSynchronizedUpdate);
        let drawn = if cleared {
            ratatui::backend::Backend::clear(self.inner.backend_mut())
        } else {
            Ok(())
        }
        .and_then(|_| self.inner.apply_buffer().map(|_| ()));
        let _ = execute!(std::io::stdout(), terminal::EndSynchronizedUpdate);
        drawn
    }

    /// Asks the terminal for mouse presses, drags and the wheel (given back on stop). The
    /// terminal's own selection then needs Shift held, in most terminals.
    pub fn capture_mouse(&mut self) -> std::io::Result<()> {
        use ratatui::crossterm::{event::EnableMouseCapture, execute};
        execute!(std::io::stdout(), EnableMouseCapture)?;
        self.mouse = true;
        Ok(())
    }

    /// Stops the input thread and gives the terminal back.
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.input.take() {
            let _ = h.join();
        }
        if !self.restored {
            self.restored = true;
            if self.mouse {
                use ratatui::crossterm::{event::DisableMouseCapture, execute};
                let _ = execute!(std::io::stdout(), DisableMouseCapture);
            }
            // Not `ratatui::restore`: it reports a failure on stderr, and printing to a
            // terminal that hung up panics.
            let _ = ratatui::try_restore();
        }
    }
}

/// Whether standard input (a terminal when the input thread started) has hung up. Not
/// every hang-up comes with the signal (a program started with `nohup`, or outside the
/// terminal's foreground group), and the input source then only sees reads of nothing.
fn stdin_hung_up() -> bool {
    #[cfg(unix)]
    {
        let mut fd = libc::pollfd {
            fd: 0,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, a zero timeout; poll only writes its `revents`.
        let ready = unsafe { libc::poll(&mut fd, 1, 0) };
        ready == 1 && fd.revents & libc::POLLHUP != 0
    }
    #[cfg(not(unix))]
    false
}

/// Points the standard outputs that were the terminal at /dev/null. A terminal that hung
/// up fails every write, and the standard library's printing and ratatui's restoring of
/// the terminal (on its drop) panic on such a failure.
fn silence(outputs: &[(bool, i32)]) {
    #[cfg(unix)]
    {
        // SAFETY: a path that is a C string; the descriptor is checked before use.
        let null = unsafe { libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY | libc::O_CLOEXEC) };
        if null < 0 {
            return;
        }
        for &(_, fd) in outputs.iter().filter(|(tty, _)| *tty) {
            // SAFETY: dup2 replaces the descriptor atomically; a writer in another thread
            // writes to the dead terminal or to /dev/null, never to a closed descriptor.
            unsafe { libc::dup2(null, fd) };
        }
        // SAFETY: `null` is ours and no longer needed (its duplicates stay open).
        unsafe { libc::close(null) };
    }
}

impl Drop for Terminal {
    fn drop(&mut self) {
        self.stop();
    }
}
