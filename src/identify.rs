//! Identification from the engine: measured realizations from CSV files, the
//! bank from every registered basis family, Disint's selection, and the
//! result as a link characteristic of the model format; synthetic
//! realizations simulated from known characteristics for tests and the bench.

use imita_core::{Basis, Reads};
pub use imita_disint::select::Realization;
use imita_disint::select::{self, Identified, SelectParams};
use rand::SeedableRng;
use serde::Serialize;

use crate::{Engine, TransientSettings};

/// Which columns hold the signals.
#[derive(Debug, Clone, Default)]
pub struct Signals {
    /// Deformation `z` (column name or 1-based index).
    pub z: String,
    /// Its rate.
    pub v: String,
    /// The link force (or `a` with a mass).
    pub force: Option<String>,
    /// A body's acceleration, when the force follows from the motion.
    pub a: Option<String>,
    /// The known external force on that body.
    pub external: Option<String>,
}

impl Signals {
    /// Parse `z=COL,v=COL,force=COL` (or `a=COL[,external=COL]` instead of `force`).
    pub fn parse(text: &str) -> Result<Signals, String> {
        let mut s = Signals::default();
        for item in text.split(',') {
            let (k, v) = item
                .split_once('=')
                .ok_or_else(|| format!("--signals `{item}`: expected KEY=COLUMN (keys z, v, force, a, external)"))?;
            let v = v.trim().to_string();
            match k.trim() {
                "z" => s.z = v,
                "v" => s.v = v,
                "force" => s.force = Some(v),
                "a" => s.a = Some(v),
                "external" => s.external = Some(v),
                other => return Err(format!("--signals: unknown key `{other}`; expected z, v, force, a, external")),
            }
        }
        if s.z.is_empty() || s.v.is_empty() {
            return Err("--signals: z=COL and v=COL are required".into());
        }
        match (&s.force, &s.a) {
            (Some(_), Some(_)) => Err("--signals: give force=COL or a=COL (with --mass), not both".into()),
            (None, None) => Err("--signals: give force=COL, or a=COL with --mass".into()),
            _ => Ok(s),
        }
    }
}

/// A numeric CSV table.
pub struct Csv {
    /// Column names.
    pub header: Vec<String>,
    /// Columns.
    pub columns: Vec<Vec<f64>>,
}

/// Read a CSV file with a header row; every other cell a number.
pub fn read_csv(file: &str) -> Result<Csv, String> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (_, head) = lines.next().ok_or_else(|| format!("{file}: empty; expected a header row and numbers"))?;
    let header: Vec<String> = head.split(',').map(|h| h.trim().trim_matches('"').to_string()).collect();
    let mut columns = vec![Vec::new(); header.len()];
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(format!("{file}:{}: {} cells, the header has {} columns", i + 1, cells.len(), header.len()));
        }
        for (c, cell) in cells.iter().enumerate() {
            let x: f64 = cell
                .trim()
                .parse()
                .map_err(|_| format!("{file}:{}: column `{}`: `{}` is not a number", i + 1, header[c], cell.trim()))?;
            if !x.is_finite() {
                return Err(format!("{file}:{}: column `{}`: {x} is not finite", i + 1, header[c]));
            }
            columns[c].push(x);
        }
    }
    Ok(Csv { header, columns })
}

impl Csv {
    fn column(&self, file: &str, key: &str, col: &str) -> Result<&[f64], String> {
        let idx = match self.header.iter().position(|h| h == col) {
            Some(i) => i,
            None => match col.parse::<usize>() {
                Ok(k) if (1..=self.header.len()).contains(&k) => k - 1,
                _ => {
                    return Err(format!(
                        "{file}: --signals {key}={col}: no such column; the columns are: {}",
                        self.header.join(", ")
                    ))
                }
            },
        };
        Ok(&self.columns[idx])
    }
}

