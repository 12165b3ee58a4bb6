//! Elements checked against the schema: `validate` refuses anything the table does not
//! allow (names, counts, values and ranges); a [`Node`] then reads values with the
//! table's defaults, so builders never repeat a default or a range.

use super::error::{ErrorKind, LoadError, SourceText};
use super::schema::{AttrDefault, AttrSpec, ElementSpec, Kind};
use super::xml::{Attr, Element};
use crate::scene::Loc;

pub type R<T> = Result<T, LoadError>;

/// The valid name nearest to `name` (case-insensitive edit distance), if there is any.
pub fn nearest<'a>(name: &str, valid: impl IntoIterator<Item = &'a str>) -> Option<String> {
    valid
        .into_iter()
        .min_by_key(|v| strsim::levenshtein(&name.to_lowercase(), &v.to_lowercase()))
        .map(str::to_string)
}

/// A value as the attribute's kind reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Value<'v> {
    Number(f32),
    Whole(u64),
    Flag(bool),
    Word(&'v str),
}

/// Parses and range-checks an attribute's text.
fn parse_value<'v>(spec: &AttrSpec, element: &str, text: &'v str) -> Result<Value<'v>, ErrorKind> {
    let v = text.trim();
    let names = || (element.to_string(), spec.name.to_string());
    match spec.kind {
        Kind::Number(range) => {
            let x = match v.parse::<f32>() {
                Ok(x) if x.is_finite() => x,
                _ => {
                    let (element, attr) = names();
                    return Err(ErrorKind::NotANumber {
                        element,
                        attr,
                        value: text.to_string(),
                    });
                }
            };
            if !range.contains(x) {
                let (element, attr) = names();
                return Err(ErrorKind::OutOfRange {
                    element,
                    attr,
                    value: x.to_string(),
                    expected: range.describe(),
                });
            }
            Ok(Value::Number(x))
        }
        Kind::Whole { lo, hi } => {
            let parsed = v.parse::<u64>().ok().or_else(|| {
                // Integral decimals such as "16.0" are whole numbers too.
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && x.fract() == 0.0 && *x >= 0.0 && *x < 1.8e19)
                    .map(|x| x as u64)
            });
            match parsed {
                Some(x) if (lo..=hi).contains(&x) => Ok(Value::Whole(x)),
                Some(x) => {
                    let (element, attr) = names();
                    Err(ErrorKind::OutOfRange {
                        element,
                        attr,
                        value: x.to_string(),
                        expected: format!("between {lo} and {hi}"),
                    })
                }
                None => {
                    let (element, attr) = names();
                    Err(ErrorKind::NotWhole {
                        element,
                        attr,
                        value: text.to_string(),
                    })
                }
            }
        }
        Kind::Flag => match v {
            "0" | "false" => Ok(Value::Flag(false)),
            "1" | "true" => Ok(Value::Flag(true)),
            _ => {
                let (element, attr) = names();
                Err(ErrorKind::OutOfRange {
                    element,
                    attr,
                    value: format!("`{text}`"),
                    expected: "0 or 1".into(),
                })
            }
        },
        Kind::Choice(words) => match words.iter().find(|w| **w == v) {
            Some(w) => Ok(Value::Word(w)),
            None => {
                let (element, attr) = names();
                Err(ErrorKind::UnknownChoice {
                    element,
                    attr,
                    value: text.to_string(),
                    choices: words.iter().map(|w| w.to_string()).collect(),
                    nearest: nearest(v, words.iter().copied()),
                })
            }
        },
        Kind::Text if text.is_empty() => {
            let (element, attr) = names();
            Err(ErrorKind::Empty { element, attr })
        }
        Kind::Text => Ok(Value::Word(text)),
    }
}

/// Checks `el` and everything under it against `spec`.
pub fn validate(src: &SourceText, el: &Element, spec: &'static ElementSpec) -> R<()> {
    let at = |pos: usize, kind: ErrorKind| src.error_at(pos, kind);
    for a in &el.attrs {
        let Some(aspec) = spec.attr(a.name) else {
            return Err(at(
                a.pos,
                ErrorKind::UnknownAttribute {
                    name: a.name.to_string(),
                    element: el.name.to_string(),
                    nearest: nearest(a.name, spec.attrs.iter().map(|s| s.name)),
                },
            ));
        };
        parse_value(aspec, el.name, &a.value).map_err(|k| at(a.pos, k))?;
    }
    for a in spec.attrs {
        if a.default == AttrDefault::Required && !el.attrs.iter().any(|x| x.name == a.name) {
            return Err(at(
                el.pos,
                ErrorKind::MissingAttribute {
                    element: el.name.to_string(),
                    attr: a.name.to_string(),
                },
            ));
        }
    }
    let mut counts = vec![0usize; spec.children.len()];
    for c in &el.children {
        if let Some(f) = spec.forbidden.iter().find(|f| f.name == c.name) {
            return Err(at(
                c.pos,
                ErrorKind::ForbiddenElement {
                    name: c.name.to_string(),
                    parent: el.name.to_string(),
                    reason: f.reason.to_string(),
                },
            ));
        }
        let Some(k) = spec.children.iter().position(|s| s.element.name == c.name) else {
            return Err(at(
                c.pos,
                ErrorKind::UnknownElement {
                    name: c.name.to_string(),
                    parent: el.name.to_string(),
                    nearest: nearest(c.name, spec.children.iter().map(|s| s.element.name)),
                },
            ));
        };
        counts[k] += 1;
        if spec.children[k].max == Some(1) && counts[k] > 1 {
            return Err(at(
                c.pos,
                ErrorKind::TooMany {
                    element: el.name.to_string(),
                    child: c.name.to_string(),
                },
            ));
        }
    }
    for (cs, &n) in spec.children.iter().zip(&counts) {
        let (min, max) = (cs.min as usize, cs.max.map(|m| m as usize));
        if n >= min && max.is_none_or(|m| n <= m) {
            continue;
        }
        let kind = if (min, max) == (1, Some(1)) {
            ErrorKind::MissingChild {
                element: el.name.to_string(),
                child: cs.element.name.to_string(),
            }
        } else {
            ErrorKind::WrongCount {
                element: el.name.to_string(),
                child: cs.element.name.to_string(),
                expected: match max {
                    Some(m) if m == min => format!("exactly {}", number_word(min)),
                    Some(m) => format!("{min} to {m}"),
                    None => format!("{} or more", number_word(min)),
                },
                found: n,
            }
        };
        return Err(at(el.pos, kind));
    }
    for c in &el.children {
        if let Some(cs) = spec.child(c.name) {
            validate(src, c, cs.element)?;
        }
    }
    Ok(())
}

