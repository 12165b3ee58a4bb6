//! Why a command failed, with the exit code that says so: 2 for bad input (a file that
//! does not parse or cannot be read, a bad argument), 1 for anything else (a render, a
//! terminal, a write that failed).

use std::fmt;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    pub fn bad_input(message: impl Into<String>) -> Failure {
        Failure {
            code: 2,
            message: message.into(),
        }
    }

    pub fn failed(message: impl Into<String>) -> Failure {
        Failure {
            code: 1,
            message: message.into(),
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<turboray::format::LoadError> for Failure {
    fn from(e: turboray::format::LoadError) -> Failure {
        Failure::bad_input(e.to_string())
    }
}
