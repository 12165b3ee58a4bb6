//! The redraw cap: at most so many frames a second on average however fast progressive
//! passes arrive, a short burst at once (a key's own frame and the frame it asked for are
//! not held back), and the latest state always drawn in the end.

use std::time::{Duration, Instant};

/// Frames that may be drawn back to back before the cap holds them to its rate.
pub const BURST: f64 = 3.0;

pub struct RedrawCap {
    /// Frames a second (0: no cap).
    fps: f64,
    /// Frames that may be drawn now (a token bucket of `BURST`).
    tokens: f64,
    at: Option<Instant>,
}

impl RedrawCap {
    /// At most `fps` frames a second on average (0: no cap).
    pub fn new(fps: u32) -> RedrawCap {
        RedrawCap {
            fps: fps as f64,
            tokens: BURST,
            at: None,
        }
    }

    fn refill(&mut self, now: Instant) {
        if let Some(t) = self.at {
            let dt = now.saturating_duration_since(t).as_secs_f64();
            self.tokens = (self.tokens + dt * self.fps).min(BURST);
        }
        self.at = Some(now);
    }

    /// True (and the frame counted) if a frame may be drawn at `now`.
    pub fn take(&mut self, now: Instant) -> bool {
        if self.fps == 0.0 {
            return true;
        }
        self.refill(now);
        // (A token's worth within rounding: `wait` rounds to whole microseconds.)
        if self.tokens >= 1.0 - 1e-6 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }

    /// How long until a frame may be drawn.
    pub fn wait(&self, now: Instant) -> Duration {
        if self.fps == 0.0 {
            return Duration::ZERO;
        }
        let dt = self
            .at
            .map_or(0.0, |t| now.saturating_duration_since(t).as_secs_f64());
        let tokens = (self.tokens + dt * self.fps).min(BURST);
        Duration::from_micros((((1.0 - tokens) / self.fps).max(0.0) * 1e6).ceil() as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A preview pass every `every` for `length`, the loop drawing whenever the cap
    /// allows and waking when it next may: (frames drawn, when the last pass was drawn).
    fn stream(fps: u32, every: Duration, length: Duration) -> (u32, Duration) {
        let t0 = Instant::now();
        let end = t0 + length;
        let mut cap = RedrawCap::new(fps);
        let (mut now, mut next_pass) = (t0, t0);
        let (mut dirty, mut frames, mut drawn_at) = (false, 0, Duration::ZERO);
        loop {
            while next_pass <= now && next_pass <= end {
                dirty = true;
                next_pass += every;
            }
            if dirty && cap.take(now) {
                dirty = false;
                frames += 1;
                drawn_at = now - t0;
            }
            let more = next_pass <= end;
            if !dirty && !more {
                return (frames, drawn_at);
            }
            let mut wake = if more { next_pass } else { end + length };
            if dirty {
                wake = wake.min(now + cap.wait(now));
            }
            now = wake;
        }
    }

    #[test]
    fn a_stream_of_passes_is_drawn_at_most_at_the_cap_and_the_last_one_is_drawn() {
        let length = Duration::from_secs(2);
        let (frames, last) = stream(15, Duration::from_millis(3), length);
        // 2 s at 15 a second, plus the burst drawn at once.
        assert!(frames <= 30 + BURST as u32, "{frames} frames");
        assert!(frames >= 29, "{frames} frames: the cap is not a stall");
        assert!(last >= length && last <= length + Duration::from_secs_f64(1.0 / 15.0));
        // Slower than the cap: every pass is drawn.
        let (frames, _) = stream(15, Duration::from_millis(100), length);
        assert_eq!(frames, 21);
    }

    #[test]
    fn after_a_pause_a_key_s_frames_are_drawn_at_once() {
        let t0 = Instant::now();
        let mut cap = RedrawCap::new(15);
        let ms = |m: u64| t0 + Duration::from_millis(m);
        // A stream empties the bucket...
        let drawn = (0..10).filter(|&k| cap.take(ms(k))).count();
        assert_eq!(drawn, BURST as usize);
        assert!(cap.wait(ms(10)) > Duration::from_millis(50));
        // ...a second of quiet fills it: the key's title and its new pixels both go out.
        assert!(cap.take(ms(1010)) && cap.take(ms(1020)));
    }

    #[test]
    fn no_cap_draws_every_pass() {
        let (frames, _) = stream(0, Duration::from_millis(3), Duration::from_millis(300));
        assert_eq!(frames, 101);
    }
}
