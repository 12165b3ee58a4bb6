//! The RAY schema, declared once: every element with its attributes (kind, range, default)
//! and its children (how many), in [`elements`]. The validator, the builders' defaults, the
//! error messages, the generated reference (`turboray schema`) and the tests all read it.

mod elements;

pub use elements::*;
use std::fmt::Write;

/// The largest sample count any element takes.
pub const MAX_SAMPLES: u64 = 65536;
/// The largest image side.
pub const MAX_IMAGE_SIDE: u64 = 16384;
/// Recursion runs on the thread stack; deeper than this is refused.
pub const MAX_DEPTH: u64 = 64;

/// The values a number may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any finite number.
    Any,
    /// Greater than 0.
    Positive,
    /// 0 or more.
    NonNegative,
    /// Strictly between the bounds.
    Open(f32, f32),
    /// From the first bound (excluded) to the second (included).
    LeftOpen(f32, f32),
    /// From the first bound to the second, both included.
    Closed(f32, f32),
}

impl Range {
    pub fn contains(self, v: f32) -> bool {
        match self {
            Range::Any => true,
            Range::Positive => v > 0.0,
            Range::NonNegative => v >= 0.0,
            Range::Open(a, b) => v > a && v < b,
            Range::LeftOpen(a, b) => v > a && v <= b,
            Range::Closed(a, b) => (a..=b).contains(&v),
        }
    }

    /// Completes "must be ...".
    pub fn describe(self) -> String {
        match self {
            Range::Any => "a finite number".into(),
            Range::Positive => "greater than 0".into(),
            Range::NonNegative => "0 or more".into(),
            Range::Open(a, b) => format!("in ({a}, {b})"),
            Range::LeftOpen(a, b) => format!("in ({a}, {b}]"),
            Range::Closed(a, b) => format!("in [{a}, {b}]"),
        }
    }
}

/// What an attribute's text must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A finite decimal number.
    Number(Range),
    /// A whole number from `lo` to `hi` (an integral decimal such as `16.0` is accepted).
    Whole { lo: u64, hi: u64 },
    /// `0`/`false` or `1`/`true`.
    Flag,
    /// One of the words.
    Choice(&'static [&'static str]),
    /// Any text but the empty one (names, file paths).
    Text,
}

/// An attribute's value when it is absent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AttrDefault {
    Required,
    /// Absent means "not given" (the element's builder decides what that means).
    Optional,
    Number(f32),
    Whole(u64),
    Flag(bool),
    Word(&'static str),
}

#[derive(Clone, Copy, Debug)]
pub struct AttrSpec {
    pub name: &'static str,
    pub kind: Kind,
    pub default: AttrDefault,
    pub doc: &'static str,
}

/// How many of a child an element may hold.
#[derive(Clone, Copy, Debug)]
pub struct ChildSpec {
    pub element: &'static ElementSpec,
    pub min: u32,
    /// `None`: any number.
    pub max: Option<u32>,
}

/// An element that may not appear here, and why (a message better than "unknown").
#[derive(Debug)]
pub struct Forbidden {
    pub name: &'static str,
    pub reason: &'static str,
}

#[derive(Debug)]
pub struct ElementSpec {
    pub name: &'static str,
    pub attrs: &'static [AttrSpec],
    pub children: &'static [ChildSpec],
    pub forbidden: &'static [Forbidden],
    /// What an absent element means, for the reference.
    pub absent: &'static str,
    pub doc: &'static str,
}

impl ElementSpec {
    pub fn attr(&self, name: &str) -> Option<&'static AttrSpec> {
        self.attrs.iter().find(|a| a.name == name)
    }

    pub fn child(&self, name: &str) -> Option<&'static ChildSpec> {
        self.children.iter().find(|c| c.element.name == name)
    }

    fn declared(&self, name: &str) -> &'static AttrSpec {
        self.attr(name)
            .unwrap_or_else(|| panic!("<{}> declares no attribute `{name}`", self.name))
    }

    /// The declared default of a number attribute.
    pub fn default_number(&self, name: &str) -> f32 {
        match self.declared(name).default {
            AttrDefault::Number(v) => v,
            d => panic!("`{name}` of <{}> has no number default ({d:?})", self.name),
        }
    }

    /// The declared default of a whole-number attribute.
    pub fn default_whole(&self, name: &str) -> u64 {
        match self.declared(name).default {
            AttrDefault::Whole(v) => v,
            d => panic!("`{name}` of <{}> has no whole default ({d:?})", self.name),
        }
    }

    /// The declared default of a flag.
    pub fn default_flag(&self, name: &str) -> bool {
        match self.declared(name).default {
            AttrDefault::Flag(v) => v,
            d => panic!("`{name}` of <{}> has no flag default ({d:?})", self.name),
        }
    }

    /// The declared default of a choice.
    pub fn default_word(&self, name: &str) -> &'static str {
        match self.declared(name).default {
            AttrDefault::Word(v) => v,
            d => panic!("`{name}` of <{}> has no word default ({d:?})", self.name),
        }
    }
}

