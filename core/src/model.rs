//! The validated model: what the parser ([`crate::parse`]) produces and every
//! analysis consumes. All names are resolved to indices, all vectors have the
//! structure's length (padded to 3), all laws are built.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use crate::traits::{Excitation, Features, Link};

/// How bodies move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Structure {
    /// One degree of freedom per body: `x`.
    Chain,
    /// Plane motion: `x`, `y`, `phi`.
    Planar,
    /// Space motion with small rotations: `x`, `y`, `z`, `rx`, `ry`, `rz`.
    Spatial,
}

impl Structure {
    /// Parse the `structure` key.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "chain" => Some(Structure::Chain),
            "planar" => Some(Structure::Planar),
            "spatial" => Some(Structure::Spatial),
            _ => None,
        }
    }

    /// The name in the model file.
    pub fn as_str(self) -> &'static str {
        match self {
            Structure::Chain => "chain",
            Structure::Planar => "planar",
            Structure::Spatial => "spatial",
        }
    }

    /// Degree-of-freedom names of one body, in coordinate order.
    pub fn dofs(self) -> &'static [&'static str] {
        match self {
            Structure::Chain => &["x"],
            Structure::Planar => &["x", "y", "phi"],
            Structure::Spatial => &["x", "y", "z", "rx", "ry", "rz"],
        }
    }

    /// Translational axes (global), the first `dim()` of `x, y, z`.
    pub fn axes(self) -> &'static [&'static str] {
        match self {
            Structure::Chain => &["x"],
            Structure::Planar => &["x", "y"],
            Structure::Spatial => &["x", "y", "z"],
        }
    }

    /// Number of translational axes.
    pub fn dim(self) -> usize {
        self.axes().len()
    }

    /// Degrees of freedom per body.
    pub fn ndof(self) -> usize {
        self.dofs().len()
    }
}

/// A rigid body.
#[derive(Debug, Clone)]
pub struct Body {
    /// Unique name.
    pub name: String,
    /// Mass (kg).
    pub mass: f64,
    /// Inertia tensor about the centre of mass in global axes (planar: only `[2][2]` = Izz is used).
    pub inertia: Matrix3<f64>,
    /// Global position of the centre of mass.
    pub position: Vector3<f64>,
}

/// The second end of a link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// Another body, by index.
    Body(usize),
    /// The ground.
    Ground,
}

/// A nonlinear law acting along one global axis of a link.
#[derive(Debug, Clone)]
pub struct AxisLaw {
    /// Index of the global axis (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// The law.
    pub law: Arc<dyn Link>,
}

/// A massless elastic and damping link between two bodies or a body and the ground.
///
/// Its deformation along a global axis is `z = u_first - u_second`, the
/// displacements of the attachment point `at` carried by each end.
#[derive(Debug, Clone)]
pub struct LinkDef {
    /// Unique name.
    pub name: String,
    /// The first body.
    pub first: usize,
    /// The second end.
    pub second: End,
    /// Linear stiffness per global axis (unused axes zero).
    pub stiffness: Vector3<f64>,
    /// Linear damping per global axis.
    pub damping: Vector3<f64>,
    /// Global attachment point (chain: unused).
    pub at: Vector3<f64>,
    /// Nonlinear elastic law, added to the linear stiffness.
    pub characteristic: Option<AxisLaw>,
    /// Nonlinear dissipative law in relative velocity, added to the linear damping.
    pub damping_characteristic: Option<AxisLaw>,
}

impl LinkDef {
    /// Whether the link has a nonlinear law.
    pub fn is_nonlinear(&self) -> bool {
        self.characteristic.is_some() || self.damping_characteristic.is_some()
    }
}

/// Where an excitation acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A force or moment on a body coordinate.
    Body {
        /// The body.
        body: usize,
        /// The degree of freedom within the body (index into [`Structure::dofs`]).
        dof: usize,
    },
    /// A displacement of the ground end of a ground link (kinematic excitation).
    Ground {
        /// The link.
        link: usize,
        /// The global axis.
        axis: usize,
    },
}

/// An excitation of the model.
#[derive(Debug, Clone)]
pub struct ExcitationDef {
    /// Unique name.
    pub name: String,
    /// Where it acts.
    pub target: Target,
    /// Its law.
    pub law: Arc<dyn Excitation>,
    /// Excitations sharing a source are one process, shifted by `delay` and multiplied by `scale`.
    pub source: Option<String>,
    /// Delay (s) behind the source.
    pub delay: f64,
    /// Scale factor.
    pub scale: f64,
    /// The force acts only for `t_on <= t < t_off`.
    pub window: Option<(f64, f64)>,
    /// The force acts only while an output is above (or below) a level.
    pub when: Option<StateGate>,
}

