//! A small element tree read with quick-xml, every node and attribute carrying its byte
//! offset so that messages can name line and column.

use super::error::SourceText;
use quick_xml::events::Event;
use quick_xml::Reader;

/// Deeper documents are refused: no RAY file nests more than a few levels.
pub const MAX_DEPTH: usize = 32;

#[derive(Debug)]
pub struct Attr<'a> {
    pub name: &'a str,
    pub value: String,
    /// Byte offset of the attribute's name.
    pub pos: usize,
}

#[derive(Debug)]
pub struct Element<'a> {
    pub name: &'a str,
    /// Byte offset of the `<` that opens the element.
    pub pos: usize,
    /// Byte offset just past the element (its `/>` or its end tag).
    pub end: usize,
    pub attrs: Vec<Attr<'a>>,
    pub children: Vec<Element<'a>>,
}

/// Offset of a sub-slice inside the whole text (both borrow the same buffer).
fn offset_in(text: &str, part: &[u8]) -> Option<usize> {
    let base = text.as_ptr() as usize;
    let p = part.as_ptr() as usize;
    (p >= base && p + part.len() <= base + text.len()).then(|| p - base)
}

fn as_str<'t>(text: &'t str, part: &str) -> &'t str {
    // Names borrowed from the input keep its lifetime; anything else is looked up in it.
    offset_in(text, part.as_bytes())
        .and_then(|start| text.get(start..start + part.len()))
        .unwrap_or("?")
}

/// The attributes of a start tag, each with the byte offset of its name.
fn attributes<'t>(
    text: &'t str,
    e: &quick_xml::events::BytesStart,
    start: usize,
) -> Result<Vec<Attr<'t>>, (usize, String)> {
    let mut attrs = Vec::new();
    for a in e.attributes().with_checks(true) {
        let a = a.map_err(|err| (start, format!("malformed XML: {err}")))?;
        let key = a.key.into_inner();
        let pos = offset_in(text, key.as_bytes()).unwrap_or(start);
        let value = a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map_err(|err| (pos, format!("malformed XML: {err}")))?
            .into_owned();
        attrs.push(Attr {
            name: as_str(text, key),
            value,
            pos,
        });
    }
    Ok(attrs)
}

/// Where the markup read from `before` on starts: past trimmed whitespace, and on a
/// character boundary (quick-xml skips a byte-order mark byte by byte; found by fuzzing).
fn markup_start(text: &str, before: usize) -> usize {
    let mut before = before.min(text.len());
    while !text.is_char_boundary(before) {
        before += 1;
    }
    text[before..]
        .find(|c: char| !c.is_whitespace())
        .map_or(before, |k| before + k)
}

/// Parses the document into its root element. Errors carry a byte offset.
pub fn parse_tree(src: &SourceText) -> Result<Element<'_>, (usize, String)> {
    let text = src.text.as_str();
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    reader.config_mut().check_end_names = true;
    reader.config_mut().check_comments = true;
    let mut stack: Vec<Element<'_>> = Vec::new();
    let mut root: Option<Element<'_>> = None;
    loop {
        let before = reader.buffer_position() as usize;
        let ev = reader.read_event().map_err(|e| {
            let pos = reader.error_position() as usize;
            (pos, format!("malformed XML: {e}"))
        })?;
        let start = markup_start(text, before);
        match ev {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let is_empty = matches!(ev, Event::Empty(_));
                if root.is_some() {
                    return Err((
                        start,
                        "malformed XML: content after the root element".into(),
                    ));
                }
                let el = Element {
                    name: as_str(text, e.name().into_inner()),
                    pos: start,
                    end: reader.buffer_position() as usize,
                    attrs: attributes(text, e, start)?,
                    children: Vec::new(),
                };
                if is_empty {
                    match stack.last_mut() {
                        Some(parent) => parent.children.push(el),
                        None => root = Some(el),
                    }
                } else {
                    if stack.len() >= MAX_DEPTH {
                        return Err((
                            start,
                            format!("document nests deeper than {MAX_DEPTH} levels"),
                        ));
                    }
                    stack.push(el);
                }
            }
            Event::End(_) => {
                let mut el = stack
                    .pop()
                    .ok_or((start, "malformed XML: unmatched end tag".to_string()))?;
                el.end = reader.buffer_position() as usize;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            }
            Event::Text(ref t) => {
                let raw: &[u8] = AsRef::<str>::as_ref(t).as_bytes();
                if raw.iter().any(|b| !b.is_ascii_whitespace()) {
                    let where_ = stack
                        .last()
                        .map_or("the document".to_string(), |p| format!("<{}>", p.name));
                    let shown: String = String::from_utf8_lossy(raw).chars().take(20).collect();
                    return Err((
                        start,
                        format!("unexpected text `{}` in {where_}", shown.trim()),
                    ));
                }
            }
            Event::GeneralRef(_) | Event::CData(_) => {
                let where_ = stack
                    .last()
                    .map_or("the document".to_string(), |p| format!("<{}>", p.name));
                return Err((start, format!("unexpected text in {where_}")));
            }
            Event::DocType(_) => {
                return Err((
                    start,
                    "DOCTYPE declarations (and their entities) are not allowed".into(),
                ));
            }
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) => {}
            Event::Eof => break,
        }
    }
    if let Some(open) = stack.last() {
        return Err((
            open.pos,
            format!("malformed XML: <{}> is never closed", open.name),
        ));
    }
    root.ok_or((0, "malformed XML: the document is empty".to_string()))
}