fn number_word(n: usize) -> String {
    match n {
        2 => "two".into(),
        3 => "three".into(),
        4 => "four".into(),
        n => n.to_string(),
    }
}

/// A validated element with its spec: typed reads with the schema's defaults.
#[derive(Clone, Copy)]
pub struct Node<'t, 'a> {
    pub el: &'t Element<'a>,
    pub spec: &'static ElementSpec,
    pub src: &'t SourceText,
}

impl<'t, 'a> Node<'t, 'a> {
    pub fn name(&self) -> &'a str {
        self.el.name
    }

    pub fn pos(&self) -> usize {
        self.el.pos
    }

    pub fn loc(&self) -> Loc {
        let (line, col) = self.src.line_col(self.el.pos);
        Loc { line, col }
    }

    pub fn error(&self, pos: usize, kind: ErrorKind) -> LoadError {
        self.src.error_at(pos, kind)
    }

    fn raw(&self, name: &str) -> Option<&'t Attr<'a>> {
        self.el.attrs.iter().find(|a| a.name == name)
    }

    /// Where the attribute is written (the element itself when it is absent).
    pub fn attr_pos(&self, name: &str) -> usize {
        self.raw(name).map_or(self.el.pos, |a| a.pos)
    }

    pub fn has(&self, name: &str) -> bool {
        self.raw(name).is_some()
    }

    fn value(&self, name: &str) -> Option<Value<'t>> {
        let spec = self
            .spec
            .attr(name)
            .unwrap_or_else(|| panic!("<{}> declares no attribute `{name}`", self.spec.name));
        let a = self.raw(name)?;
        // Validation has parsed this text with the same function.
        Some(parse_value(spec, self.el.name, &a.value).unwrap_or_else(|e| panic!("{e}")))
    }

    /// A number attribute: its value, the schema's default, or None when it is optional.
    pub fn opt_number(&self, name: &str) -> Option<f32> {
        match self.value(name) {
            Some(Value::Number(x)) => Some(x),
            Some(v) => panic!("`{name}` is not a number: {v:?}"),
            None => match self.spec.attr(name).map(|a| a.default) {
                Some(AttrDefault::Number(d)) => Some(d),
                _ => None,
            },
        }
    }

    /// A number attribute that is required or has a default.
    pub fn number(&self, name: &str) -> f32 {
        self.opt_number(name)
            .unwrap_or_else(|| panic!("`{name}` of <{}> has no value", self.spec.name))
    }

    pub fn whole(&self, name: &str) -> u64 {
        match self.value(name) {
            Some(Value::Whole(x)) => x,
            Some(v) => panic!("`{name}` is not whole: {v:?}"),
            None => self.spec.default_whole(name),
        }
    }

    pub fn flag(&self, name: &str) -> bool {
        self.opt_flag(name)
            .unwrap_or_else(|| self.spec.default_flag(name))
    }

    /// A flag, or None when it is absent.
    pub fn opt_flag(&self, name: &str) -> Option<bool> {
        match self.value(name) {
            Some(Value::Flag(x)) => Some(x),
            Some(v) => panic!("`{name}` is not a flag: {v:?}"),
            None => None,
        }
    }

    /// A choice (its default when absent) or a required text.
    pub fn word(&self, name: &str) -> &'t str {
        match self.value(name) {
            Some(Value::Word(w)) => w,
            Some(v) => panic!("`{name}` is not a word: {v:?}"),
            None => self.spec.default_word(name),
        }
    }

    /// The children in document order.
    pub fn children(&self) -> impl Iterator<Item = Node<'t, 'a>> + '_ {
        let (spec, src) = (self.spec, self.src);
        self.el.children.iter().filter_map(move |c| {
            spec.child(c.name).map(|cs| Node {
                el: c,
                spec: cs.element,
                src,
            })
        })
    }

    /// The children of that name, in document order.
    pub fn children_named<'s>(&'s self, name: &'s str) -> impl Iterator<Item = Node<'t, 'a>> + 's {
        self.children().filter(move |c| c.name() == name)
    }

    /// The (first) child of that name.
    pub fn child(&self, name: &str) -> Option<Node<'t, 'a>> {
        self.children().find(|c| c.name() == name)
    }
}
