//! What every searcher shares: the map between the user's box and the unit
//! cube the searchers work in, a seeded random stream that checkpoints, and
//! the choice of distinct extremes.

use imita_core::sobol::Sobol;
use imita_core::{AnalysisError, Bounds, Extreme};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The user's box; searchers work in `[0, 1]^m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Space {
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
}

impl Space {
    /// Check and take a box: finite, `lower < upper`, at least one dimension.
    pub fn new(b: &Bounds) -> Result<Space, AnalysisError> {
        if b.lower.is_empty() || b.lower.len() != b.upper.len() {
            return Err(AnalysisError::Numerical(format!(
                "bounds need as many lower as upper values, at least one: {} and {}",
                b.lower.len(),
                b.upper.len()
            )));
        }
        for (i, (l, u)) in b.lower.iter().zip(&b.upper).enumerate() {
            if !(l.is_finite() && u.is_finite() && l < u) {
                return Err(AnalysisError::Numerical(format!(
                    "bounds of x{}: need finite lower < upper, found {l}:{u}",
                    i + 1
                )));
            }
        }
        Ok(Space { lo: b.lower.clone(), hi: b.upper.clone() })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// A unit-cube point in the user's coordinates.
    pub fn user(&self, u: &[f64]) -> Vec<f64> {
        u.iter().zip(self.lo.iter().zip(&self.hi)).map(|(u, (l, h))| l + u.clamp(0.0, 1.0) * (h - l)).collect()
    }

    /// A user point in the unit cube.
    pub fn unit(&self, x: &[f64]) -> Vec<f64> {
        x.iter().zip(self.lo.iter().zip(&self.hi)).map(|(x, (l, h))| ((x - l) / (h - l)).clamp(0.0, 1.0)).collect()
    }

    /// A unit box in the user's coordinates.
    pub fn user_box(&self, lo: &[f64], hi: &[f64]) -> Bounds {
        Bounds { lower: self.user(lo), upper: self.user(hi) }
    }
}

/// A local method asked for points and told their values, a batch at a time (unit cube).
pub trait AskTell {
    /// The next points to evaluate; empty when done.
    fn ask(&mut self) -> Vec<Vec<f64>>;
    /// The values of the points last asked, in order.
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]);
}

/// Drive `local` on `f` until it is done or `budget` evaluations have passed; the evaluations.
#[cfg(test)]
pub(crate) fn drive(local: &mut impl AskTell, f: impl Fn(&[f64]) -> f64, budget: usize) -> usize {
    let mut evals = 0;
    while evals < budget {
        let pts = local.ask();
        if pts.is_empty() {
            break;
        }
        let vals: Vec<f64> = pts.iter().map(|x| f(x)).collect();
        evals += pts.len();
        local.tell(&pts, &vals);
    }
    evals
}

/// A seeded random stream whose checkpoint is its seed and position.
#[derive(Debug, Clone)]
pub struct Stream(pub ChaCha8Rng);

impl Stream {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> Stream {
        Stream(ChaCha8Rng::seed_from_u64(seed))
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0.random::<f64>()
    }
}

#[derive(Serialize, Deserialize)]
struct StreamState {
    seed: [u8; 32],
    pos_hi: u64,
    pos_lo: u64,
}

impl Serialize for Stream {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let pos = self.0.get_word_pos();
        StreamState { seed: self.0.get_seed(), pos_hi: (pos >> 64) as u64, pos_lo: pos as u64 }.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Stream {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Stream, D::Error> {
        let st = StreamState::deserialize(d)?;
        let mut rng = ChaCha8Rng::from_seed(st.seed);
        rng.set_word_pos(((st.pos_hi as u128) << 64) | st.pos_lo as u128);
        Ok(Stream(rng))
    }
}

/// Sobol (LP-tau) points under a seeded random shift (Cranley-Patterson), so
/// seeds differ in their plans too; checkpoints as the shift and the count drawn.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShiftedSobol {
    shift: Vec<f64>,
    drawn: u64,
    #[serde(skip)]
    sobol: Option<Sobol>,
}

impl ShiftedSobol {
    /// Points in `dim` dimensions (at most [`imita_core::sobol::MAX_DIM`]), shifted by draws from `rng`.
    pub fn new(dim: usize, rng: &mut Stream) -> Result<ShiftedSobol, AnalysisError> {
        if dim > imita_core::sobol::MAX_DIM {
            return Err(AnalysisError::Numerical(format!(
                "LP-tau points exist in up to {} dimensions, asked for {dim}",
                imita_core::sobol::MAX_DIM
            )));
        }
        Ok(ShiftedSobol { shift: (0..dim).map(|_| rng.uniform()).collect(), drawn: 0, sobol: None })
    }

