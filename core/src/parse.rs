//! Model file (TOML) -> validated [`Model`]: the first room of the pipeline.
//!
//! The schema is documented in `docs/model-format.md`. Unknown keys are errors;
//! every error names file, line, column, the dotted key and what was expected.
//! Link and excitation laws are built by the plugins registered under their
//! names, reached through a [`Catalog`].

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::{Cholesky, Matrix3, Vector3};

use crate::error::ModelError;
use crate::model::*;
use crate::reader::{Document, Table, Value};
use crate::traits::{Catalog, Excitation, MethodKind};

/// Read and validate the model file at `path`.
pub fn read_model(path: &str, catalog: &dyn Catalog) -> Result<Model, ModelError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ModelError::Read { file: path.to_string(), message: e.to_string() })?;
    parse_model(path, &text, catalog)
}

/// Parse and validate model text known to the user as `file`.
pub fn parse_model(file: &str, text: &str, catalog: &dyn Catalog) -> Result<Model, ModelError> {
    let doc = Document::parse(file, text)?;
    let root = doc.root();
    root.finish(&["model", "bodies", "links", "excitations", "outputs", "initial"])?;

    let header = root.req("model", "a [model] table with name and structure")?.as_table()?;
    header.finish(&["name", "structure"])?;
    let name = header.opt_str("name")?.unwrap_or_default();
    let sv = header.req("structure", "\"chain\", \"planar\" or \"spatial\"")?;
    let structure =
        Structure::parse(sv.as_str()?).ok_or_else(|| sv.error("expected \"chain\", \"planar\" or \"spatial\""))?;

    let mut p = Parser { structure, catalog, body_index: HashMap::new(), link_index: HashMap::new() };
    let bodies = p.bodies(&root)?;
    let links = p.links(&root, &bodies)?;
    let outputs = p.outputs(&root, &bodies)?;
    let excitations = p.excitations(&root, &links, &outputs)?;
    let model0 = Model {
        name,
        file: file.to_string(),
        structure,
        bodies,
        links,
        excitations,
        outputs,
        initial: Initial::default(),
    };
    let initial = p.initial(&root, &model0)?;
    Ok(Model { initial, ..model0 })
}

struct Parser<'c> {
    structure: Structure,
    catalog: &'c dyn Catalog,
    body_index: HashMap<String, usize>,
    link_index: HashMap<String, usize>,
}

/// The tables of an array of tables under `key` (absent: none).
fn tables<'a>(root: &Table<'a>, key: &str) -> Result<Vec<Table<'a>>, ModelError> {
    match root.get(key) {
        None => Ok(vec![]),
        Some(v) => v.as_array()?.iter().map(|t| t.as_table()).collect(),
    }
}

/// A unique, non-empty name that is not "ground".
fn name_of(t: &Table<'_>, seen: &HashMap<String, usize>, what: &str) -> Result<String, ModelError> {
    let v = t.req("name", &format!("a unique {what} name"))?;
    let name = v.as_str()?.to_string();
    if name.trim().is_empty() {
        return Err(v.error("expected a non-empty name"));
    }
    if name == "ground" {
        return Err(v.error("\"ground\" is reserved for the fixed frame"));
    }
    if seen.contains_key(&name) {
        return Err(v.error(format!("duplicate {what} name \"{name}\"")));
    }
    Ok(name)
}

fn pad3(v: &[f64]) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    for (i, x) in v.iter().enumerate().take(3) {
        out[i] = *x;
    }
    out
}