/// The realization in `file` under `signals` (`mass` when the force follows from an acceleration:
/// the link force on the body is `external - mass * a`).
pub fn realization(file: &str, signals: &Signals, mass: Option<f64>) -> Result<Realization, String> {
    let csv = read_csv(file)?;
    let z = csv.column(file, "z", &signals.z)?.to_vec();
    let v = csv.column(file, "v", &signals.v)?.to_vec();
    let f = match (&signals.force, &signals.a) {
        (Some(c), _) => csv.column(file, "force", c)?.to_vec(),
        (None, Some(c)) => {
            let m = mass.ok_or_else(|| "--signals a=COL needs --mass M (kg)".to_string())?;
            if !(m.is_finite() && m > 0.0) {
                return Err(format!("--mass: expected a positive mass, found {m}"));
            }
            let a = csv.column(file, "a", c)?;
            let ext: Vec<f64> = match &signals.external {
                Some(e) => csv.column(file, "external", e)?.to_vec(),
                None => vec![0.0; a.len()],
            };
            a.iter().zip(&ext).map(|(a, e)| e - m * a).collect()
        }
        (None, None) => return Err("--signals: no force".into()),
    };
    Ok(Realization { name: file.to_string(), z, v, f })
}

/// A chosen term in the report.
#[derive(Debug, Clone, Serialize)]
pub struct TermReport {
    /// The elementary function.
    pub name: String,
    /// Its coefficient.
    pub coefficient: f64,
    /// Its standard error.
    pub std_error: f64,
    /// Its switch point, if it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch: Option<f64>,
}

/// A fit in the report.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    /// The file.
    pub file: String,
    /// rms error of the force.
    pub rms_error: f64,
    /// Over the rms of the measured force.
    pub relative_error: f64,
}

/// What `imita identify` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Identification {
    /// The chosen terms.
    pub terms: Vec<TermReport>,
    /// The link laws for the model file (`characteristic`, `damping_characteristic`), or why there are none.
    pub characteristic: serde_json::Value,
    /// The same as TOML keys to paste into a `[[links]]` table.
    pub toml: String,
    /// Fit per realization.
    pub fit: Vec<FitReport>,
    /// The fit on a held-out realization.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<FitReport>,
    /// The growth of the model.
    pub path: Vec<(String, f64)>,
}

/// A number at 6 significant digits, as the model file takes it.
fn num(x: f64) -> String {
    format!("{x:.5e}")
}

/// The link keys of an identified model, ready to paste into a `[[links]]` table: the
/// linear terms (`z`, `z'`) as `stiffness` and `damping`, the rest as a table in z
/// (`characteristic`) and one in z' (`damping_characteristic`), at 6 significant digits.
pub fn characteristic(m: &Identified, data: &[Realization]) -> (serde_json::Value, String) {
    if let Some(t) = m.terms.iter().find(|t| t.basis.reads() == Reads::Both) {
        let why = format!("`{}` reads both z and z': no law of the model format expresses it", t.basis.name());
        return (serde_json::json!({ "not_expressible": why }), format!("# {why}\n"));
    }
    let linear = |name: &str| m.terms.iter().filter(|t| t.basis.name() == name).map(|t| t.coefficient).sum::<f64>();
    let (k, b) = (linear("z"), linear("z'"));
    let terms: Vec<(&dyn Basis, f64)> = m
        .terms
        .iter()
        .filter(|t| !matches!(t.basis.name().as_str(), "z" | "z'"))
        .map(|t| (t.basis.as_ref(), t.coefficient))
        .collect();
    let z_max = data.iter().flat_map(|r| r.z.iter()).fold(0.0f64, |a, z| a.max(z.abs()));
    let v_max = data.iter().flat_map(|r| r.v.iter()).fold(0.0f64, |a, v| a.max(v.abs()));
    let mut json = serde_json::Map::new();
    json.insert("stiffness".into(), serde_json::json!(k));
    json.insert("damping".into(), serde_json::json!(b));
    let mut toml = format!("stiffness = {}\ndamping = {}\n", num(k), num(b));
    for (key, reads, range) in
        [("characteristic", Reads::Deformation, 1.5 * z_max), ("damping_characteristic", Reads::Rate, 1.5 * v_max)]
    {
        if !terms.iter().any(|(b, _)| b.reads() == reads) || !(range > 0.0) {
            continue;
        }
        let pts = imita_disint::tabulate(&terms, reads, range, 60);
        let list: Vec<String> = pts.iter().map(|(x, f)| format!("[{}, {}]", num(*x), num(*f))).collect();
        toml.push_str(&format!("{key} = {{ kind = \"table\", axis = \"x\", points = [{}] }}\n", list.join(", ")));
        json.insert(
            key.into(),
            serde_json::json!({"kind": "table", "axis": "x", "points": pts.iter().map(|(x, f)| [*x, *f]).collect::<Vec<_>>()}),
        );
    }
    (serde_json::Value::Object(json), toml)
}