/// A state-controlled switch of a force: on while output `output` is above
/// (`above = true`) or below `level`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateGate {
    /// Index into [`Model::outputs`] (a displacement, velocity or deformation).
    pub output: usize,
    /// On above the level (else below).
    pub above: bool,
    /// The level.
    pub level: f64,
}

/// What an output measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Displacement of a body point.
    Displacement,
    /// Velocity of a body point.
    Velocity,
    /// Acceleration of a body point.
    Acceleration,
    /// Deformation of a link.
    Deformation,
    /// Force of a link.
    Force,
}

impl OutputKind {
    /// Parse the `kind` key.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "displacement" => OutputKind::Displacement,
            "velocity" => OutputKind::Velocity,
            "acceleration" => OutputKind::Acceleration,
            "deformation" => OutputKind::Deformation,
            "force" => OutputKind::Force,
            _ => return None,
        })
    }

    /// The name in the model file.
    pub fn as_str(self) -> &'static str {
        match self {
            OutputKind::Displacement => "displacement",
            OutputKind::Velocity => "velocity",
            OutputKind::Acceleration => "acceleration",
            OutputKind::Deformation => "deformation",
            OutputKind::Force => "force",
        }
    }
}

/// What an output is taken of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputOf {
    /// A body point (`at`, global; the centre of mass by default) along a body dof.
    Body {
        /// The body.
        body: usize,
        /// Global point.
        at: Vector3<f64>,
        /// Index into [`Structure::dofs`]: a translational axis, or a rotation.
        dof: usize,
    },
    /// A link along a global axis.
    Link {
        /// The link.
        link: usize,
        /// The global axis.
        axis: usize,
    },
}

/// A named output.
#[derive(Debug, Clone)]
pub struct OutputDef {
    /// Unique name.
    pub name: String,
    /// What it measures.
    pub kind: OutputKind,
    /// What it is taken of.
    pub of: OutputOf,
}

/// Initial values of coordinates (absent ones are zero).
#[derive(Debug, Clone, Default)]
pub struct Initial {
    /// `(coordinate index, displacement)`.
    pub displacement: Vec<(usize, f64)>,
    /// `(coordinate index, velocity)`.
    pub velocity: Vec<(usize, f64)>,
}

/// A validated model.
#[derive(Debug, Clone)]
pub struct Model {
    /// The model's name.
    pub name: String,
    /// The file it came from.
    pub file: String,
    /// Chain, planar or spatial.
    pub structure: Structure,
    /// Bodies in file order.
    pub bodies: Vec<Body>,
    /// Links in file order.
    pub links: Vec<LinkDef>,
    /// Excitations in file order.
    pub excitations: Vec<ExcitationDef>,
    /// Outputs in file order.
    pub outputs: Vec<OutputDef>,
    /// Initial state.
    pub initial: Initial,
}

impl Model {
    /// Generalized coordinate names `<body>.<dof>`, in body order then dof order.
    pub fn coordinates(&self) -> Vec<String> {
        let dofs = self.structure.dofs();
        self.bodies.iter().flat_map(|b| dofs.iter().map(move |d| format!("{}.{d}", b.name))).collect()
    }

    /// Number of generalized coordinates.
    pub fn n(&self) -> usize {
        self.bodies.len() * self.structure.ndof()
    }

    /// Index of a coordinate by body and dof index.
    pub fn coordinate(&self, body: usize, dof: usize) -> usize {
        body * self.structure.ndof() + dof
    }

    /// The features `(n, n_h, n_p)` and the nonlinear link count.
    pub fn features(&self) -> Features {
        Features {
            n: self.n(),
            n_h: self.excitations.len(),
            n_p: self.outputs.len(),
            n_nonlinear: self.links.iter().filter(|l| l.is_nonlinear()).count(),
        }
    }

    /// Bodies that no link touches (each gives free rigid-body modes).
    pub fn unattached_bodies(&self) -> Vec<&str> {
        self.bodies
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.links.iter().any(|l| l.first == *i || l.second == End::Body(*i)))
            .map(|(_, b)| b.name.as_str())
            .collect()
    }
}
