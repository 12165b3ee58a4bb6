//! Load errors that name file, line and column.

use std::fmt;
use std::path::{Path, PathBuf};

/// The text of a RAY file and its name, for turning byte offsets into line:column.
pub struct SourceText {
    pub path: PathBuf,
    pub text: String,
}

impl SourceText {
    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let mut off = offset;
        while !self.text.is_char_boundary(off) {
            off -= 1;
        }
        let before = &self.text[..off];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = before[line_start..].chars().count() + 1;
        (line, col)
    }

    pub fn error_at(&self, offset: usize, message: impl Into<String>) -> LoadError {
        let (line, col) = self.line_col(offset);
        LoadError::At {
            file: self.path.clone(),
            line,
            col,
            message: message.into(),
        }
    }
}

/// Why a scene could not be loaded. Display gives `FILE:LINE:COL: message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LoadError {
    At {
        file: PathBuf,
        line: usize,
        col: usize,
        message: String,
    },
    /// The file itself could not be read (no position to name).
    File { file: PathBuf, message: String },
}

impl LoadError {
    pub fn message(&self) -> &str {
        match self {
            LoadError::At { message, .. } | LoadError::File { message, .. } => message,
        }
    }

    /// Line and column, when the error has them.
    pub fn line_col(&self) -> Option<(usize, usize)> {
        match self {
            LoadError::At { line, col, .. } => Some((*line, *col)),
            LoadError::File { .. } => None,
        }
    }

    pub fn file(&self) -> &Path {
        match self {
            LoadError::At { file, .. } | LoadError::File { file, .. } => file,
        }
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoadError::At {
                file,
                line,
                col,
                message,
            } => write!(f, "{}:{}:{}: {}", file.display(), line, col, message),
            LoadError::File { file, message } => write!(f, "{}: {}", file.display(), message),
        }
    }
}

impl std::error::Error for LoadError {}