/// Every element reachable from the root, each once, depth first in declaration order.
pub fn all_elements() -> Vec<&'static ElementSpec> {
    fn walk(e: &'static ElementSpec, out: &mut Vec<&'static ElementSpec>) {
        if out.iter().any(|o| std::ptr::eq(*o, e)) {
            return;
        }
        out.push(e);
        for c in e.children {
            walk(c.element, out);
        }
    }
    let mut out = Vec::new();
    walk(&TURBORAY, &mut out);
    out
}

fn kind_text(k: Kind) -> String {
    match k {
        Kind::Number(r) => match r {
            Range::Any => "number".into(),
            r => format!("number, {}", r.describe()),
        },
        Kind::Whole { lo, hi } if hi == u64::MAX => format!("whole number ≥ {lo}"),
        Kind::Whole { lo, hi } => format!("whole number {lo}–{hi}"),
        Kind::Flag => "0 or 1".into(),
        Kind::Choice(words) => words.join(" \\| "),
        Kind::Text => "text".into(),
    }
}

fn default_text(d: AttrDefault) -> String {
    match d {
        AttrDefault::Required => "required".into(),
        AttrDefault::Optional => "—".into(),
        AttrDefault::Number(v) => format!("{v}"),
        AttrDefault::Whole(v) => format!("{v}"),
        AttrDefault::Flag(v) => format!("{}", v as u8),
        AttrDefault::Word(w) => w.into(),
    }
}

/// The reference of every element, as markdown (what `turboray schema` prints).
pub fn reference() -> String {
    let mut out = String::new();
    for e in all_elements() {
        let _ = writeln!(out, "### `<{}>`: {}\n", e.name, e.doc);
        if !e.absent.is_empty() {
            let _ = writeln!(out, "Absent: {}.\n", e.absent);
        }
        if !e.children.is_empty() {
            let kids: Vec<String> = e
                .children
                .iter()
                .map(|c| {
                    let n = match (c.min, c.max) {
                        (1, Some(1)) => "one".to_string(),
                        (0, Some(1)) => "at most one".to_string(),
                        (a, Some(b)) if a == b => format!("exactly {a}"),
                        (0, None) => "any number".to_string(),
                        (a, None) => format!("{a} or more"),
                        (a, Some(b)) => format!("{a} to {b}"),
                    };
                    format!("`<{}>` ({n})", c.element.name)
                })
                .collect();
            let _ = writeln!(out, "Children: {}.\n", kids.join(", "));
        }
        if !e.attrs.is_empty() {
            out.push_str("| attribute | value | default | meaning |\n|---|---|---|---|\n");
            for a in e.attrs {
                let _ = writeln!(
                    out,
                    "| `{}` | {} | {} | {} |",
                    a.name,
                    kind_text(a.kind),
                    default_text(a.default),
                    a.doc
                );
            }
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_lies_in_its_range() {
        for e in all_elements() {
            for a in e.attrs {
                let ok = match (a.kind, a.default) {
                    (Kind::Number(r), AttrDefault::Number(v)) => r.contains(v),
                    (Kind::Whole { lo, hi }, AttrDefault::Whole(v)) => (lo..=hi).contains(&v),
                    (Kind::Flag, AttrDefault::Flag(_)) => true,
                    (Kind::Choice(w), AttrDefault::Word(d)) => w.contains(&d),
                    (_, AttrDefault::Required | AttrDefault::Optional) => true,
                    _ => false,
                };
                assert!(
                    ok,
                    "`{}` of <{}>: {:?} / {:?}",
                    a.name, e.name, a.kind, a.default
                );
            }
        }
    }

    #[test]
    fn names_are_unique_within_each_element() {
        for e in all_elements() {
            let mut a: Vec<_> = e.attrs.iter().map(|a| a.name).collect();
            a.sort();
            a.dedup();
            assert_eq!(a.len(), e.attrs.len(), "<{}>", e.name);
            let mut c: Vec<_> = e.children.iter().map(|c| c.element.name).collect();
            c.sort();
            c.dedup();
            assert_eq!(c.len(), e.children.len(), "<{}>", e.name);
        }
    }
}