/// Options of an identification.
#[derive(Debug, Clone)]
pub struct IdentifyOptions {
    /// Basis families (empty: every registered one).
    pub bank: Vec<String>,
    /// Savitzky-Golay half-width (samples) for smoothing `z` and `z'` (0: none).
    pub smooth: usize,
    /// Drop samples whose rate is within this many noise levels of zero (0: keep all; default 3).
    pub slow_band: f64,
    /// Selection settings.
    pub params: SelectParams,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions { bank: vec![], smooth: 0, slow_band: 3.0, params: SelectParams::default() }
    }
}

impl Engine {
    /// The bank for data with these ranges: the members of the named (or every) basis family.
    pub fn bank(&self, families: &[String], z_max: f64, v_max: f64) -> Result<Vec<Box<dyn Basis>>, String> {
        let names: Vec<String> = if families.is_empty() {
            imita_core::Catalog::names(self.registry(), imita_core::MethodKind::Basis)
        } else {
            families.to_vec()
        };
        let mut out = Vec::new();
        for n in names {
            let fam = self.registry().basis_family(&n).map_err(|e| format!("--bank {n}: {e}"))?;
            out.extend(fam.members(z_max, v_max));
        }
        Ok(out)
    }

    /// Identify a link model from realizations.
    pub fn identify(
        &self,
        data: &[Realization],
        validate: Option<&Realization>,
        o: &IdentifyOptions,
    ) -> Result<(Identified, Identification), String> {
        if let Some(r) = data.iter().find(|r| o.smooth > 0 && r.f.len() <= 2 * o.smooth + 1) {
            return Err(format!(
                "--smooth {}: a half-width of {} samples needs more than {} samples, and {} has {}",
                o.smooth,
                o.smooth,
                2 * o.smooth + 1,
                r.name,
                r.f.len()
            ));
        }
        let mut smoothed: Vec<Realization> = Vec::with_capacity(data.len());
        for r in data {
            let r = imita_disint::smooth::smooth_realization(r, o.smooth);
            let r = if o.slow_band > 0.0 {
                let before = r.f.len();
                let (kept, _) = imita_disint::smooth::drop_slow(&r, o.slow_band);
                // a band that leaves too little to fit is a bad argument, not an empty fit
                if kept.f.len() < 16 {
                    return Err(format!(
                        "--slow-band {}: dropping the samples whose rate is within {} noise levels of zero leaves {} of \
                         {} samples of {}; lower it (0 keeps all)",
                        o.slow_band,
                        o.slow_band,
                        kept.f.len(),
                        before,
                        r.name
                    ));
                }
                kept
            } else {
                r
            };
            smoothed.push(r);
        }
        let data = &smoothed[..];
        let z_max = data.iter().flat_map(|r| r.z.iter()).fold(0.0f64, |a, z| a.max(z.abs()));
        let v_max = data.iter().flat_map(|r| r.v.iter()).fold(0.0f64, |a, v| a.max(v.abs()));
        let bank = self.bank(&o.bank, z_max, v_max)?;
        let m = select::identify(bank, data, &o.params)?;
        let (characteristic, toml) = characteristic(&m, data);
        let fit = data
            .iter()
            .zip(&m.fits)
            .map(|(r, f)| FitReport { file: r.name.clone(), rms_error: f.rms_error, relative_error: f.relative_error })
            .collect();
        let validation = validate.map(|r| {
            let f = m.fit(r);
            FitReport { file: r.name.clone(), rms_error: f.rms_error, relative_error: f.relative_error }
        });
        let report = Identification {
            terms: m
                .terms
                .iter()
                .map(|t| TermReport {
                    name: t.basis.name(),
                    coefficient: t.coefficient,
                    std_error: t.std_error,
                    switch: t.basis.switch(),
                })
                .collect(),
            characteristic,
            toml,
            fit,
            validation,
            path: m.path.iter().map(|s| (s.change.clone(), s.criterion)).collect(),
        };
        Ok((m, report))
    }
}

