//! The redraw cap: at most so many frames a second, however fast progressive passes
//! arrive, and the latest state always drawn in the end.

use std::time::{Duration, Instant};

pub struct RedrawCap {
    interval: Duration,
    last: Option<Instant>,
}

impl RedrawCap {
    /// At most `fps` frames a second (0: no cap).
    pub fn new(fps: u32) -> RedrawCap {
        RedrawCap {
            interval: if fps == 0 {
                Duration::ZERO
            } else {
                Duration::from_secs_f64(1.0 / fps as f64)
            },
            last: None,
        }
    }

    /// True (and the frame counted) if a frame may be drawn at `now`.
    pub fn take(&mut self, now: Instant) -> bool {
        if self.last.is_some_and(|t| now < t + self.interval) {
            return false;
        }
        self.last = Some(now);
        true
    }

    /// How long until a frame may be drawn.
    pub fn wait(&self, now: Instant) -> Duration {
        self.last.map_or(Duration::ZERO, |t| {
            (t + self.interval).saturating_duration_since(now)
        })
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
        // 2 s at 15 a second, plus the first frame at once.
        assert!(frames <= 31, "{frames} frames");
        assert!(frames >= 29, "{frames} frames: the cap is not a stall");
        assert!(last >= length && last <= length + Duration::from_secs_f64(1.0 / 15.0));
        // Slower than the cap: every pass is drawn.
        let (frames, _) = stream(15, Duration::from_millis(100), length);
        assert_eq!(frames, 21);
    }

    #[test]
    fn no_cap_draws_every_pass() {
        let (frames, _) = stream(0, Duration::from_millis(3), Duration::from_millis(300));
        assert_eq!(frames, 101);
    }
}
