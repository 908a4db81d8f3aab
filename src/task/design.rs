//! Design variables: paths into the model file and the model of a trial point.
//!
//! A path names a number in the model file the way a designer reads it:
//! `bodies.m1.mass`, `links.S1.stiffness[2]`, `links.S1.at[0]`,
//! `excitations.drive.harmonics[0].frequency`. A segment that follows an array
//! of tables selects the element by its `name`; `[i]` indexes an array. Each
//! path resolves once to the byte range of its number in the model text; a
//! trial point's model is the text with those numbers replaced, parsed and
//! validated by the ordinary model parser (one mechanism for every parameter,
//! including those of plugin laws).

use std::ops::Range;

use imita_core::reader::{Document, Table, Value};
use imita_core::ModelError;

/// The model text with the places the design vector writes to.
#[derive(Debug, Clone)]
pub struct Template {
    /// The model file as the task named it.
    pub file: String,
    /// Its text.
    pub text: String,
}

/// Where a path points in the model text.
#[derive(Debug, Clone, PartialEq)]
pub struct Slot {
    /// The path as written.
    pub path: String,
    /// Byte range of the number.
    pub span: Range<usize>,
    /// The number the model file holds there.
    pub value: f64,
}

enum Node<'a> {
    Table(Table<'a>),
    Value(Value<'a>),
}

fn segments(path: &str) -> Option<Vec<(String, Vec<usize>)>> {
    let mut out = Vec::new();
    for seg in path.split('.') {
        let (key, rest) = match seg.find('[') {
            Some(i) => (&seg[..i], &seg[i..]),
            None => (seg, ""),
        };
        if key.is_empty() {
            return None;
        }
        let mut idx = Vec::new();
        let mut r = rest;
        while !r.is_empty() {
            let close = r.find(']')?;
            if !r.starts_with('[') {
                return None;
            }
            idx.push(r[1..close].trim().parse().ok()?);
            r = &r[close + 1..];
        }
        out.push((key.to_string(), idx));
    }
    Some(out)
}

fn named<'a>(items: &[Value<'a>], name: &str) -> Option<Table<'a>> {
    items.iter().filter_map(|v| v.as_table().ok()).find(|t| t.opt_str("name").ok().flatten().as_deref() == Some(name))
}

fn walk<'a>(root: &Table<'a>, path: &str) -> Option<Value<'a>> {
    let mut node = Node::Table(root.clone());
    for (key, idx) in segments(path)? {
        let mut v = match node {
            Node::Table(t) => t.get(&key)?,
            // an array of tables: the segment names an element
            Node::Value(v) if v.is_array() && idx.is_empty() => {
                node = Node::Table(named(&v.as_array().ok()?, &key)?);
                continue;
            }
            Node::Value(_) => return None,
        };
        for i in idx {
            v = v.as_array().ok()?.into_iter().nth(i)?;
        }
        node = if v.is_table() { Node::Table(v.as_table().ok()?) } else { Node::Value(v) };
    }
    match node {
        Node::Value(v) if v.as_f64().is_ok() => Some(v),
        _ => None,
    }
}