/// A known characteristic to simulate realizations from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    /// `k z + e z^3 + b z'`.
    Cubic,
    /// `k0 z + k deadzone(z; s) + b z'`.
    DeadZone,
    /// `k1 z + (k2 - k1) kink(z; s) + b z' + F_c sign(z')`.
    PiecewiseFriction,
}

impl Case {
    /// The case in plain words, as the bench prints it.
    pub fn words(self) -> &'static str {
        match self {
            Case::Cubic => "cubic spring",
            Case::DeadZone => "dead zone",
            Case::PiecewiseFriction => "kink and friction",
        }
    }
}

/// The true terms of a case: `(name prefix, coefficient, switch)`.
pub fn truth(case: Case) -> Vec<(&'static str, f64, Option<f64>)> {
    match case {
        Case::Cubic => vec![("z", 1.0e4, None), ("z^3", 4.0e7, None), ("z'", 40.0, None)],
        Case::DeadZone => vec![("z", 2.0e3, None), ("deadzone", 2.0e4, Some(0.004)), ("z'", 40.0, None)],
        Case::PiecewiseFriction => {
            vec![("z", 1.0e4, None), ("kink", 2.0e4, Some(0.006)), ("z'", 60.0, None), ("sign(z')", 15.0, None)]
        }
    }
}

/// The model text of a case: a 10 kg body on the link to the ground, driven
/// by three harmonics of amplitude `amp` with phases from `seed`.
pub fn case_model(case: Case, amp: f64, seed: u64) -> String {
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut harm = Vec::new();
    for (k, w) in [13.0, 29.0, 47.0].iter().enumerate() {
        let ph: f64 = rng.random::<f64>() * std::f64::consts::TAU;
        let a = amp * [1.0, 0.7, 0.5][k];
        harm.push(format!("{{ amplitude = {a:e}, frequency = {w:e}, phase = {ph:e} }}"));
    }
    let link = match case {
        Case::Cubic => {
            "stiffness = 1.0e4\ndamping = 40.0\ncharacteristic = { kind = \"cubic\", cubic = 4.0e7 }".to_string()
        }
        Case::DeadZone => {
            let (s, k) = (0.004, 2.0e4);
            let far = 1.0;
            format!(
                "stiffness = 2.0e3\ndamping = 40.0\ncharacteristic = {{ kind = \"table\", points = [[{:e}, {:e}], [{:e}, 0.0], [{:e}, 0.0], [{:e}, {:e}]] }}",
                -far,
                -k * (far - s),
                -s,
                s,
                far,
                k * (far - s)
            )
        }
        Case::PiecewiseFriction => {
            let fc = 15.0;
            let eps = 1e-5;
            format!(
                "stiffness = 0.0\ndamping = 60.0\ncharacteristic = {{ kind = \"piecewise\", switch = 0.006, stiffness = [1.0e4, 3.0e4] }}\n\
                 damping_characteristic = {{ kind = \"table\", points = [[-1.0, {:e}], [{:e}, {:e}], [{:e}, {:e}], [1.0, {:e}]] }}",
                -fc, -eps, -fc, eps, fc, fc
            )
        }
    };
    format!(
        "[model]\nname = \"identification case\"\nstructure = \"chain\"\n\n[[bodies]]\nname = \"m\"\nmass = 10.0\n\n\
         [[links]]\nname = \"L\"\nbodies = [\"m\", \"ground\"]\n{link}\n\n\
         [[excitations]]\nname = \"drive\"\nkind = \"polyharmonic\"\nbody = \"m\"\nharmonics = [{}]\n\n\
         [[outputs]]\nname = \"z\"\nkind = \"deformation\"\nlink = \"L\"\n\n\
         [[outputs]]\nname = \"v\"\nkind = \"velocity\"\nbody = \"m\"\n\n\
         [[outputs]]\nname = \"force\"\nkind = \"force\"\nlink = \"L\"\n",
        harm.join(", ")
    )
}

