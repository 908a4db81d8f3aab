//! A typed, located view of a TOML document.
//!
//! Every value keeps its byte span, so every error names file, line, column and
//! the dotted key. The model parser and the plugins that read their own
//! parameters (link laws, excitation laws) use the same views, so all input
//! errors look alike.
//!
//! ```
//! use imita_core::reader::Document;
//! let doc = Document::parse("m.toml", "[a]\nx = 1.5\n").unwrap();
//! let root = doc.root();
//! let a = root.req("a", "a table").unwrap().as_table().unwrap();
//! assert_eq!(a.req("x", "a number").unwrap().as_f64().unwrap(), 1.5);
//! ```

use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::error::{Location, ModelError};

/// The magnitudes accepted for masses, inertias, stiffnesses and dampings: their
/// ratios and products (up to the fourth power, as eigen analysis and balancing
/// form them) stay inside double precision's normal range.
pub const MAGNITUDE_RANGE: (f64, f64) = (1e-50, 1e50);

/// The text of one input file, with a line index for locating spans.
#[derive(Debug)]
pub struct Source<'s> {
    file: String,
    text: &'s str,
    line_starts: Vec<usize>,
}

impl<'s> Source<'s> {
    /// Index `text`, known to the user as `file`.
    pub fn new(file: &str, text: &'s str) -> Self {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Source { file: file.to_string(), text, line_starts }
    }

    /// The file name.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Line and column (1-based) of a byte offset.
    pub fn locate(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let line = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        let start = self.line_starts[line];
        let column = self.text.get(start..offset).map(|s| s.chars().count()).unwrap_or(0) + 1;
        Location { file: self.file.clone(), line: line + 1, column }
    }
}

/// A parsed TOML document with spans.
pub struct Document<'s> {
    source: Source<'s>,
    root: Spanned<DeTable<'s>>,
}

impl<'s> Document<'s> {
    /// Parse `text`; a syntax error carries its location.
    pub fn parse(file: &str, text: &'s str) -> Result<Self, ModelError> {
        let source = Source::new(file, text);
        match DeTable::parse(text) {
            Ok(root) => Ok(Document { source, root }),
            Err(e) => {
                let at = source.locate(e.span().map(|s| s.start).unwrap_or(0));
                Err(ModelError::Syntax { at, message: e.message().trim().to_string() })
            }
        }
    }

    /// The root table.
    pub fn root(&self) -> Table<'_> {
        Table { src: &self.source, table: self.root.get_ref(), span: self.root.span(), path: String::new() }
    }

    /// The source, for locating spans.
    pub fn source(&self) -> &Source<'s> {
        &self.source
    }
}

/// A table in a document, with the dotted path that leads to it.
#[derive(Clone)]
pub struct Table<'a> {
    src: &'a Source<'a>,
    table: &'a DeTable<'a>,
    span: Range<usize>,
    path: String,
}

/// A value in a document, with the dotted path that leads to it.
#[derive(Clone)]
pub struct Value<'a> {
    src: &'a Source<'a>,
    value: &'a Spanned<DeValue<'a>>,
    path: String,
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

impl<'a> Table<'a> {
    /// The dotted path of this table (`links.c2.characteristic`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Where the table starts.
    pub fn location(&self) -> Location {
        self.src.locate(self.span.start)
    }

    /// Give the table another path (for example `bodies.m1` instead of `bodies[0]`).
    pub fn renamed(mut self, path: String) -> Self {
        self.path = path;
        self
    }

    /// The value under `key`, if present.
    pub fn get(&self, key: &str) -> Option<Value<'a>> {
        self.table.get(key).map(|value| Value { src: self.src, value, path: join(&self.path, key) })
    }

    /// Whether `key` is present.
    pub fn has(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    /// The value under `key`, or a [`ModelError::Missing`] saying what was expected.
    pub fn req(&self, key: &str, expected: &str) -> Result<Value<'a>, ModelError> {
        self.get(key).ok_or_else(|| ModelError::Missing {
            at: self.location(),
            key: join(&self.path, key),
            expected: expected.to_string(),
        })
    }

    /// The keys present, in document order where the parser keeps it.
    pub fn keys(&self) -> Vec<String> {
        self.table.keys().map(|k| k.get_ref().to_string()).collect()
    }

    /// An error at this table.
    pub fn error(&self, key: &str, message: impl Into<String>) -> ModelError {
        ModelError::Invalid { at: self.location(), key: join(&self.path, key), message: message.into() }
    }

    /// Refuse every key not in `allowed`.
    pub fn finish(&self, allowed: &[&str]) -> Result<(), ModelError> {
        for (k, _) in self.table.iter() {
            if !allowed.contains(&k.get_ref().as_ref()) {
                return Err(ModelError::UnknownKey {
                    at: self.src.locate(k.span().start),
                    key: join(&self.path, k.get_ref()),
                    expected: allowed.join(", "),
                });
            }
        }
        Ok(())
    }

    /// Optional number under `key`.
    pub fn opt_f64(&self, key: &str) -> Result<Option<f64>, ModelError> {
        self.get(key).map(|v| v.as_f64()).transpose()
    }

    /// Required finite number under `key`.
    pub fn f64(&self, key: &str) -> Result<f64, ModelError> {
        self.req(key, "a number")?.as_f64()
    }

    /// Optional string under `key`.
    pub fn opt_str(&self, key: &str) -> Result<Option<String>, ModelError> {
        self.get(key).map(|v| v.as_str().map(str::to_string)).transpose()
    }

    /// Required string under `key`.
    pub fn str(&self, key: &str) -> Result<String, ModelError> {
        Ok(self.req(key, "a string")?.as_str()?.to_string())
    }
}