/// Every numeric leaf of the document, as design-variable paths.
fn leaves(root: &Table<'_>) -> Vec<String> {
    fn value(v: &Value<'_>, path: String, out: &mut Vec<String>) {
        if v.as_f64().is_ok() {
            out.push(path);
        } else if v.is_table() {
            if let Ok(t) = v.as_table() {
                table(&t, &path, out);
            }
        } else if let Ok(items) = v.as_array() {
            let by_name =
                items.iter().all(|i| i.as_table().ok().and_then(|t| t.opt_str("name").ok().flatten()).is_some());
            for (i, item) in items.iter().enumerate() {
                match item.as_table().ok().and_then(|t| t.opt_str("name").ok().flatten()) {
                    Some(name) if by_name => table(&item.as_table().expect("a table"), &format!("{path}.{name}"), out),
                    _ => value(item, format!("{path}[{i}]"), out),
                }
            }
        }
    }
    fn table(t: &Table<'_>, path: &str, out: &mut Vec<String>) {
        for k in t.keys() {
            if let Some(v) = t.get(&k) {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                value(&v, p, out);
            }
        }
    }
    let mut out = Vec::new();
    table(root, "", &mut out);
    out
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            cur.push((prev[j] + usize::from(ca != *cb)).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The valid paths nearest to `path` (at most `k`).
pub fn nearby(all: &[String], path: &str, k: usize) -> Vec<String> {
    let mut scored: Vec<(usize, &String)> = all.iter().map(|p| (edit_distance(p, path), p)).collect();
    scored.sort();
    scored.into_iter().take(k).map(|(_, p)| p.clone()).collect()
}

impl Template {
    /// Model text known to the user as `file`.
    pub fn new(file: &str, text: &str) -> Template {
        Template { file: file.to_string(), text: text.to_string() }
    }

    /// Read the model file's text.
    pub fn read(file: &str) -> Result<Template, ModelError> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| ModelError::Read { file: file.to_string(), message: e.to_string() })?;
        Ok(Template { file: file.to_string(), text })
    }

    /// Resolve paths to slots; an unknown path is `Err((index, nearby valid paths))`.
    pub fn resolve(&self, paths: &[&str]) -> Result<Result<Vec<Slot>, (usize, Vec<String>)>, ModelError> {
        let doc = Document::parse(&self.file, &self.text)?;
        let root = doc.root();
        let mut slots = Vec::with_capacity(paths.len());
        for (i, p) in paths.iter().enumerate() {
            match walk(&root, p) {
                Some(v) => slots.push(Slot { path: p.to_string(), span: v.span(), value: v.as_f64()? }),
                None => return Ok(Err((i, nearby(&leaves(&root), p, 6)))),
            }
        }
        Ok(Ok(slots))
    }

    /// The model text with `values` written into `slots`.
    pub fn with(&self, slots: &[&Slot], values: &[f64]) -> String {
        let mut edits: Vec<(&Range<usize>, f64)> = slots.iter().map(|s| &s.span).zip(values.iter().copied()).collect();
        edits.sort_by_key(|(r, _)| r.start);
        let mut out = String::with_capacity(self.text.len() + 16 * edits.len());
        let mut at = 0;
        for (r, v) in edits {
            out.push_str(&self.text[at..r.start]);
            out.push_str(&format!("{v:e}"));
            at = r.end;
        }
        out.push_str(&self.text[at..]);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: &str = r#"
[model]
structure = "spatial"
[[bodies]]
name = "m1"
mass = 210
[[links]]
name = "S1"
bodies = ["m1", "ground"]
stiffness = [1e5, 2e5, 3e5]
at = [0.1, -0.2, 0.3]
[[excitations]]
name = "drive"
kind = "polyharmonic"
body = "m1"
harmonics = [{ amplitude = 10.0, frequency = 50 }]
"#;

    fn t() -> Template {
        Template { file: "m.toml".into(), text: MODEL.into() }
    }

    #[test]
    fn paths_reach_named_elements_indices_and_inline_tables() {
        let paths =
            ["bodies.m1.mass", "links.S1.stiffness[2]", "links.S1.at[0]", "excitations.drive.harmonics[0].frequency"];
        let slots = t().resolve(&paths).unwrap().unwrap();
        let got: Vec<f64> = slots.iter().map(|s| s.value).collect();
        assert_eq!(got, vec![210.0, 3e5, 0.1, 50.0]);
        let refs: Vec<&Slot> = slots.iter().collect();
        let text = t().with(&refs, &[1.25, 4e5, -0.5, 61.0]);
        let doc = Document::parse("m.toml", &text).unwrap();
        let root = doc.root();
        let back: Vec<f64> = paths.iter().map(|p| walk(&root, p).unwrap().as_f64().unwrap()).collect();
        assert_eq!(back, vec![1.25, 4e5, -0.5, 61.0]);
    }

    #[test]
    fn unknown_path_lists_nearby_valid_ones() {
        let (i, near) = t().resolve(&["bodies.m1.mass", "links.S1.stifness[2]"]).unwrap().unwrap_err();
        assert_eq!(i, 1);
        assert_eq!(near[0], "links.S1.stiffness[2]");
        assert!(t().resolve(&["links.S2.at[0]"]).unwrap().is_err());
        assert!(t().resolve(&["links.S1.at[3]"]).unwrap().is_err());
        assert!(t().resolve(&["links.S1.name"]).unwrap().is_err());
    }

    #[test]
    fn written_numbers_round_trip_exactly() {
        let slots = t().resolve(&["bodies.m1.mass"]).unwrap().unwrap();
        for v in [0.1, 1.0 / 3.0, -2.5e-300, 123456789.123, 5.0] {
            let text = t().with(&[&slots[0]], &[v]);
            let doc = Document::parse("m.toml", &text).unwrap();
            assert_eq!(walk(&doc.root(), "bodies.m1.mass").unwrap().as_f64().unwrap(), v);
        }
    }
}
