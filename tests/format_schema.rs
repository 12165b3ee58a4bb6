//! The RAY schema's rules, each checked on every element of a document that uses them all:
//! values outside their kind, unknown attributes and children, required ones, defaults,
//! each refused at its line and column; and the generated reference.

#[macro_use]
mod format_support;
use format_support::*;
use std::path::Path;
use turboray::format::schema::{self, AttrDefault, ElementSpec, Kind, Range};
use turboray::format::xml::{parse_tree, Element};
use turboray::format::{parse_str, ErrorKind};
use turboray::scene::*;

/// One element of `FULL`: where it starts and ends, its spec (found through its
/// parent's), its attributes (name, position) and children (name, start, end).
struct Occurrence {
    pos: usize,
    end: usize,
    spec: &'static ElementSpec,
    attrs: Vec<(String, usize)>,
    kids: Vec<(String, usize, usize)>,
}

/// Every element of `FULL`, in document order.
fn occurrences() -> Vec<Occurrence> {
    fn walk(e: &Element, spec: &'static ElementSpec, out: &mut Vec<Occurrence>) {
        out.push(Occurrence {
            pos: e.pos,
            end: e.end,
            spec,
            attrs: e
                .attrs
                .iter()
                .map(|a| (a.name.to_string(), a.pos))
                .collect(),
            kids: e
                .children
                .iter()
                .map(|c| (c.name.to_string(), c.pos, c.end))
                .collect(),
        });
        for c in &e.children {
            let cs = spec
                .child(c.name)
                .unwrap_or_else(|| panic!("<{}> in <{}>", c.name, e.name));
            walk(c, cs.element, out);
        }
    }
    let src = turboray::format::error::SourceText::new(Path::new("t.ray"), FULL.to_string());
    let root = parse_tree(&src).unwrap();
    let mut out = Vec::new();
    walk(&root, &schema::TURBORAY, &mut out);
    out
}

fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

/// Byte range of the value of the attribute whose name starts at `pos`.
fn value_range(pos: usize) -> (usize, usize) {
    let q = pos + FULL[pos..].find('"').unwrap() + 1;
    (q, q + FULL[q..].find('"').unwrap())
}

fn with_value(pos: usize, value: &str) -> String {
    let (a, b) = value_range(pos);
    format!("{}{value}{}", &FULL[..a], &FULL[b..])
}

fn without_attr(pos: usize) -> String {
    let (_, b) = value_range(pos);
    // Also the whitespace before the name.
    let a = FULL[..pos].trim_end().len();
    format!("{}{}", &FULL[..a], &FULL[b + 1..])
}

/// Values outside an attribute's kind, each with the error kind it must give.
fn bad_values(kind: Kind) -> Vec<(String, &'static str)> {
    let mut v = vec![];
    match kind {
        Kind::Number(r) => {
            v.push(("nan".to_string(), "number"));
            v.push(("1e999".to_string(), "number"));
            let outside = match r {
                Range::Any => vec![],
                Range::Positive => vec![0.0, -1.0],
                Range::NonNegative => vec![-0.5],
                Range::Open(a, b) => vec![a, b],
                Range::LeftOpen(a, b) => vec![a, b + 0.5],
                Range::Closed(a, b) => vec![a - 0.1, b + 0.1],
            };
            v.extend(outside.into_iter().map(|x| (x.to_string(), "range")));
        }
        Kind::Whole { lo, hi } => {
            v.push(("2.5".to_string(), "whole"));
            v.push(("-1".to_string(), "whole"));
            if lo > 0 {
                v.push(((lo - 1).to_string(), "range"));
            }
            if hi < u64::MAX {
                v.push(((hi + 1).to_string(), "range"));
            }
        }
        Kind::Flag => v.push(("2".to_string(), "range")),
        Kind::Choice(_) => v.push(("halton".to_string(), "choice")),
        Kind::Text => v.push((String::new(), "empty")),
    }
    v
}