    /// The next point in the unit cube (the generator is rebuilt and advanced after a resume).
    pub fn next_point(&mut self) -> Vec<f64> {
        if self.sobol.is_none() {
            let mut s = Sobol::new(self.shift.len()).expect("dimension checked");
            for _ in 0..self.drawn {
                s.next_point();
            }
            self.sobol = Some(s);
        }
        self.drawn += 1;
        let p = self.sobol.as_mut().expect("built").next_point();
        p.iter().zip(&self.shift).map(|(x, s)| (x + s).fract()).collect()
    }
}

/// A value as searchers compare it: undefined (NaN) is worse than anything.
pub fn key(f: f64) -> f64 {
    if f.is_nan() {
        f64::INFINITY
    } else {
        f
    }
}

/// Largest coordinate difference (unit cube).
pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// From `(unit point, value)` candidates, the best `k` with finite values that
/// are at least `sep` apart (unit max-norm), best first, in user coordinates: trial
/// points, flagged as not converged with `note`.
pub fn distinct(space: &Space, cands: &[(Vec<f64>, f64)], k: usize, sep: f64, note: &str) -> Vec<Extreme> {
    let refs: Vec<(&[f64], f64)> = cands.iter().map(|(u, f)| (u.as_slice(), *f)).collect();
    distinct_of(&refs, k, sep)
        .into_iter()
        .map(|i| Extreme::unconverged(space.user(&cands[i].0), cands[i].1, note))
        .collect()
}

/// The positions in `cands` of [`distinct`]'s choice. The greedy pass only ever reads a prefix of the
/// candidates in value order, so it sorts a prefix: the best `8 k` by (value, position),
/// doubled until the pass finds `k` or the prefix is all of them. The answer is the
/// full sort's (ties in the candidates' order, as a stable sort leaves them), at a cost
/// linear in the candidates instead of `N log N` (the driver asks after every series).
pub fn distinct_of(cands: &[(&[f64], f64)], k: usize, sep: f64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..cands.len()).filter(|&i| cands[i].1.is_finite()).collect();
    let order = |a: &usize, b: &usize| cands[*a].1.total_cmp(&cands[*b].1).then(a.cmp(b));
    let mut take = (8 * k.max(1)).min(idx.len());
    loop {
        if take < idx.len() {
            idx.select_nth_unstable_by(take, order);
        }
        let prefix = &mut idx[..take];
        prefix.sort_unstable_by(order);
        let mut out: Vec<usize> = Vec::new();
        for &i in prefix.iter() {
            if out.len() == k {
                break;
            }
            if out.iter().all(|&j| dist(cands[i].0, cands[j].0) >= sep) {
                out.push(i);
            }
        }
        if out.len() == k || take == idx.len() {
            return out;
        }
        take = (2 * take).min(idx.len());
    }
}

/// The checkpoint text of a state: CBOR in hexadecimal. (JSON has no NaN or
/// infinity, and a search state holds both: unevaluated vertices, "no best yet".)
pub fn to_json<T: Serialize>(t: &T) -> Result<String, AnalysisError> {
    let mut bytes = Vec::new();
    ciborium::into_writer(t, &mut bytes).map_err(|e| AnalysisError::Numerical(format!("checkpoint: {e}")))?;
    let mut out = String::with_capacity(5 + 2 * bytes.len());
    out.push_str("cbor:");
    for b in bytes {
        out.push_str(&format!("{b:02x}"));
    }
    Ok(out)
}

