//! Optimization tasks: the designer's statement of what may vary (design
//! variables, paths into the model), what must hold (pure constraints), what
//! should be small (minimized quantities with side constraints and binding
//! intervals, or one criterion), and the runs that search for the good
//! compromises (seed 001, sections 3-4).
//!
//! The rooms, in pipeline order: [`spec`] parses and validates the task file,
//! [`design`] writes a design vector into the model text, [`evaluate`] runs the
//! analyses of one trial point into state variables, [`objective`] scores them
//! (F = F1 + F2 + F3), and [`run`] drives the searcher and keeps every series in
//! the results database.

pub mod design;
pub mod evaluate;
pub mod objective;
pub mod run;
pub mod spec;

pub use objective::{Parts, Scorer};
pub use run::{Best, RunObserver, RunOptions, RunProgress, RunReport, TaskError};
pub use spec::Task;