/// Simulate a model and sample its outputs `z`, `v`, `force` over `[skip, t_end]`.
pub fn sample(engine: &Engine, name: &str, text: &str, t_end: f64, dt: f64, skip: f64) -> Result<Realization, String> {
    let model = engine.parse_model(name, text).map_err(|e| e.to_string())?;
    let settings = TransientSettings { t_end, dt, ..TransientSettings::default() };
    let problem = engine.transient_problem(&model, settings).map_err(|e| e.to_string())?;
    let sol = engine.solve(None, None, &problem).map_err(|e| e.to_string())?;
    let idx = |n: &str| model.outputs.iter().position(|o| o.name == n).ok_or_else(|| format!("no output {n}"));
    let (iz, iv, i_f) = (idx("z")?, idx("v")?, idx("force")?);
    let mut r = Realization { name: name.to_string(), z: vec![], v: vec![], f: vec![] };
    for k in 0..sol.t.len() {
        if sol.t[k] < skip {
            continue;
        }
        let val = |o| imita_core::transient::output_value(&model, &problem.dynamics, o, sol.t[k], &sol.q[k], &sol.v[k]);
        r.z.push(val(iz));
        r.v.push(val(iv));
        r.f.push(val(i_f));
    }
    Ok(r)
}

/// A standard normal deviate (Box-Muller).
fn normal(rng: &mut impl rand::Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Add Gaussian noise of `level` times each signal's rms (seeded).
pub fn add_noise(r: &mut Realization, level: f64, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for sig in [&mut r.z, &mut r.v, &mut r.f] {
        let rms = (sig.iter().map(|x| x * x).sum::<f64>() / sig.len().max(1) as f64).sqrt();
        for x in sig.iter_mut() {
            *x += level * rms * normal(&mut rng);
        }
    }
}

/// Three realizations of a case (amplitudes 60, 100 and 140 N), noisy at `noise`, from `seed`.
pub fn synthetic(engine: &Engine, case: Case, noise: f64, seed: u64) -> Result<Vec<Realization>, String> {
    [60.0, 100.0, 140.0]
        .iter()
        .enumerate()
        .map(|(k, amp)| {
            let s = seed.wrapping_mul(7919).wrapping_add(k as u64);
            let text = case_model(case, *amp, s);
            let mut r = sample(engine, &format!("{case:?}-{k}"), &text, 12.0, 0.002, 2.0)?;
            add_noise(&mut r, noise, s ^ 0x5eed);
            Ok(r)
        })
        .collect()
}

/// Whether an identified model has exactly the true terms, coefficients and switches within `tol` (relative).
pub fn matches_truth(terms: &[TermReport], case: Case, tol: f64) -> (bool, f64) {
    let want = truth(case);
    if terms.len() != want.len() {
        return (false, f64::INFINITY);
    }
    let mut worst: f64 = 0.0;
    for (name, c, sw) in want {
        let family = |n: &str| n.split('(').next().unwrap_or(n).to_string();
        let Some(t) = terms.iter().find(|t| if sw.is_some() { family(&t.name) == name } else { t.name == name }) else {
            return (false, f64::INFINITY);
        };
        worst = worst.max(((t.coefficient - c) / c).abs());
        if let (Some(s), Some(ts)) = (sw, t.switch) {
            worst = worst.max(((ts - s) / s).abs());
        }
    }
    (worst <= tol, worst)
}

/// The comparison `imita bench-identify` prints: per case, how often each method gets the terms right.
#[derive(Debug, Clone, Serialize)]
pub struct BenchIdentifyRow {
    /// The case.
    pub case: String,
    /// The method (`disint` or `least-squares`).
    pub method: String,
    /// Trials.
    pub trials: usize,
    /// Share of trials with exactly the true terms, each coefficient within 5%.
    pub right: f64,
    /// Median of the worst relative coefficient error over the true terms.
    pub median_worst_error: f64,
    /// Median number of terms whose contribution exceeds 1% of the force rms.
    pub median_terms: f64,
    /// Median relative error on a held-out realization.
    pub median_validation: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

impl Engine {
    /// Identify every case from `trials` seeded noisy realization sets, by Disint and by plain least squares.
    pub fn bench_identify(&self, trials: u64, noise: f64) -> Result<Vec<BenchIdentifyRow>, String> {
        use rayon::prelude::*;
        let mut rows = Vec::new();
        for case in [Case::Cubic, Case::DeadZone, Case::PiecewiseFriction] {
            let runs: Vec<Result<[(bool, f64, f64, f64); 2], String>> = (0..trials)
                .into_par_iter()
                .map(|seed| {
                    let data = synthetic(self, case, noise, seed)?;
                    let held = synthetic(self, case, noise, seed + 1_000_000)?.remove(1);
                    let (m, rep) = self.identify(&data, Some(&held), &IdentifyOptions::default())?;
                    let (ok, worst) = matches_truth(&rep.terms, case, 0.05);
                    let d = (ok, worst, significant(&m, &data), m.fit(&held).relative_error);
                    let z_max = data.iter().flat_map(|r| r.z.iter()).fold(0.0f64, |a, z| a.max(z.abs()));
                    let v_max = data.iter().flat_map(|r| r.v.iter()).fold(0.0f64, |a, v| a.max(v.abs()));
                    let ls = select::least_squares(self.bank(&[], z_max, v_max)?, &data)?;
                    let lsr: Vec<TermReport> = ls
                        .terms
                        .iter()
                        .filter(|t| contribution(t, &data) > 0.01)
                        .map(|t| TermReport {
                            name: t.basis.name(),
                            coefficient: t.coefficient,
                            std_error: t.std_error,
                            switch: t.basis.switch(),
                        })
                        .collect();
                    let (lok, lworst) = matches_truth(&lsr, case, 0.05);
                    Ok([d, (lok, lworst, significant(&ls, &data), ls.fit(&held).relative_error)])
                })
                .collect();
            let runs: Vec<[(bool, f64, f64, f64); 2]> = runs.into_iter().collect::<Result<_, _>>()?;
            for (k, method) in ["disint", "least-squares"].iter().enumerate() {
                let n = runs.len().max(1) as f64;
                rows.push(BenchIdentifyRow {
                    case: case.words().into(),
                    method: method.to_string(),
                    trials: runs.len(),
                    right: runs.iter().filter(|r| r[k].0).count() as f64 / n,
                    median_worst_error: median(runs.iter().map(|r| r[k].1).collect()),
                    median_terms: median(runs.iter().map(|r| r[k].2).collect()),
                    median_validation: median(runs.iter().map(|r| r[k].3).collect()),
                });
            }
        }
        Ok(rows)
    }
}

/// A term's contribution: rms of its part of the force over the rms of the force.
fn contribution(t: &select::Term, data: &[Realization]) -> f64 {
    let (mut a, mut f) = (0.0, 0.0);
    for r in data {
        for i in 0..r.f.len() {
            a += (t.coefficient * t.basis.eval(r.z[i], r.v[i])).powi(2);
            f += r.f[i] * r.f[i];
        }
    }
    (a / f).sqrt()
}

fn significant(m: &Identified, data: &[Realization]) -> f64 {
    m.terms.iter().filter(|t| contribution(t, data) > 0.01).count() as f64
}