impl<'a> Value<'a> {
    /// The dotted path of this value.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Where the value starts.
    pub fn location(&self) -> Location {
        self.src.locate(self.value.span().start)
    }

    /// The value's byte range in the source text.
    pub fn span(&self) -> Range<usize> {
        self.value.span()
    }

    /// An error at this value.
    pub fn error(&self, message: impl Into<String>) -> ModelError {
        ModelError::Invalid { at: self.location(), key: self.path.clone(), message: message.into() }
    }

    fn expected(&self, what: &str) -> ModelError {
        self.error(format!("expected {what}, found {}", type_name(self.value.get_ref())))
    }

    /// A number (integer or float), required to be finite.
    pub fn as_f64(&self) -> Result<f64, ModelError> {
        let x = self.as_f64_any()?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.error(format!("expected a finite number, found {x}")))
        }
    }

    /// A number, NaN and infinities allowed.
    pub fn as_f64_any(&self) -> Result<f64, ModelError> {
        match self.value.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .map(|x| x as f64)
                .map_err(|_| self.error("integer out of range")),
            DeValue::Float(f) => {
                let s = f.as_str();
                let x = match s.trim_start_matches(['+', '-']) {
                    "inf" => f64::INFINITY,
                    "nan" => f64::NAN,
                    _ => s.replace('_', "").parse::<f64>().map_err(|_| self.error("bad float"))?,
                };
                Ok(if s.starts_with('-') && !x.is_sign_negative() { -x } else { x })
            }
            _ => Err(self.expected("a number")),
        }
    }

    /// A positive finite number.
    pub fn as_positive(&self) -> Result<f64, ModelError> {
        let x = self.as_f64()?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.error(format!("expected a positive number, found {x}")))
        }
    }

    /// A physical magnitude (mass, inertia, stiffness, damping): zero (if `zero_ok`) or
    /// between [`MAGNITUDE_RANGE`], so that the products and ratios assembly and
    /// eigen analysis form (frequencies squared, balancing scales) stay finite and normal.
    pub fn check_magnitude(&self, x: f64, zero_ok: bool) -> Result<f64, ModelError> {
        let (lo, hi) = MAGNITUDE_RANGE;
        if x == 0.0 && zero_ok || (x.abs() >= lo && x.abs() <= hi) {
            Ok(x)
        } else {
            Err(self.error(format!(
                "{x:e} is outside the magnitudes imita computes with ({lo:e} to {hi:e}{}): choose units that bring it in range",
                if zero_ok { ", or 0" } else { "" }
            )))
        }
    }

    /// A non-negative finite number.
    pub fn as_nonnegative(&self) -> Result<f64, ModelError> {
        let x = self.as_f64()?;
        if x >= 0.0 {
            Ok(x)
        } else {
            Err(self.error(format!("expected a non-negative number, found {x}")))
        }
    }

    /// A string.
    pub fn as_str(&self) -> Result<&'a str, ModelError> {
        match self.value.get_ref() {
            DeValue::String(s) => Ok(s.as_ref()),
            _ => Err(self.expected("a string")),
        }
    }

    /// A boolean.
    pub fn as_bool(&self) -> Result<bool, ModelError> {
        match self.value.get_ref() {
            DeValue::Boolean(b) => Ok(*b),
            _ => Err(self.expected("a boolean")),
        }
    }

    /// Whether the value is an array.
    pub fn is_array(&self) -> bool {
        matches!(self.value.get_ref(), DeValue::Array(_))
    }

    /// Whether the value is a table.
    pub fn is_table(&self) -> bool {
        matches!(self.value.get_ref(), DeValue::Table(_))
    }

    /// The elements of an array, each with its indexed path (`key[2]`).
    pub fn as_array(&self) -> Result<Vec<Value<'a>>, ModelError> {
        match self.value.get_ref() {
            DeValue::Array(a) => Ok(a
                .iter()
                .enumerate()
                .map(|(i, value)| Value { src: self.src, value, path: format!("{}[{i}]", self.path) })
                .collect()),
            _ => Err(self.expected("an array")),
        }
    }

    /// A table.
    pub fn as_table(&self) -> Result<Table<'a>, ModelError> {
        match self.value.get_ref() {
            DeValue::Table(t) => {
                Ok(Table { src: self.src, table: t, span: self.value.span(), path: self.path.clone() })
            }
            _ => Err(self.expected("a table")),
        }
    }

    /// An array of finite numbers, of length `len` when given.
    pub fn as_f64_vec(&self, len: Option<usize>) -> Result<Vec<f64>, ModelError> {
        let items = self.as_array()?;
        if let Some(n) = len {
            if items.len() != n {
                return Err(self.error(format!("expected an array of {n} numbers, found {}", items.len())));
            }
        }
        items.iter().map(|v| v.as_f64()).collect()
    }
}