impl Parser<'_> {
    fn axis_index(&self, v: &Value<'_>) -> Result<usize, ModelError> {
        let s = v.as_str()?;
        self.structure.axes().iter().position(|a| *a == s).ok_or_else(|| {
            v.error(format!(
                "expected a global axis of a {} structure: {}",
                self.structure.as_str(),
                self.structure.axes().join(", ")
            ))
        })
    }

    fn dof_index(&self, v: &Value<'_>) -> Result<usize, ModelError> {
        let s = v.as_str()?;
        self.structure.dofs().iter().position(|a| *a == s).ok_or_else(|| {
            v.error(format!(
                "expected a degree of freedom of a {} structure: {}",
                self.structure.as_str(),
                self.structure.dofs().join(", ")
            ))
        })
    }

    /// A point `[x, y]` / `[x, y, z]` of the structure's dimension.
    fn point(&self, v: &Value<'_>) -> Result<Vector3<f64>, ModelError> {
        Ok(pad3(&v.as_f64_vec(Some(self.structure.dim()))?))
    }

    /// A per-axis coefficient: a number (chain) or one per global axis, each >= 0.
    fn per_axis(&self, v: &Value<'_>) -> Result<Vector3<f64>, ModelError> {
        let d = self.structure.dim();
        let vals = if self.structure == Structure::Chain {
            if v.is_array() {
                v.as_f64_vec(Some(1))?
            } else {
                vec![v.as_f64()?]
            }
        } else {
            if !v.is_array() {
                return Err(v.error(format!(
                    "expected an array of {d} numbers, one per global axis ({}), for a {} structure",
                    self.structure.axes().join(", "),
                    self.structure.as_str()
                )));
            }
            v.as_f64_vec(Some(d))?
        };
        if let Some(x) = vals.iter().find(|x| **x < 0.0) {
            return Err(v.error(format!("expected non-negative values, found {x}")));
        }
        for &x in &vals {
            v.check_magnitude(x, true)?;
        }
        Ok(pad3(&vals))
    }

    fn bodies(&mut self, root: &Table<'_>) -> Result<Vec<Body>, ModelError> {
        let list = tables(root, "bodies")?;
        if list.is_empty() {
            return Err(ModelError::Missing {
                at: root.location(),
                key: "bodies".into(),
                expected: "at least one [[bodies]] table with name and mass".into(),
            });
        }
        let mut out = Vec::new();
        for t in list {
            let name = name_of(&t, &self.body_index, "body")?;
            let t = t.renamed(format!("bodies.{name}"));
            let allowed: &[&str] = match self.structure {
                Structure::Chain => &["name", "mass", "position"],
                _ => &["name", "mass", "inertia", "position"],
            };
            t.finish(allowed)?;
            let mv = t.req("mass", "a positive mass (kg)")?;
            let mass = mv.as_f64_any()?;
            if !(mass.is_finite() && mass > 0.0) {
                return Err(mv.error(format!("expected a positive finite mass (kg), found {mass}")));
            }
            mv.check_magnitude(mass, false)?;
            let inertia = self.inertia(&t)?;
            let position = match t.get("position") {
                Some(v) => self.point(&v)?,
                None => Vector3::zeros(),
            };
            self.body_index.insert(name.clone(), out.len());
            out.push(Body { name, mass, inertia, position });
        }
        Ok(out)
    }

    fn inertia(&self, t: &Table<'_>) -> Result<Matrix3<f64>, ModelError> {
        match self.structure {
            Structure::Chain => Ok(Matrix3::zeros()),
            Structure::Planar => {
                let v = t.req("inertia", "the moment of inertia Izz (kg m^2) about the centre of mass")?;
                let izz = v.as_f64_any()?;
                if !(izz.is_finite() && izz > 0.0) {
                    return Err(v.error(format!("expected a positive finite Izz (kg m^2), found {izz}")));
                }
                v.check_magnitude(izz, false)?;
                let mut m = Matrix3::zeros();
                m[(2, 2)] = izz;
                Ok(m)
            }
            Structure::Spatial => {
                let v = t.req("inertia", "[Ixx, Iyy, Izz] or a 3x3 tensor (kg m^2) about the centre of mass")?;
                let items = v.as_array()?;
                let m = if items.len() == 3 && items.iter().all(|i| !i.is_array()) {
                    let d = v.as_f64_vec(Some(3))?;
                    Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2]))
                } else if items.len() == 3 {
                    let mut m = Matrix3::zeros();
                    for (i, row) in items.iter().enumerate() {
                        let r = row.as_f64_vec(Some(3))?;
                        for j in 0..3 {
                            m[(i, j)] = r[j];
                        }
                    }
                    let scale = m.amax();
                    if (m - m.transpose()).amax() > 1e-12 * scale {
                        return Err(v.error("expected a symmetric inertia tensor"));
                    }
                    m
                } else {
                    return Err(v.error(format!(
                        "expected [Ixx, Iyy, Izz] or a 3x3 tensor, found an array of {}",
                        items.len()
                    )));
                };
                if Cholesky::new(m).is_none() || m.diagonal().iter().any(|x| *x <= 0.0) {
                    return Err(v.error("inertia tensor is not positive definite"));
                }
                for &x in m.iter().filter(|x| **x != 0.0) {
                    v.check_magnitude(x, false)?;
                }
                Ok(m)
            }
        }
    }

    fn links(&mut self, root: &Table<'_>, bodies: &[Body]) -> Result<Vec<LinkDef>, ModelError> {
        let mut out = Vec::new();
        for t in tables(root, "links")? {
            let name = name_of(&t, &self.link_index, "link")?;
            let t = t.renamed(format!("links.{name}"));
            let allowed: &[&str] = match self.structure {
                Structure::Chain => {
                    &["name", "bodies", "stiffness", "damping", "characteristic", "damping_characteristic"]
                }
                _ => &["name", "bodies", "stiffness", "damping", "at", "characteristic", "damping_characteristic"],
            };
            t.finish(allowed)?;
            let bv = t.req("bodies", "[\"body\", \"body or ground\"]")?;
            let ends = bv.as_array()?;
            if ends.len() != 2 {
                return Err(bv.error(format!("expected two ends [\"body\", \"body or ground\"], found {}", ends.len())));
            }
            let first_name = ends[0].as_str()?;
            let first = *self.body_index.get(first_name).ok_or_else(|| {
                ends[0].error(format!(
                    "unknown body \"{first_name}\" (the first end must be a body); bodies: {}",
                    bodies.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", ")
                ))
            })?;
            let second_name = ends[1].as_str()?;
            let second = if second_name == "ground" {
                End::Ground
            } else {
                End::Body(*self.body_index.get(second_name).ok_or_else(|| {
                    ends[1].error(format!(
                        "unknown body \"{second_name}\"; expected a body or \"ground\"; bodies: {}",
                        bodies.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", ")
                    ))
                })?)
            };
            if second == End::Body(first) {
                return Err(bv.error(format!("link connects body \"{first_name}\" to itself")));
            }
            let stiffness = match t.get("stiffness") {
                Some(v) => self.per_axis(&v)?,
                None => Vector3::zeros(),
            };
            let damping = match t.get("damping") {
                Some(v) => self.per_axis(&v)?,
                None => Vector3::zeros(),
            };
            let at = match self.structure {
                Structure::Chain => Vector3::zeros(),
                _ => self.point(&t.req("at", "the global attachment point [x, y] / [x, y, z]")?)?,
            };
            let characteristic = self.law(&t, "characteristic")?;
            let damping_characteristic = self.law(&t, "damping_characteristic")?;
            if stiffness == Vector3::zeros()
                && damping == Vector3::zeros()
                && characteristic.is_none()
                && damping_characteristic.is_none()
            {
                return Err(t.error("stiffness", "a link needs stiffness, damping or a characteristic"));
            }
            self.link_index.insert(name.clone(), out.len());
            out.push(LinkDef { name, first, second, stiffness, damping, at, characteristic, damping_characteristic });
        }
        Ok(out)
    }

    fn law(&self, t: &Table<'_>, key: &str) -> Result<Option<AxisLaw>, ModelError> {
        let Some(v) = t.get(key) else { return Ok(None) };
        let params = v.as_table()?;
        let kv = params.req("kind", "the name of a link law")?;
        let kind = kv.as_str()?;
        let axis = match params.get("axis") {
            Some(a) => self.axis_index(&a)?,
            None => 0,
        };
        match self.catalog.link_law(kind, &params) {
            Some(law) => Ok(Some(AxisLaw { axis, law: law? })),
            None => Err(kv.error(format!(
                "unknown link law \"{kind}\"; registered: {}",
                self.catalog.names(MethodKind::LinkLaw).join(", ")
            ))),
        }
    }

    fn excitations(
        &self,
        root: &Table<'_>,
        links: &[LinkDef],
        outputs: &[OutputDef],
    ) -> Result<Vec<ExcitationDef>, ModelError> {
        let mut out: Vec<ExcitationDef> = Vec::new();
        let mut seen = HashMap::new();
        for t in tables(root, "excitations")? {
            let name = name_of(&t, &seen, "excitation")?;
            let t = t.renamed(format!("excitations.{name}"));
            let kv = t.req("kind", "\"polyharmonic\" or \"random\"")?;
            let kind = kv.as_str()?;
            const COMMON: [&str; 10] =
                ["name", "kind", "body", "link", "dof", "source", "delay", "scale", "window", "when"];
            let law: Arc<dyn Excitation> = match kind {
                "polyharmonic" => {
                    let mut allowed = COMMON.to_vec();
                    allowed.push("harmonics");
                    t.finish(&allowed)?;
                    self.excitation_law("polyharmonic", &t, &kv)?
                }
                "random" => {
                    let laws: Vec<String> = self
                        .catalog
                        .names(MethodKind::ExcitationLaw)
                        .into_iter()
                        .filter(|n| n != "polyharmonic")
                        .collect();
                    let mut allowed = COMMON.to_vec();
                    allowed.extend(laws.iter().map(String::as_str));
                    t.finish(&allowed)?;
                    let present: Vec<&String> = laws.iter().filter(|l| t.has(l)).collect();
                    if present.len() != 1 {
                        return Err(t.error(
                            "kind",
                            format!(
                                "a random excitation needs exactly one of: {}; found {}",
                                laws.join(", "),
                                if present.is_empty() {
                                    "none".to_string()
                                } else {
                                    present.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                                }
                            ),
                        ));
                    }
                    let lv = t.get(present[0]).expect("present");
                    let params = lv.as_table()?;
                    self.excitation_law(present[0], &params, &lv)?
                }
                _ => return Err(kv.error("expected \"polyharmonic\" or \"random\"")),
            };
            let target = match (t.get("body"), t.get("link")) {
                (Some(b), None) => {
                    let bn = b.as_str()?;
                    let body = *self.body_index.get(bn).ok_or_else(|| b.error(format!("unknown body \"{bn}\"")))?;
                    let dof = match t.get("dof") {
                        Some(d) => self.dof_index(&d)?,
                        None => 0,
                    };
                    if law.kind() == "road" {
                        return Err(b.error("a road profile is kinematic: name a ground `link`, not a body"));
                    }
                    Target::Body { body, dof }
                }
                (None, Some(l)) => {
                    let ln = l.as_str()?;
                    let link = *self.link_index.get(ln).ok_or_else(|| l.error(format!("unknown link \"{ln}\"")))?;
                    if links[link].second != End::Ground {
                        return Err(l.error(format!(
                            "link \"{ln}\" is not attached to ground; a kinematic excitation moves the ground end of a ground link"
                        )));
                    }
                    let axis = match t.get("dof") {
                        Some(d) => self.axis_index(&d)?,
                        None => {
                            if self.structure == Structure::Chain {
                                0
                            } else {
                                self.structure.dim() - 1
                            }
                        }
                    };
                    Target::Ground { link, axis }
                }
                (Some(_), Some(l)) => {
                    return Err(l.error("give either `body` (a force) or `link` (a kinematic excitation), not both"))
                }
                (None, None) => {
                    return Err(ModelError::Missing {
                        at: t.location(),
                        key: format!("{}.body", t.path()),
                        expected: "`body` (a force or moment) or `link` (a ground link whose ground end moves)".into(),
                    })
                }
            };
            let source = t.opt_str("source")?;
            let delay = match t.get("delay") {
                Some(v) => v.as_nonnegative()?,
                None => 0.0,
            };
            let scale = t.opt_f64("scale")?.unwrap_or(1.0);
            if (t.has("delay") || t.has("scale")) && source.is_none() {
                return Err(t.error("source", "`delay` and `scale` need a `source` shared with other excitations"));
            }
            if let Some(s) = &source {
                if !law.is_random() {
                    return Err(t.error("source", "only random excitations share a source"));
                }
                if let Some(other) = out.iter().find(|e| e.source.as_deref() == Some(s)) {
                    if format!("{:?}", other.law) != format!("{:?}", law) {
                        return Err(t.error(
                            "source",
                            format!("excitations sharing source \"{s}\" must have the same law as \"{}\"", other.name),
                        ));
                    }
                }
            }
            let window = match t.get("window") {
                Some(v) => {
                    let w = v.as_f64_vec(Some(2))?;
                    if !(w[0] >= 0.0 && w[1] > w[0]) {
                        return Err(v.error(format!("expected [t_on, t_off] with 0 <= t_on < t_off, found {w:?}")));
                    }
                    Some((w[0], w[1]))
                }
                None => None,
            };
            let when = match t.get("when") {
                Some(v) => {
                    let g = v.as_table()?;
                    g.finish(&["output", "above", "below"])?;
                    let ov = g.req("output", "the name of a displacement, velocity or deformation output")?;
                    let on = ov.as_str()?;
                    let output = outputs.iter().position(|o| o.name == on).ok_or_else(|| {
                        ov.error(format!(
                            "unknown output \"{on}\"; outputs: {}",
                            outputs.iter().map(|o| o.name.as_str()).collect::<Vec<_>>().join(", ")
                        ))
                    })?;
                    if !matches!(
                        outputs[output].kind,
                        OutputKind::Displacement | OutputKind::Velocity | OutputKind::Deformation
                    ) {
                        return Err(ov.error(
                            "a state-controlled switch watches a displacement, velocity or deformation output",
                        ));
                    }
                    let (above, level) = match (g.get("above"), g.get("below")) {
                        (Some(a), None) => (true, a.as_f64()?),
                        (None, Some(b)) => (false, b.as_f64()?),
                        _ => return Err(g.error("above", "expected exactly one of `above = level` or `below = level`")),
                    };
                    Some(StateGate { output, above, level })
                }
                None => None,
            };
            if (window.is_some() || when.is_some()) && (law.is_random() || !matches!(target, Target::Body { .. })) {
                return Err(t.error("window", "switches (`window`, `when`) apply to deterministic forces on bodies"));
            }
            seen.insert(name.clone(), out.len());
            out.push(ExcitationDef { name, target, law, source, delay, scale, window, when });
        }
        Ok(out)
    }

    fn excitation_law(
        &self,
        kind: &str,
        params: &Table<'_>,
        at: &Value<'_>,
    ) -> Result<Arc<dyn Excitation>, ModelError> {
        match self.catalog.excitation_law(kind, params) {
            Some(r) => r,
            None => Err(at.error(format!(
                "excitation law \"{kind}\" is not registered; registered: {}",
                self.catalog.names(MethodKind::ExcitationLaw).join(", ")
            ))),
        }
    }

    fn outputs(&self, root: &Table<'_>, bodies: &[Body]) -> Result<Vec<OutputDef>, ModelError> {
        let mut out = Vec::new();
        let mut seen = HashMap::new();
        for t in tables(root, "outputs")? {
            let name = name_of(&t, &seen, "output")?;
            let t = t.renamed(format!("outputs.{name}"));
            let kv = t.req("kind", "displacement, velocity, acceleration, deformation or force")?;
            let kind = OutputKind::parse(kv.as_str()?)
                .ok_or_else(|| kv.error("expected displacement, velocity, acceleration, deformation or force"))?;
            let of = match kind {
                OutputKind::Displacement | OutputKind::Velocity | OutputKind::Acceleration => {
                    let allowed: &[&str] = match self.structure {
                        Structure::Chain => &["name", "kind", "body", "axis"],
                        _ => &["name", "kind", "body", "axis", "at"],
                    };
                    t.finish(allowed)?;
                    let bv = t.req("body", "the body whose point is measured")?;
                    let bn = bv.as_str()?;
                    let body = *self.body_index.get(bn).ok_or_else(|| bv.error(format!("unknown body \"{bn}\"")))?;
                    let dof = match t.get("axis") {
                        Some(a) => self.dof_index(&a)?,
                        None => 0,
                    };
                    let at = match t.get("at") {
                        Some(v) => self.point(&v)?,
                        None => bodies[body].position,
                    };
                    OutputOf::Body { body, at, dof }
                }
                OutputKind::Deformation | OutputKind::Force => {
                    t.finish(&["name", "kind", "link", "axis"])?;
                    let lv = t.req("link", "the link measured")?;
                    let ln = lv.as_str()?;
                    let link = *self.link_index.get(ln).ok_or_else(|| lv.error(format!("unknown link \"{ln}\"")))?;
                    let axis = match t.get("axis") {
                        Some(a) => self.axis_index(&a)?,
                        None => 0,
                    };
                    OutputOf::Link { link, axis }
                }
            };
            seen.insert(name.clone(), out.len());
            out.push(OutputDef { name, kind, of });
        }
        Ok(out)
    }

    fn initial(&self, root: &Table<'_>, model: &Model) -> Result<Initial, ModelError> {
        let Some(v) = root.get("initial") else { return Ok(Initial::default()) };
        let t = v.as_table()?;
        t.finish(&["displacement", "velocity"])?;
        let coords = model.coordinates();
        let read = |key: &str| -> Result<Vec<(usize, f64)>, ModelError> {
            let Some(v) = t.get(key) else { return Ok(vec![]) };
            let tab = v.as_table()?;
            let mut out = Vec::new();
            for k in tab.keys() {
                let idx = coords.iter().position(|c| *c == k).ok_or_else(|| {
                    tab.error(&k, format!("unknown coordinate; expected one of: {}", coords.join(", ")))
                })?;
                out.push((idx, tab.f64(&k)?));
            }
            Ok(out)
        };
        Ok(Initial { displacement: read("displacement")?, velocity: read("velocity")? })
    }
}