/// A state from its checkpoint text.
pub fn from_json<T: for<'de> Deserialize<'de>>(s: &str) -> Result<T, AnalysisError> {
    let bad = |m: String| AnalysisError::Numerical(format!("not a checkpoint of this searcher: {m}"));
    let hex = s.strip_prefix("cbor:").ok_or_else(|| bad("no `cbor:` prefix".into()))?;
    if hex.len() % 2 != 0 || !hex.is_ascii() {
        return Err(bad("odd or non-ASCII hexadecimal".into()));
    }
    let bytes = (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16))
        .collect::<Result<Vec<u8>, _>>()
        .map_err(|e| bad(e.to_string()))?;
    ciborium::from_reader(bytes.as_slice()).map_err(|e| bad(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_from_a_sorted_prefix_equals_the_greedy_pass_over_the_full_sort() {
        let space = Space::new(&Bounds { lower: vec![0.0, 0.0], upper: vec![1.0, 1.0] }).unwrap();
        let mut rng = Stream::new(11);
        for case in 0..200 {
            let n = 1 + case * 7 % 400;
            // values on a coarse grid (many ties), some undefined; points clustered
            let cands: Vec<(Vec<f64>, f64)> = (0..n)
                .map(|_| {
                    let f = if rng.uniform() < 0.05 { f64::NAN } else { (rng.uniform() * 20.0).floor() };
                    (vec![rng.uniform() * 0.3, rng.uniform()], f)
                })
                .collect();
            let k = 1 + case % 9;
            let sep = [0.01, 0.1, 0.3][case % 3];
            let mut idx: Vec<usize> = (0..n).filter(|&i| cands[i].1.is_finite()).collect();
            idx.sort_by(|&a, &b| cands[a].1.total_cmp(&cands[b].1));
            let mut naive: Vec<usize> = Vec::new();
            for i in idx {
                if naive.len() < k && naive.iter().all(|&j| dist(&cands[i].0, &cands[j].0) >= sep) {
                    naive.push(i);
                }
            }
            let got = distinct(&space, &cands, k, sep, "a trial point");
            let want: Vec<Extreme> = naive
                .into_iter()
                .map(|i| Extreme::unconverged(space.user(&cands[i].0), cands[i].1, "a trial point"))
                .collect();
            assert_eq!(got, want, "case {case}: n {n}, k {k}, sep {sep}");
        }
    }

    #[test]
    fn checkpoints_keep_nan_and_infinities_bit_for_bit() {
        let v: Vec<(Vec<f64>, f64)> = vec![(vec![0.1, f64::NAN], f64::INFINITY), (vec![-0.0], f64::NEG_INFINITY)];
        let back: Vec<(Vec<f64>, f64)> = from_json(&to_json(&v).unwrap()).unwrap();
        let bits = |v: &Vec<(Vec<f64>, f64)>| -> Vec<u64> {
            v.iter().flat_map(|(x, f)| x.iter().chain([f]).map(|y| y.to_bits())).collect()
        };
        assert_eq!(bits(&back), bits(&v));
        assert!(from_json::<Vec<f64>>("{}").is_err());
    }

    #[test]
    fn a_stream_resumes_where_it_was_checkpointed() {
        let mut a = Stream::new(42);
        for _ in 0..17 {
            a.uniform();
        }
        let mut b: Stream = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        for _ in 0..50 {
            assert_eq!(a.uniform(), b.uniform());
        }
    }

    #[test]
    fn bad_bounds_are_refused_with_the_coordinate() {
        let e = Space::new(&Bounds { lower: vec![0.0, 2.0], upper: vec![1.0, 1.0] }).unwrap_err().to_string();
        assert!(e.contains("x2") && e.contains("2:1"), "{e}");
        assert!(Space::new(&Bounds { lower: vec![f64::NAN], upper: vec![1.0] }).is_err());
    }
}

/// A searcher's settings: each value's valid range, checked whenever one is set.
pub trait Settings: Serialize + for<'de> Deserialize<'de> {
    /// `Err` naming the first setting outside its range, and the range.
    fn check(&self) -> Result<(), String>;
}

/// `Err` unless `lo <= v <= hi` (`open_lo`: `lo < v`), naming the setting.
pub fn in_range(key: &str, v: f64, lo: f64, open_lo: bool, hi: f64) -> Result<(), String> {
    let above = if open_lo { v > lo } else { v >= lo };
    if above && v <= hi {
        Ok(())
    } else {
        let l = if open_lo { "(" } else { "[" };
        Err(format!("setting `{key}` must lie in {l}{lo}, {hi}], found {v}"))
    }
}

/// Set field `key` of a settings struct from `value` through its serde form
/// (numbers only), naming the known keys when `key` is not one of them; the
/// settings are left as they were when the new value is out of its range.
pub fn set_field<T: Settings>(params: &mut T, key: &str, value: f64) -> Result<(), String> {
    let mut v = serde_json::to_value(&*params).map_err(|e| e.to_string())?;
    let obj = v.as_object_mut().ok_or("settings are not a table")?;
    let Some(slot) = obj.get_mut(key) else {
        let known: Vec<&String> = obj.keys().collect();
        return Err(format!(
            "no setting `{key}`; settings: {}",
            known.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", ")
        ));
    };
    *slot = if slot.is_u64() {
        if !(value >= 0.0 && value.fract() == 0.0) {
            return Err(format!("setting `{key}` needs a whole number >= 0, found {value}"));
        }
        serde_json::json!(value as u64)
    } else {
        if !value.is_finite() {
            return Err(format!("setting `{key}` needs a finite number, found {value}"));
        }
        serde_json::json!(value)
    };
    let new: T = serde_json::from_value(v).map_err(|e| format!("setting `{key}`: {e}"))?;
    new.check()?;
    *params = new;
    Ok(())
}
