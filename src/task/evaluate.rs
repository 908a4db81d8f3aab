//! One trial point: the design vector written into the model, every analysis
//! of the task run on it, and the state variables they produce.

use std::collections::BTreeMap;

use super::spec::{AnalysisKind, Task};
use crate::{EigenOptions, Engine, RandomOptions, TransientOptions, TransientSettings};

/// The state variables at `x`, or why the point could not be simulated.
pub fn state_at(engine: &Engine, task: &Task, x: &[f64]) -> Result<BTreeMap<String, f64>, String> {
    let mut state = BTreeMap::new();
    for a in &task.analyses {
        let (mut slots, mut values) = task.writes(x)?;
        for (s, v) in &a.sets {
            slots.push(s);
            values.push(*v);
        }
        let text = task.template.with(&slots, &values);
        let model =
            engine.parse_model(&task.template.file, &text).map_err(|e| format!("{}: model: {}", a.name, strip(&e)))?;
        let p = &a.name;
        match &a.kind {
            AnalysisKind::Eigen => {
                let sol = engine.eigen(&model, &EigenOptions::default()).map_err(|e| format!("{p}: {e}"))?;
                let mut modes: Vec<(f64, Option<f64>)> =
                    sol.modes.iter().map(|m| (m.natural_frequency_hz, m.damping_ratio)).collect();
                modes.sort_by(|a, b| a.0.total_cmp(&b.0));
                for (k, (f, z)) in modes.iter().take(model.n()).enumerate() {
                    state.insert(format!("{p}.f{}", k + 1), *f);
                    if let Some(z) = z {
                        state.insert(format!("{p}.zeta{}", k + 1), *z);
                    }
                }
            }
            AnalysisKind::Transient { method, settings } => {
                let opts = TransientOptions {
                    method: method.clone(),
                    settings: TransientSettings { every: 0, ..*settings },
                    progress: None,
                };
                let (sol, stats) = engine.simulate(&model, &opts).map_err(|e| format!("{p}: {e}"))?;
                for (name, s) in stats {
                    state.insert(format!("{p}.{name}.min"), s.min);
                    state.insert(format!("{p}.{name}.max"), s.max);
                    state.insert(format!("{p}.{name}.swing"), s.max - s.min);
                    state.insert(format!("{p}.{name}.rms"), s.rms);
                }
                let window: Vec<_> = sol.impacts.iter().filter(|i| i.t >= settings.skip).collect();
                let energy: f64 = window.iter().map(|i| i.energy_lost).sum();
                state.insert(format!("{p}.impacts"), window.len() as f64);
                state.insert(format!("{p}.impact_power"), energy / (settings.t_end - settings.skip));
            }
            AnalysisKind::Random { method } => {
                let opts = RandomOptions { method: method.clone(), ..Default::default() };
                let (problem, sol) = engine.random_opts(&model, &opts).map_err(|e| format!("{p}: {e}"))?;
                for (name, rms) in imita_core::random::output_rms(&problem, &sol) {
                    if let Some(r) = rms {
                        state.insert(format!("{p}.{name}.rms"), r);
                    }
                }
            }
        }
    }
    if let Some((k, v)) = state.iter().find(|(_, v)| !v.is_finite()) {
        return Err(format!("state variable {k} = {v}"));
    }
    Ok(state)
}

/// A model error of a trial point without the generated file's position.
fn strip(e: &imita_core::ModelError) -> String {
    match e {
        imita_core::ModelError::Invalid { key, message, .. } => format!("`{key}`: {message}"),
        other => other.to_string(),
    }
}
