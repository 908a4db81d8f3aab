//! The baselines: `random` (pure random search) and `lptau` (LP-tau sampling
//! with a table of the best points, the parameter-space investigation method).
//! Both sample in series of `batch` points and report the best distinct
//! points (at least `separation` apart in the unit cube) as extremes.

use imita_core::{AnalysisError, Bounds, Extreme, SearchState, Searcher};
use serde::{Deserialize, Serialize};

use crate::space::{distinct, from_json, to_json, ShiftedSobol, Space, Stream};

/// Points per series.
const BATCH: usize = 64;
/// Separation of distinct extremes (unit cube).
const SEPARATION: f64 = 0.04;
/// Size of the table of best points kept.
const TABLE: usize = 256;

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SampleState {
    space: Space,
    wanted: usize,
    rng: Stream,
    sobol: Option<ShiftedSobol>,
    /// The best points so far (unit cube), best first.
    table: Vec<(Vec<f64>, f64)>,
}

impl SampleState {
    fn new(bounds: &Bounds, wanted: usize, seed: u64, lptau: bool) -> Result<SampleState, AnalysisError> {
        let space = Space::new(bounds)?;
        let mut rng = Stream::new(seed);
        let sobol = if lptau {
            Some(ShiftedSobol::new(space.dim(), &mut rng)?)
        } else {
            // the same stream position as lptau's after its shift, as before
            (0..space.dim()).for_each(|_| {
                rng.uniform();
            });
            None
        };
        Ok(SampleState { space, wanted: wanted.max(1), rng, sobol, table: vec![] })
    }

    fn point(&mut self) -> Vec<f64> {
        match &mut self.sobol {
            Some(s) => s.next_point(),
            None => (0..self.space.dim()).map(|_| self.rng.uniform()).collect(),
        }
    }
}

impl SearchState for SampleState {
    fn ask(&mut self) -> Vec<Vec<f64>> {
        let units: Vec<Vec<f64>> = (0..BATCH).map(|_| self.point()).collect();
        units.iter().map(|u| self.space.user(u)).collect()
    }
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        for (x, &f) in points.iter().zip(values) {
            if f.is_finite() {
                self.table.push((self.space.unit(x), f));
            }
        }
        self.table.sort_by(|a, b| a.1.total_cmp(&b.1));
        self.table.truncate(TABLE);
    }
    fn extremes(&self) -> Vec<Extreme> {
        distinct(&self.space, &self.table, self.wanted, SEPARATION, "a trial point of a baseline search: not polished")
    }
    fn best(&self) -> Option<Extreme> {
        self.table.first().map(|(u, f)| Extreme::unconverged(self.space.user(u), *f, "the best trial point so far"))
    }
    fn checkpoint(&self) -> Result<String, AnalysisError> {
        to_json(self)
    }
}

/// Pure random search.
#[derive(Debug, Clone, Copy, Default)]
pub struct RandomSearch;

impl Searcher for RandomSearch {
    fn name(&self) -> &'static str {
        "random"
    }
    fn start(&self, bounds: &Bounds, extremes: usize, seed: u64) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(SampleState::new(bounds, extremes, seed, false)?))
    }
    fn resume(&self, checkpoint: &str) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(from_json::<SampleState>(checkpoint)?))
    }
}

/// LP-tau sampling with a table of the best points.
#[derive(Debug, Clone, Copy, Default)]
pub struct LpTau;

impl Searcher for LpTau {
    fn name(&self) -> &'static str {
        "lptau"
    }
    fn start(&self, bounds: &Bounds, extremes: usize, seed: u64) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(SampleState::new(bounds, extremes, seed, true)?))
    }
    fn resume(&self, checkpoint: &str) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(from_json::<SampleState>(checkpoint)?))
    }
}
