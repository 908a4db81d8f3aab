//! Errors of the engine: [`ModelError`] for bad input (exit status 2 in the CLI),
//! [`AnalysisError`] for an analysis that could not be carried out (exit status 1).

use std::fmt;

/// A place in an input file: 1-based line and column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file as the user named it.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// Bad input: a model file that cannot be read, parsed or validated.
///
/// Every variant that comes from a file carries its [`Location`], the dotted key
/// (`links.c2.stiffness`) and what was expected.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read: {message}")]
    Read {
        /// The file.
        file: String,
        /// The operating system's reason.
        message: String,
    },
    /// The text is not valid TOML.
    #[error("{at}: malformed TOML: {message}")]
    Syntax {
        /// Where.
        at: Location,
        /// The parser's reason.
        message: String,
    },
    /// A key that the schema does not know.
    #[error("{at}: unknown key `{key}`; expected one of: {expected}")]
    UnknownKey {
        /// Where.
        at: Location,
        /// The dotted key.
        key: String,
        /// The keys allowed there.
        expected: String,
    },
    /// A key the schema needs is absent.
    #[error("{at}: missing key `{key}`: expected {expected}")]
    Missing {
        /// Where the enclosing table is.
        at: Location,
        /// The dotted key.
        key: String,
        /// What was expected.
        expected: String,
    },
    /// A value of the wrong type or outside its domain.
    #[error("{at}: `{key}`: {message}")]
    Invalid {
        /// Where.
        at: Location,
        /// The dotted key.
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

impl ModelError {
    /// The location, when the error comes from a place in a file.
    pub fn location(&self) -> Option<&Location> {
        match self {
            ModelError::Read { .. } => None,
            ModelError::Syntax { at, .. }
            | ModelError::UnknownKey { at, .. }
            | ModelError::Missing { at, .. }
            | ModelError::Invalid { at, .. } => Some(at),
        }
    }

    /// The dotted key the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            ModelError::UnknownKey { key, .. } | ModelError::Missing { key, .. } | ModelError::Invalid { key, .. } => {
                Some(key)
            }
            _ => None,
        }
    }
}

/// An analysis that could not be carried out on a valid model.
#[non_exhaustive]
#[derive(Debug, Clone, thiserror::Error)]
pub enum AnalysisError {
    /// The method cannot handle a feature of this model.
    #[error("not supported by method `{method}`: {reason}")]
    Unsupported {
        /// The method's registered name.
        method: String,
        /// What it cannot handle.
        reason: String,
    },
    /// No registered method of the kind can handle the problem.
    #[error("no method of kind `{kind}` can solve this problem: {reasons}")]
    NoMethod {
        /// The method kind.
        kind: String,
        /// Each candidate's refusal.
        reasons: String,
    },
    /// A method was named that is not registered.
    #[error("unknown method `{name}` of kind `{kind}`; registered: {known}")]
    UnknownMethod {
        /// The kind asked for.
        kind: String,
        /// The name asked for.
        name: String,
        /// The registered names of that kind.
        known: String,
    },
    /// A matrix that must be invertible is singular.
    #[error("singular matrix: {what}")]
    Singular {
        /// Which matrix and why it matters.
        what: String,
    },
    /// An iteration did not converge.
    #[error("no convergence: {what}")]
    NoConvergence {
        /// What did not converge.
        what: String,
    },
    /// Any other numerical failure.
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A plugin call failed (error or panic caught at the boundary).
    #[error("plugin `{plugin}` failed: {message}")]
    Plugin {
        /// The plugin.
        plugin: String,
        /// What happened.
        message: String,
    },
}

/// A method's refusal of a problem: the reason it is not a candidate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unsupported(pub String);

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
