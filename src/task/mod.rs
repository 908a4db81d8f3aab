//! Optimization tasks: the designer's statement of what may vary (design
//! variables, paths into the model), what must hold (pure constraints), what
//! should be small (minimized quantities with side constraints and binding
//! intervals, or one criterion), and the runs that search for the good
//! compromises (seed 001, sections 3-4).
//!
//! The rooms, in pipeline order: [`spec`] parses and validates the task file,
//! [`design`] writes a design vector into the model text, [`evaluate`] runs the
//! analyses of one trial point into state variables, [`objective`] scores them
//! (F = F1 + F2 + F3), [`run`] drives the searcher and keeps every series in
//! the results database, [`rebind`] re-scores stored points under new binding
//! intervals, and [`section`] simulates sections of the criterion through a stored design.

pub mod design;
pub mod evaluate;
pub mod objective;
pub mod rebind;
pub mod run;
pub mod section;
pub mod spec;

pub use objective::{Parts, Scorer};
pub use run::{Best, RunObserver, RunOptions, RunProgress, RunReport, TaskError};
pub use spec::Task;
