//! Load errors: a kind (what is wrong, as data tests can match) and where (file, and line
//! and column when the error has a position). Display gives `FILE:LINE:COL: message`.

use std::fmt;
use std::path::{Path, PathBuf};

/// Bytes per block of the index that makes `line_col` cheap on long lines.
const BLOCK: usize = 4096;

/// The text of a RAY file and its name, for turning byte offsets into line:column. Lines
/// and characters are indexed once, so a position costs a binary search and at most one
/// block of character counting (a one-line file of a million elements stays linear).
pub struct SourceText {
    pub path: PathBuf,
    pub text: String,
    /// Byte offset of each line's start.
    line_starts: Vec<usize>,
    /// Characters before each block boundary (the boundary moved back to a character
    /// boundary: `block_starts`).
    block_chars: Vec<usize>,
    block_starts: Vec<usize>,
}

impl SourceText {
    pub fn new(path: &Path, text: String) -> SourceText {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        let (mut block_chars, mut block_starts) = (vec![0], vec![0]);
        let mut pos = 0;
        let mut chars = 0;
        while pos + BLOCK < text.len() {
            let mut next = pos + BLOCK;
            while !text.is_char_boundary(next) {
                next -= 1;
            }
            chars += text[pos..next].chars().count();
            block_chars.push(chars);
            block_starts.push(next);
            pos = next;
        }
        SourceText {
            path: path.to_path_buf(),
            text,
            line_starts,
            block_chars,
            block_starts,
        }
    }

    /// Characters before byte `off` (a character boundary).
    fn chars_before(&self, off: usize) -> usize {
        let k = self.block_starts.partition_point(|&s| s <= off) - 1;
        self.block_chars[k] + self.text[self.block_starts[k]..off].chars().count()
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let mut off = offset.min(self.text.len());
        while !self.text.is_char_boundary(off) {
            off -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= off);
        let start = self.line_starts[line - 1];
        let col = self.chars_before(off) - self.chars_before(start) + 1;
        (line, col)
    }