#[test]
fn the_full_example_uses_every_element_of_the_schema() {
    let seen: Vec<&ElementSpec> = occurrences().iter().map(|o| o.spec).collect();
    for e in schema::all_elements() {
        assert!(
            seen.iter().any(|s| std::ptr::eq(*s, e)),
            "<{}> is not in FULL",
            e.name
        );
    }
}

#[test]
fn every_attribute_value_outside_its_kind_is_refused_where_it_is_written() {
    let mut checked = 0;
    for Occurrence { spec, attrs, .. } in occurrences() {
        for (name, pos) in attrs {
            let a = spec.attr(&name).unwrap();
            for (value, want) in bad_values(a.kind) {
                let text = with_value(pos, &value);
                let Err(e) = parse_str(Path::new("t.ray"), &text) else {
                    panic!("`{name}`=\"{value}\" of <{}> accepted", spec.name);
                };
                let (line, col) = line_col(&text, pos);
                assert_eq!(e.line_col(), Some((line, col)), "{e}");
                let kind_ok = match (want, e.kind()) {
                    ("number", ErrorKind::NotANumber { attr, .. })
                    | ("whole", ErrorKind::NotWhole { attr, .. })
                    | ("range", ErrorKind::OutOfRange { attr, .. })
                    | ("choice", ErrorKind::UnknownChoice { attr, .. })
                    | ("empty", ErrorKind::Empty { attr, .. }) => *attr == name,
                    _ => false,
                };
                assert!(kind_ok, "`{name}`=\"{value}\" of <{}>: {e:?}", spec.name);
                checked += 1;
            }
        }
    }
    assert!(checked > 150, "{checked}");
}

#[test]
fn every_unknown_attribute_and_child_is_refused_with_the_nearest_name() {
    for Occurrence {
        pos,
        end,
        spec,
        kids,
        ..
    } in occurrences()
    {
        let name_end = pos + 1 + spec.name.len();
        // An attribute close to the first declared one, or any name when none is declared.
        let (bad, near) = match spec.attrs.first() {
            Some(a) => (format!("{}q", a.name), Some(a.name.to_string())),
            None => ("qq".to_string(), None),
        };
        let text = format!("{} {bad}=\"1\"{}", &FULL[..name_end], &FULL[name_end..]);
        let e = parse_str(Path::new("t.ray"), &text).unwrap_err();
        assert_eq!(e.line_col(), Some(line_col(&text, name_end + 1)), "{e}");
        assert!(
            matches!(e.kind(), ErrorKind::UnknownAttribute { name, nearest, .. } if *name == bad && *nearest == near),
            "{e:?}"
        );
        // An unknown child, as the first child (an empty element gets a body).
        let (text, at) = match kids.first() {
            Some((_, cpos, _)) => (format!("{}<Qqq/>{}", &FULL[..*cpos], &FULL[*cpos..]), *cpos),
            None if FULL[..end].ends_with("/>") => {
                let open = end - 2;
                (
                    format!("{}><Qqq/></{}>{}", &FULL[..open], spec.name, &FULL[end..]),
                    open + 1,
                )
            }
            None => {
                let close = pos + FULL[pos..end].rfind("</").unwrap();
                (format!("{}<Qqq/>{}", &FULL[..close], &FULL[close..]), close)
            }
        };
        let e = parse_str(Path::new("t.ray"), &text).unwrap_err();
        assert_eq!(
            e.line_col(),
            Some(line_col(&text, at)),
            "<{}>: {e}",
            spec.name
        );
        assert!(
            matches!(e.kind(), ErrorKind::UnknownElement { name, parent, nearest }
                if name == "Qqq" && parent == spec.name && nearest.is_some() != spec.children.is_empty()),
            "{e:?}"
        );
    }
}

