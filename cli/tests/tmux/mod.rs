//! A tmux session for end-to-end tests of the terminal programs: the real binary driven
//! with send-keys and read with capture-pane.
#![allow(dead_code)]

use std::process::Command;
use std::time::{Duration, Instant};

pub struct Session {
    pub name: String,
}

impl Session {
    pub fn tmux(&self, args: &[&str]) -> String {
        let o = Command::new("tmux").args(args).output().expect("tmux runs");
        String::from_utf8_lossy(&o.stdout).into_owned()
    }
    pub fn screen(&self) -> String {
        self.tmux(&["capture-pane", "-p", "-t", &self.name])
    }
    pub fn screen_colors(&self) -> String {
        self.tmux(&["capture-pane", "-p", "-e", "-t", &self.name])
    }
    pub fn keys(&self, k: &str) {
        self.tmux(&["send-keys", "-t", &self.name, k]);
    }
    /// Key presses one after another: Esc then a letter sent at once would read as
    /// Alt+letter.
    pub fn press(&self, keys: &[&str]) {
        for k in keys {
            self.keys(k);
            std::thread::sleep(Duration::from_millis(60));
        }
    }
    /// Polls the screen until `pred` holds (or fails after `secs`).
    pub fn wait(&self, what: &str, secs: u64, pred: impl Fn(&str) -> bool) -> String {
        self.poll(secs, &pred)
            .unwrap_or_else(|| panic!("timed out waiting for {what}; screen:\n{}", self.screen()))
    }
    /// Polls the screen until `pred` holds; None after `secs`.
    pub fn poll(&self, secs: u64, pred: impl Fn(&str) -> bool) -> Option<String> {
        let t = Instant::now();
        loop {
            let s = self.screen();
            if pred(&s) {
                return Some(s);
            }
            if t.elapsed() > Duration::from_secs(secs) {
                return None;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    pub fn alive(&self) -> bool {
        Command::new("tmux")
            .args(["has-session", "-t", &self.name])
            .status()
            .is_ok_and(|s| s.success())
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["kill-session", "-t", &self.name])
            .status();
    }
}