    pub fn error_at(&self, offset: usize, kind: ErrorKind) -> LoadError {
        let (line, col) = self.line_col(offset);
        LoadError {
            file: self.path.clone(),
            at: Some((line, col)),
            kind: Box::new(kind),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters_across_blocks_and_lines() {
        // Multi-byte characters straddling block boundaries, long lines and short ones.
        let mut text = String::new();
        for k in 0..3000 {
            text.push(if k % 7 == 0 { 'é' } else { 'a' });
            if k % 1000 == 999 {
                text.push('\n');
            }
        }
        text.push_str(&"ü".repeat(5000));
        let src = SourceText::new(Path::new("t"), text.clone());
        let slow = |off: usize| {
            let before = &text[..off];
            let line = before.matches('\n').count() + 1;
            let start = before.rfind('\n').map_or(0, |i| i + 1);
            (line, before[start..].chars().count() + 1)
        };
        for off in (0..=text.len())
            .filter(|&o| text.is_char_boundary(o))
            .step_by(7)
        {
            assert_eq!(src.line_col(off), slow(off), "{off}");
        }
        assert_eq!(src.line_col(text.len() + 5), slow(text.len()));
    }
}

/// " (did you mean `x`?)" or the given fallback.
fn hint(nearest: &Option<String>, quote: (&str, &str), none: &str) -> String {
    match nearest {
        Some(n) => format!(" (did you mean {}{n}{}?)", quote.0, quote.1),
        None if none.is_empty() => String::new(),
        None => format!(" ({none})"),
    }
}

/// What is wrong with a scene file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    #[error("cannot read: {0}")]
    Unreadable(String),
    #[error("is a directory, not a RAY file")]
    IsDirectory,
    #[error("file is {size} bytes; the limit is {limit} bytes")]
    TooLarge { size: u64, limit: u64 },
    #[error("invalid UTF-8 in the file")]
    InvalidUtf8,
    #[error("{0}")]
    Xml(String),
    #[error("the root element must be <TurboRAY>, not <{found}>{}", if *.close { " (did you mean <TurboRAY>?)" } else { "" })]
    WrongRoot { found: String, close: bool },
    #[error("unknown element <{name}> in <{parent}>{}", hint(.nearest, ("<", ">"), &format!("<{parent}> has no child elements")))]
    UnknownElement {
        name: String,
        parent: String,
        nearest: Option<String>,
    },
    #[error("<{name}> is not allowed in <{parent}> ({reason})")]
    ForbiddenElement {
        name: String,
        parent: String,
        reason: String,
    },
    #[error("unknown attribute `{name}` on <{element}>{}", hint(.nearest, ("`", "`"), &format!("<{element}> takes no attributes")))]
    UnknownAttribute {
        name: String,
        element: String,
        nearest: Option<String>,
    },
    #[error("<{element}> is missing the required attribute `{attr}`")]
    MissingAttribute { element: String, attr: String },
    #[error("<{element}> is missing its <{child}>{}", if element == "TurboRAY" { " section" } else { "" })]
    MissingChild { element: String, child: String },
    #[error("<{element}> may hold only one <{child}>")]
    TooMany { element: String, child: String },
    #[error("<{element}> needs {expected} <{child}> elements, found {found}")]
    WrongCount {
        element: String,
        child: String,
        expected: String,
        found: usize,
    },
    #[error("`{attr}` of <{element}> must be a finite number, not `{value}`")]
    NotANumber {
        element: String,
        attr: String,
        value: String,
    },
    #[error("`{attr}` of <{element}> must be a whole number, not `{value}`")]
    NotWhole {
        element: String,
        attr: String,
        value: String,
    },
    #[error("`{attr}` of <{element}> must be {expected}, not {value}")]
    OutOfRange {
        element: String,
        attr: String,
        value: String,
        expected: String,
    },
    #[error("`{attr}` of <{element}> must be one of {}, not `{value}`{}", .choices.join(", "), hint(.nearest, ("`", "`"), ""))]
    UnknownChoice {
        element: String,
        attr: String,
        value: String,
        choices: Vec<String>,
        nearest: Option<String>,
    },
    #[error("`{attr}` of <{element}> may not be empty")]
    Empty { element: String, attr: String },
    #[error("undefined material `{name}`{}", hint(.nearest, ("`", "`"), "no materials are defined"))]
    UndefinedMaterial {
        name: String,
        nearest: Option<String>,
    },
    #[error("duplicate material `{name}` (first defined at line {}, column {})", .first.0, .first.1)]
    DuplicateMaterial { name: String, first: (usize, usize) },
    #[error("{0}")]
    Conflict(String),
    #[error("{0}")]
    Invalid(String),
    #[error("motion keys out of time order: time {time} does not come after {previous}")]
    KeysOutOfOrder { time: f32, previous: f32 },
    #[error("<RectangleLight> is not a parallelogram: {0}")]
    NotParallelogram(String),
    #[error("model `{file}`: {reason}")]
    Model { file: String, reason: String },
    #[error("texture `{file}`: {reason}")]
    Texture { file: String, reason: String },
}

/// Why a scene could not be loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadError {
    pub file: PathBuf,
    /// 1-based line and column, when the error has a position.
    pub at: Option<(usize, usize)>,
    /// Boxed: kinds carry names and values, and errors travel through every parse result.
    pub kind: Box<ErrorKind>,
}

impl LoadError {
    /// An error of the file as a whole (no position to name).
    pub fn of_file(file: &Path, kind: ErrorKind) -> LoadError {
        LoadError {
            file: file.to_path_buf(),
            at: None,
            kind: Box::new(kind),
        }
    }

    pub fn kind(&self) -> &ErrorKind {
        &self.kind
    }

    /// The message without file and position.
    pub fn message(&self) -> String {
        self.kind.to_string()
    }

    /// Line and column, when the error has them.
    pub fn line_col(&self) -> Option<(usize, usize)> {
        self.at
    }

    pub fn file(&self) -> &Path {
        &self.file
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.at {
            Some((line, col)) => write!(f, "{}:{line}:{col}: {}", self.file.display(), self.kind),
            None => write!(f, "{}: {}", self.file.display(), self.kind),
        }
    }
}

impl std::error::Error for LoadError {}