#[test]
fn every_required_attribute_and_counted_child_is_enforced() {
    for Occurrence {
        pos,
        spec,
        attrs,
        kids,
        ..
    } in occurrences()
    {
        for (name, apos) in &attrs {
            if spec.attr(name).unwrap().default != AttrDefault::Required {
                continue;
            }
            let text = without_attr(*apos);
            let e = parse_str(Path::new("t.ray"), &text).unwrap_err();
            assert_eq!(e.line_col(), Some(line_col(&text, pos)), "{e}");
            assert!(
                matches!(e.kind(), ErrorKind::MissingAttribute { element, attr } if element == spec.name && attr == name),
                "{e:?}"
            );
        }
        for cs in spec.children {
            let mine: Vec<_> = kids.iter().filter(|k| k.0 == cs.element.name).collect();
            // One too many of a child allowed once: refused at the second.
            if cs.max == Some(1) {
                if let Some((_, a, b)) = mine.first() {
                    let text = format!("{}{}{}", &FULL[..*b], &FULL[*a..*b], &FULL[*b..]);
                    let e = parse_str(Path::new("t.ray"), &text).unwrap_err();
                    assert_eq!(e.line_col(), Some(line_col(&text, *b)), "{e}");
                    assert!(matches!(e.kind(), ErrorKind::TooMany { .. }), "{e:?}");
                }
            }
            // One fewer than the least of a required child: refused at the parent.
            if cs.min > 0 {
                let keep = cs.min as usize - 1;
                let mut text = FULL.to_string();
                for (_, a, b) in mine[keep..].iter().rev() {
                    text.replace_range(*a..*b, "");
                }
                let e = parse_str(Path::new("t.ray"), &text).unwrap_err();
                assert_eq!(e.line_col(), Some(line_col(&text, pos)), "{e}");
                let counted =
                    matches!(e.kind(), ErrorKind::WrongCount { found, .. } if *found == keep);
                let missing = matches!(e.kind(), ErrorKind::MissingChild { child, .. } if child == cs.element.name);
                assert!(counted || missing, "{e:?}");
            }
        }
    }
}

/// The description with every recorded position cleared (edits move later columns).
fn without_locs(mut d: SceneDesc) -> SceneDesc {
    let z = Loc::default();
    for m in &mut d.materials {
        m.loc = z;
        if let Some(TextureDesc::Image { file, .. }) = &mut m.texture {
            file.loc = z;
        }
    }
    for s in &mut d.shapes {
        s.loc = z;
        if let ShapeKind::Model { file, .. } = &mut s.kind {
            file.loc = z;
        }
    }
    for l in &mut d.lights {
        l.loc = z;
    }
    let r = &mut d.render;
    r.loc = z;
    r.camera.loc = z;
    if let Some(x) = &mut r.depth_of_field {
        x.loc = z;
    }
    if let Some(x) = &mut r.motion_blur {
        x.loc = z;
    }
    if let Some(x) = &mut r.soft_shadows {
        x.loc = z;
    }
    d
}

#[test]
fn every_absent_attribute_takes_the_schemas_default() {
    let mut checked = 0;
    for Occurrence { spec, attrs, .. } in occurrences() {
        for (name, pos) in attrs {
            let written = match spec.attr(&name).unwrap().default {
                AttrDefault::Number(v) => v.to_string(),
                AttrDefault::Whole(v) => v.to_string(),
                AttrDefault::Flag(v) => (v as u8).to_string(),
                AttrDefault::Word(w) => w.to_string(),
                AttrDefault::Required | AttrDefault::Optional => continue,
            };
            // (Where the default breaks a rule across attributes, both are refused alike.)
            let parse = |t: &str| {
                parse_str(Path::new("t.ray"), t)
                    .map(without_locs)
                    .map_err(|e| e.kind().clone())
            };
            let absent = parse(&without_attr(pos));
            let explicit = parse(&with_value(pos, &written));
            assert_eq!(absent, explicit, "`{name}` of <{}>", spec.name);
            checked += 1;
        }
    }
    assert!(checked > 30, "{checked}");
}

#[test]
fn the_generated_reference_lists_every_attribute_and_default() {
    let r = schema::reference();
    for e in schema::all_elements() {
        assert!(r.contains(&format!("### `<{}>`", e.name)));
        for a in e.attrs {
            assert!(r.contains(&format!("| `{}` |", a.name)));
        }
    }
    assert!(r.contains("| `depth` | whole number 0–64 | 5 |"), "{r}");
    assert!(r.contains("| `sampler` | random \\| stratified \\| sobol | stratified |"));
}
