//! Trial points on the ranks of an MPI job (feature `mpi`, rsmpi over the
//! system's OpenMPI): rank 0 runs the searcher, owns the database and the
//! progress display; every other rank waits for points, evaluates them and
//! sends back the work's text (a task's state variables, or a value).
//!
//! Work is handed out one point at a time, the next one to whichever rank
//! answers first, so slow points do not hold a series back; results are put
//! back in point order, so a farmed run is the local run, whatever the number
//! of ranks. Rank 0 polls (with short sleeps) instead of blocking, so that it
//! does not spin on a core the workers need.
//!
//! Messages (bytes of JSON): `SETUP` (rank 0 -> workers: what to evaluate),
//! `WORK` `{"i", "x"}`, `RESULT` `{"i", "text"}`, `STOP`.

use std::time::Duration;

use mpi::point_to_point::{Destination, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use serde::{Deserialize, Serialize};

use crate::farm::Farm;

const SETUP: i32 = 1;
const WORK: i32 = 2;
const RESULT: i32 = 3;
const STOP: i32 = 4;

/// What the workers evaluate, sent by rank 0 before the first series.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum Setup {
    /// An optimization task (its texts: the workers read no file and no database).
    Task {
        /// The task file as the user named it.
        task_file: String,
        /// Its text.
        task_text: String,
        /// The model file.
        model_file: String,
        /// Its text.
        model_text: String,
    },
    /// A search whose objective every rank builds from its own command line.
    Search,
    /// Rank 0 could not start (bad input): the workers stop.
    Abort,
}

#[derive(Serialize, Deserialize)]
struct Work {
    i: usize,
    x: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct Answer {
    i: usize,
    text: String,
}

/// The MPI job.
pub struct Cluster {
    _universe: mpi::environment::Universe,
    world: SimpleCommunicator,
}

fn pause() {
    std::thread::sleep(Duration::from_micros(100));
}

impl Cluster {
    /// Join the job (`mpirun` started this process).
    pub fn init() -> Result<Cluster, String> {
        let universe = mpi::initialize().ok_or("MPI was initialized already")?;
        let world = universe.world();
        Ok(Cluster { _universe: universe, world })
    }

    /// This process's rank.
    pub fn rank(&self) -> i32 {
        self.world.rank()
    }

    /// The number of ranks.
    pub fn size(&self) -> i32 {
        self.world.size()
    }

    /// Tell every worker what to evaluate (rank 0).
    pub fn setup(&self, s: &Setup) {
        let bytes = serde_json::to_vec(s).unwrap_or_default();
        for r in 1..self.size() {
            self.world.process_at_rank(r).send_with_tag(&bytes[..], SETUP);
        }
    }

    /// What to evaluate (a worker).
    pub fn receive_setup(&self) -> Setup {
        loop {
            if self.world.process_at_rank(0).immediate_probe_with_tag(SETUP).is_some() {
                let (bytes, _) = self.world.process_at_rank(0).receive_vec_with_tag::<u8>(SETUP);
                return serde_json::from_slice(&bytes).unwrap_or(Setup::Abort);
            }
            pause();
        }
    }

    /// Stop every worker (rank 0, at the end).
    pub fn stop(&self) {
        for r in 1..self.size() {
            self.world.process_at_rank(r).send_with_tag(&[0u8][..], STOP);
        }
    }

    /// Evaluate points until rank 0 says stop (a worker).
    pub fn serve(&self, work: &dyn Fn(&[f64]) -> String) {
        let root = self.world.process_at_rank(0);
        loop {
            let Some(status) = root.immediate_probe() else {
                pause();
                continue;
            };
            match status.tag() {
                WORK => {
                    let (bytes, _) = root.receive_vec_with_tag::<u8>(WORK);
                    let answer = match serde_json::from_slice::<Work>(&bytes) {
                        Ok(w) => Answer { i: w.i, text: work(&w.x) },
                        Err(_) => continue,
                    };
                    let out = serde_json::to_vec(&answer).unwrap_or_default();
                    root.send_with_tag(&out[..], RESULT);
                }
                STOP => {
                    let _ = root.receive_vec_with_tag::<u8>(STOP);
                    return;
                }
                other => {
                    // a stray message (a second setup): read it and go on
                    let _ = root.receive_vec_with_tag::<u8>(other);
                }
            }
        }
    }
}

impl Farm for Cluster {
    fn map(&self, points: &[Vec<f64>]) -> Vec<String> {
        let workers = (self.size() - 1).max(0) as usize;
        let mut out: Vec<Option<String>> = vec![None; points.len()];
        if workers == 0 {
            return out.into_iter().map(|_| "null".to_string()).collect();
        }
        let send = |rank: i32, i: usize| {
            let bytes = serde_json::to_vec(&Work { i, x: points[i].clone() }).unwrap_or_default();
            self.world.process_at_rank(rank).send_with_tag(&bytes[..], WORK);
        };
        let mut next = 0;
        for r in 1..=workers.min(points.len()) {
            send(r as i32, next);
            next += 1;
        }
        let mut done = 0;
        while done < points.len() {
            let Some(status) = self.world.any_process().immediate_probe_with_tag(RESULT) else {
                pause();
                continue;
            };
            let from = status.source_rank();
            let (bytes, _) = self.world.process_at_rank(from).receive_vec_with_tag::<u8>(RESULT);
            if let Ok(a) = serde_json::from_slice::<Answer>(&bytes) {
                if a.i < out.len() && out[a.i].is_none() {
                    out[a.i] = Some(a.text);
                    done += 1;
                }
            }
            if next < points.len() {
                send(from, next);
                next += 1;
            }
        }
        out.into_iter().map(|t| t.unwrap_or_else(|| "null".into())).collect()
    }
}
