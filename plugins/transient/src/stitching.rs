//! `stitching`: exact solutions of each linear region, stitched at the switches.
//!
//! Between switches a piecewise-linear system is linear. With the excitation
//! harmonics carried as oscillator states, each region is the autonomous system
//! $\dot Y = M_S Y$ on $Y = (\dot q, q, 1, \cos(\omega_k t + \varphi_k), \sin(\omega_k t + \varphi_k), \dots)$:
//! the homogeneous part comes from the eigenvalues of $W$, the particular part
//! of each harmonic and of the constant offsets from the oscillator and
//! constant states. Its exact solution is
//! $Y(t_0 + h) = V e^{\Lambda h} V^{-1} Y(t_0)$ from one eigendecomposition of
//! $M_S$, computed once per linear state and reused whenever the state recurs.
//! Every switching function is then a sum of exponentials in $h$, evaluated in
//! $O(\dim)$; switching instants are found by bracketing it (and its
//! derivative, so a double crossing inside a quarter of the fastest period is
//! not missed) and Brent's method on the analytic solution.
//!
//! States whose $M_S$ is defective (a free body in a clearance: a double zero
//! eigenvalue; a harmonic at an undamped resonance), judged by the condition of
//! the eigenvectors of the *balanced* generator (so stiff but well-posed
//! states stay modal), use the matrix exponential instead: scaling and
//! squaring with Padé approximants (`imita_core::linalg::expm`), whose cost grows with
//! the logarithm of the stiffness, cached per step length.
//!
//! At the start of every segment each switching function is evaluated on the
//! exact state, not the propagator's reconstruction; one that sits on its
//! switch within rounding is decided by where the motion goes: the sign of
//! its first non-zero derivative $w^T M_S^k Y$, $k = 1, 2, \dots$ (an event now
//! if it points across, disarmed if it points back).

use std::collections::HashMap;

use imita_core::dynamics::{Contacts, Dynamics};
use imita_core::linalg::balance;
use imita_core::transient::{Recorder, Samples, TransientProblem, TransientSolution};
use imita_core::{AnalysisError, Context, Solver, Unsupported, C64};
use nalgebra::{DMatrix, DVector};

use crate::events::{
    breakpoints, brent, clock_times, fire, initial_gates, initial_segments, newton_bracketed, same_switch,
    too_many_events, watches, Watch,
};
use imita_core::linalg::expm;

/// The stitching method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stitching;

/// The augmented state layout and the pieces of every generator.
struct Layout {
    /// Degrees of freedom.
    n: usize,
    dim: usize,
    /// `(omega, phase)` of each harmonic slot.
    slots: Vec<(f64, f64)>,
    /// Generator without nonlinear laws.
    m0: DMatrix<f64>,
    /// Functionals: one row per law argument, then one per impact (oriented).
    funcs: DMatrix<f64>,
    /// `A^-1 row^T` of each law.
    push: Vec<DVector<f64>>,
    /// The harmonic slots of each forcing.
    fslots: Vec<Vec<usize>>,
}

fn c_slot(n: usize, s: usize) -> usize {
    2 * n + 1 + 2 * s
}

fn layout(d: &Dynamics) -> Layout {
    let n = d.n;
    let mut slots = Vec::new();
    for f in &d.forcings {
        slots.extend(f.harmonics.iter().map(|h| (h.frequency, h.phase)));
    }
    for g in &d.grounds {
        slots.extend(g.harmonics.iter().map(|h| (h.frequency, h.phase)));
    }
    let dim = 2 * n + 1 + 2 * slots.len();
    let sys = &d.system;
    let aib = &d.mass_inv * &sys.damping;
    let aic = &d.mass_inv * &sys.stiffness;
    let mut m0 = DMatrix::zeros(dim, dim);
    m0.view_mut((0, 0), (n, n)).copy_from(&(-aib));
    m0.view_mut((0, n), (n, n)).copy_from(&(-aic));
    for i in 0..n {
        m0[(n + i, i)] = 1.0;
    }
    let mut s = 0;
    let mut fslots = Vec::new();
    for f in &d.forcings {
        let u = &d.mass_inv * &f.pattern;
        let mut mine = Vec::new();
        for h in &f.harmonics {
            for i in 0..n {
                m0[(i, c_slot(n, s))] += u[i] * h.amplitude;
            }
            mine.push(s);
            s += 1;
        }
        fslots.push(mine);
    }
    let row_vec = |row: &[(usize, f64)]| {
        let mut r = DVector::zeros(n);
        for &(c, a) in row {
            r[c] += a;
        }
        r
    };
    let ground_rows: Vec<Vec<(usize, f64)>> = d
        .grounds
        .iter()
        .map(|g| {
            sys.elements[g.link].jacobian.iter().filter(|(a, _, _)| *a == g.axis).map(|&(_, c, v)| (c, v)).collect()
        })
        .collect();
    let mut ground_slot = Vec::new();
    for (gi, g) in d.grounds.iter().enumerate() {
        ground_slot.push(s);
        let e = &sys.elements[g.link];
        let u = &d.mass_inv * row_vec(&ground_rows[gi]);
        for h in &g.harmonics {
            for i in 0..n {
                m0[(i, c_slot(n, s))] += u[i] * e.stiffness[g.axis] * h.amplitude;
                m0[(i, c_slot(n, s) + 1)] -= u[i] * e.damping[g.axis] * h.amplitude * h.frequency;
            }
            s += 1;
        }
    }
    for (k, &(w, _)) in slots.iter().enumerate() {
        let c = c_slot(n, k);
        m0[(c, c + 1)] = -w;
        m0[(c + 1, c)] = w;
    }
    // rows: law arguments, impact gaps, release functions (filled per state), switch probes
    let nf = d.laws.len() + 2 * d.impacts.len() + d.forcings.len();
    let mut funcs = DMatrix::zeros(nf, dim);
    let mut put = |f: usize, row: &[(usize, f64)], ground: Option<usize>, on_rate: bool, sign: f64| {
        for &(c, a) in row {
            funcs[(f, if on_rate { c } else { n + c })] += sign * a;
        }
        if let Some(g) = ground {
            for (k, h) in d.grounds[g].harmonics.iter().enumerate() {
                let slot = c_slot(n, ground_slot[g] + k);
                if on_rate {
                    funcs[(f, slot + 1)] += sign * h.amplitude * h.frequency;
                } else {
                    funcs[(f, slot)] -= sign * h.amplitude;
                }
            }
        }
    };
    for (i, l) in d.laws.iter().enumerate() {
        put(i, &l.row, l.ground, l.on_rate, 1.0);
    }
    for (k, im) in d.impacts.iter().enumerate() {
        put(d.laws.len() + k, &im.row, im.ground, false, im.impact.gap.signum());
    }
    let gate0 = d.laws.len() + 2 * d.impacts.len();
    for (fi, f) in d.forcings.iter().enumerate() {
        if let Some(p) = &f.when {
            for &(i, a) in &p.rows {
                // stacked (q, v) index -> Y index (v first, then q)
                let col = if i < n { n + i } else { i - n };
                funcs[(gate0 + fi, col)] += a;
            }
            if let Some((g, rate)) = p.ground {
                for (k, h) in d.grounds[g].harmonics.iter().enumerate() {
                    let slot = c_slot(n, ground_slot[g] + k);
                    if rate {
                        funcs[(gate0 + fi, slot + 1)] += h.amplitude * h.frequency;
                    } else {
                        funcs[(gate0 + fi, slot)] -= h.amplitude;
                    }
                }
            }
        }
    }
    let push = d.laws.iter().map(|l| &d.mass_inv * row_vec(&l.row)).collect();
    Layout { n, dim, slots, m0, funcs, push, fslots }
}

/// Enforce the holding contacts in a generator: with rows `R` of the held
/// terms, `G = R A^-1 R^T`, the multipliers are `mu = G^-1 (u_g'' - R qdd_free)`,
/// linear in `Y`; the accelerations become `qdd_free + A^-1 R^T mu`, and each
/// held term's release function `sign(gap) mu` fills its functional row.
fn hold_contacts(
    d: &Dynamics,
    stuck: &[bool],
    lay: &Layout,
    nlaws: usize,
    m: &mut DMatrix<f64>,
    funcs: &mut DMatrix<f64>,
) -> Result<(), AnalysisError> {
    let held: Vec<usize> = (0..stuck.len()).filter(|&k| stuck[k]).collect();
    if held.is_empty() {
        return Ok(());
    }
    let n = d.n;
    let k = held.len();
    let mut r = DMatrix::zeros(k, n);
    let mut ug = DMatrix::zeros(k, lay.dim);
    for (i, &t) in held.iter().enumerate() {
        let im = &d.impacts[t];
        for &(c, x) in &im.row {
            r[(i, c)] += x;
        }
        if let Some(g) = im.ground {
            // the slots of that ground motion follow the forcing slots, in order
            let first: usize = d.forcings.iter().map(|f| f.harmonics.len()).sum::<usize>()
                + d.grounds[..g].iter().map(|gm| gm.harmonics.len()).sum::<usize>();
            for (h, hm) in d.grounds[g].harmonics.iter().enumerate() {
                ug[(i, c_slot(n, first + h))] -= hm.amplitude * hm.frequency * hm.frequency;
            }
        }
    }
    let ainv_rt = &d.mass_inv * r.transpose();
    let g = &r * &ainv_rt;
    let mv = m.rows(0, n).into_owned();
    let mu = g.lu().solve(&(ug - &r * &mv)).ok_or_else(|| AnalysisError::Singular {
        what: "holding contacts are redundant (R A^-1 R^T singular)".into(),
    })?;
    let new_v = mv + &ainv_rt * &mu;
    m.rows_mut(0, n).copy_from(&new_v);
    for (i, &t) in held.iter().enumerate() {
        let sign = d.impacts[t].impact.gap.signum();
        let row = nlaws + d.impacts.len() + t;
        for c in 0..lay.dim {
            funcs[(row, c)] = sign * mu[(i, c)];
        }
    }
    Ok(())
}

/// Slope and intercept of a law on segment `j` of its sorted breakpoints.
fn segment_line(law: &dyn imita_core::Link, bp: &[f64], j: usize) -> (f64, f64) {
    let x = if bp.is_empty() {
        0.0
    } else if j == 0 {
        bp[0] - 1.0f64.max(bp[0].abs())
    } else if j == bp.len() {
        bp[j - 1] + 1.0f64.max(bp[j - 1].abs())
    } else {
        0.5 * (bp[j - 1] + bp[j])
    };
    let s = law.slope(x);
    (s, law.force(x) - s * x)
}

/// The exact propagator of one linear state.
enum Propagator {
    /// `terms`: the eigenvalue indices summed, with weight 2 for one of each conjugate pair.
    Modal {
        lam: Vec<C64>,
        v: DMatrix<C64>,
        vinv: DMatrix<C64>,
        p: DMatrix<C64>,
        terms: Vec<(usize, f64)>,
        /// The generator and the functionals, for exact values and derivatives at an anchor.
        m: DMatrix<f64>,
        funcs: DMatrix<f64>,
    },
    Expm {
        m: DMatrix<f64>,
        nu: f64,
        funcs: DMatrix<f64>,
        /// `e^{M h}` by the bits of `h` (the substep, the output interval recur).
        cache: std::cell::RefCell<HashMap<u64, DMatrix<f64>>>,
    },
}

fn expm_times(
    m: &DMatrix<f64>,
    cache: &std::cell::RefCell<HashMap<u64, DMatrix<f64>>>,
    h: f64,
    y: &DVector<f64>,
) -> DVector<f64> {
    if h == 0.0 {
        return y.clone();
    }
    let mut c = cache.borrow_mut();
    if c.len() > 256 {
        c.clear();
    }
    let e = c.entry(h.to_bits()).or_insert_with(|| expm(&(m * h)));
    &*e * y
}

/// A linear state's mechanics as sums over links: the linear part's elements and the
/// state's law slopes beyond their slopes at zero.
struct RegionForms<'a> {
    d: &'a Dynamics,
    /// `(law, slope - slope at zero)` of every law.
    extra: Vec<(usize, f64)>,
}

impl RegionForms<'_> {
    /// $x^T A x$, $x^T B x$ and $x^T C x$ (no conjugation) of the state, the last two link by link.
    fn forms(&self, x: &DVector<C64>) -> (C64, C64, C64) {
        let sys = &self.d.system;
        let (mut b, mut c) = (sys.damping_form(x), sys.stiffness_form(x));
        for &(i, ds) in &self.extra {
            let l = &self.d.laws[i];
            let z: C64 = l.row.iter().map(|&(k, a)| x[k] * a).sum();
            if l.on_rate {
                b += z * z * ds;
            } else {
                c += z * z * ds;
            }
        }
        (sys.mass_form(x), b, c)
    }
}

/// Refine the eigenvalues of the mechanical modes (those whose eigenvector has no
/// constant or harmonic part) by the two-sided Rayleigh functional of
/// $Q(\lambda) = \lambda^2 A + \lambda B + C$: the root nearest $\lambda$ of
/// $\lambda^2\, x^T A x + \lambda\, x^T B x + x^T C x = 0$, where $x$ is the mode's
/// displacement part and the forms are summed link by link. A stiff link's term
/// $k (J x)^2$ is small and accurate on a soft mode (the link barely deforms), while
/// the generator's entries of size $k$ put an error of about $\varepsilon k$ on the
/// soft eigenvalue (1e12 N/m beside 1 N/m: 6e-4 of its frequency). The form is
/// stationary at the exact eigenvector, so the eigenvector's own rounding enters squared.
/// The velocity part of each refined vector is set to $\lambda x$; a conjugate
/// partner follows its term. Returns whether anything changed (corrections below 1e-12
/// of the eigenvalue are not made).
fn refine_mechanical(
    lam: &mut [C64],
    v: &mut DMatrix<C64>,
    terms: &[(usize, f64)],
    n: usize,
    f: &RegionForms<'_>,
) -> bool {
    let dim = lam.len();
    let mut changed = false;
    for &(j, w) in terms {
        let col = v.column(j);
        let mech = col.rows(0, 2 * n).norm();
        let rest = col.rows(2 * n, dim - 2 * n).norm();
        if !(mech > 0.0) || rest > 1e-10 * mech {
            continue;
        }
        let x: DVector<C64> = col.rows(n, n).into_owned();
        let (a, b, c) = f.forms(&x);
        if !(a.norm() > 0.0) {
            continue;
        }
        let old = lam[j];
        let mut new = imita_core::eigen::nearest_root(a, b, c, old);
        if old.im == 0.0 {
            new = C64::new(new.re, 0.0);
        }
        // a correction of rounding only: anything larger means the vector is not a clean mode
        if !new.re.is_finite() || !new.im.is_finite() || (new - old).norm() > 1e-2 * old.norm().max(f64::MIN_POSITIVE) {
            continue;
        }
        // below 1e-12 the generator's eigenvalue is as good (a well-scaled state): keep it and
        // spare the new inverse of the eigenvectors
        if (new - old).norm() <= 1e-12 * old.norm() {
            continue;
        }
        let partner = if w == 2.0 { (0..dim).find(|&p| p != j && lam[p] == old.conj()) } else { None };
        lam[j] = new;
        for i in 0..n {
            v[(i, j)] = new * x[i];
        }
        if let Some(p) = partner {
            lam[p] = new.conj();
            for i in 0..dim {
                v[(i, p)] = v[(i, j)].conj();
            }
        }
        changed = true;
    }
    changed
}

/// Whether the modal form of an eigendecomposition (balanced vectors and their inverse
/// `vb_inv`) keeps its rounding, eps times the vectors' condition, below 1e-6 of the motion.
/// The condition is judged on the balanced vectors: a diagonal scaling (exact, powers of
/// two) changes the unbalanced one by the stiffness ratio without costing any accuracy.
/// A state that is only badly scaled, not near-defective (a stiff link beside a soft one,
/// every eigenvalue apart), keeps the modal form up to a larger condition when its
/// eigenvalues are refined link by link (`refinable`).
fn modal_is_accurate(e: &imita_core::linalg::Eigen, vb_inv: &DMatrix<C64>, refinable: bool) -> bool {
    let dim = e.values.len();
    // largest squared moduli, one square root each: no hypot per entry
    let cond = (e.vectors.iter().map(|x| x.norm_sqr()).fold(0.0, f64::max)
        * vb_inv.iter().map(|x| x.norm_sqr()).fold(0.0, f64::max))
    .sqrt()
        * dim as f64;
    let separated = || {
        let l = &e.values;
        (0..dim).all(|i| (i + 1..dim).all(|j| (l[i] - l[j]).norm() > 1e-6 * l[i].norm().max(l[j].norm())))
    };
    cond.is_finite() && (cond < 1e6 || (refinable && cond < 1e9 && separated()))
}

/// One index of each conjugate pair (weight 2) and every real eigenvalue (weight 1);
/// falls back to all indices (weight 1) if the spectrum does not pair up exactly.
fn conjugate_terms(lam: &[C64]) -> Vec<(usize, f64)> {
    let mut used = vec![false; lam.len()];
    let mut out = Vec::new();
    for i in 0..lam.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        if lam[i].im == 0.0 {
            out.push((i, 1.0));
            continue;
        }
        let partner = (0..lam.len()).find(|&j| !used[j] && lam[j] == lam[i].conj());
        match partner {
            Some(j) => {
                used[j] = true;
                out.push((i, 2.0));
            }
            None => return (0..lam.len()).map(|k| (k, 1.0)).collect(),
        }
    }
    out
}

impl Propagator {
    /// `forms`: the state's mechanics link by link (none while a contact is held), with which
    /// the mechanical eigenvalues are refined (see [`refine_mechanical`]).
    fn build(
        mut m: DMatrix<f64>,
        funcs: DMatrix<f64>,
        lay: &Layout,
        forms: Option<&RegionForms<'_>>,
        ctx: &Context<'_>,
    ) -> Result<Propagator, AnalysisError> {
        if let Some(p) = Self::build_blocks(&m, &funcs, lay, forms, ctx)? {
            return Ok(p);
        }
        let original = m.clone();
        let d = balance(&mut m);
        let e = ctx.linalg.eigen(&m)?;
        let nu = e.values.iter().map(|l| l.im.abs()).fold(0.0, f64::max);
        let dim = lay.dim;
        if let Some(vb_inv) = e.vectors.clone().try_inverse() {
            if modal_is_accurate(&e, &vb_inv, forms.is_some()) {
                let mut lam = e.values;
                let mut v = DMatrix::from_fn(dim, dim, |i, j| e.vectors[(i, j)] * d[i]);
                let mut vinv = DMatrix::from_fn(dim, dim, |j, i| vb_inv[(j, i)] / d[i]);
                let terms = conjugate_terms(&lam);
                if let Some(f) = forms {
                    if refine_mechanical(&mut lam, &mut v, &terms, lay.n, f) {
                        let vb = DMatrix::from_fn(dim, dim, |i, j| v[(i, j)] / d[i]);
                        match vb.try_inverse() {
                            Some(inv) => vinv = DMatrix::from_fn(dim, dim, |j, i| inv[(j, i)] / d[i]),
                            None => return Ok(Propagator::Expm { m: original, nu, funcs, cache: Default::default() }),
                        }
                    }
                }
                let p = funcs.map(|x| C64::new(x, 0.0)) * &v;
                return Ok(Propagator::Modal { lam, v, vinv, p, terms, m: original, funcs });
            }
        }
        Ok(Propagator::Expm { m: original, nu, funcs, cache: Default::default() })
    }

    /// The modal propagator from the generator's block-triangular form
    /// $\begin{bmatrix} A & B \\ 0 & S \end{bmatrix}$: the mechanical block $A$ (order 2n)
    /// is decomposed alone, and the eigenpairs of $S$ (the constant, eigenvalue 0, and each
    /// harmonic's rotation, $\pm i\omega$, all known exactly) get their mechanical parts
    /// $x = -(A - \mu I)^{-1} B s$ through $A$'s own modes. Half the work of decomposing the
    /// whole generator when the excitation has as many harmonics as the model has bodies, and
    /// exact excitation frequencies. `None` (the caller decomposes the whole generator) when
    /// $A$'s eigenvectors are ill-conditioned or an excitation frequency meets a mode (resonance).
    fn build_blocks(
        m: &DMatrix<f64>,
        funcs: &DMatrix<f64>,
        lay: &Layout,
        forms: Option<&RegionForms<'_>>,
        ctx: &Context<'_>,
    ) -> Result<Option<Propagator>, AnalysisError> {
        let (dim, n2) = (lay.dim, 2 * lay.n);
        let r = dim - n2;
        if n2 == 0 || (n2..dim).any(|i| (0..n2).any(|j| m[(i, j)] != 0.0)) {
            return Ok(None);
        }
        // S: the constant's zero row, then one exact rotation per harmonic slot
        let mut mus = vec![C64::new(0.0, 0.0)];
        for (k, &(w, _)) in lay.slots.iter().enumerate() {
            let c = n2 + 1 + 2 * k;
            if m[(c, c + 1)] != -w || m[(c + 1, c)] != w || m[(c, c)] != 0.0 || m[(c + 1, c + 1)] != 0.0 {
                return Ok(None);
            }
            mus.push(C64::new(0.0, w));
            mus.push(C64::new(0.0, -w));
        }
        let mut a = m.view((0, 0), (n2, n2)).into_owned();
        let d = balance(&mut a);
        let e = ctx.linalg.eigen(&a)?;
        let Some(vb_inv) = e.vectors.clone().try_inverse() else { return Ok(None) };
        if !modal_is_accurate(&e, &vb_inv, forms.is_some()) {
            return Ok(None);
        }
        let mut lam_m = e.values.clone();
        let mut v_m = DMatrix::from_fn(n2, n2, |i, j| e.vectors[(i, j)] * d[i]);
        let mut vinv_m = DMatrix::from_fn(n2, n2, |j, i| vb_inv[(j, i)] / d[i]);
        let terms_m = conjugate_terms(&lam_m);
        if let Some(f) = forms {
            if refine_mechanical(&mut lam_m, &mut v_m, &terms_m, lay.n, f) {
                let vb = DMatrix::from_fn(n2, n2, |i, j| v_m[(i, j)] / d[i]);
                let Some(inv) = vb.try_inverse() else { return Ok(None) };
                vinv_m = DMatrix::from_fn(n2, n2, |j, i| inv[(j, i)] / d[i]);
            }
        }
        // an excitation frequency (or the constant) on a mode: resonance, secular terms
        let scale = lam_m.iter().map(|l| l.norm()).fold(0.0, f64::max);
        for mu in &mus {
            if lam_m.iter().any(|l| (l - mu).norm() <= 1e-8 * (l.norm().max(mu.norm())).max(1e-8 * scale)) {
                return Ok(None);
            }
        }
        // S's eigenvectors: e_0 for the constant, (1, -i) and (1, i) for +-i w on each slot pair,
        // and the rows of their inverse: 1 and (1, i) / 2, (1, -i) / 2
        let one = C64::new(1.0, 0.0);
        let im = C64::new(0.0, 1.0);
        let mut vs = DMatrix::<C64>::zeros(r, r);
        let mut vs_inv = DMatrix::<C64>::zeros(r, r);
        vs[(0, 0)] = one;
        vs_inv[(0, 0)] = one;
        for k in 0..lay.slots.len() {
            let c = 1 + 2 * k;
            vs[(c, c)] = one;
            vs[(c + 1, c)] = -im;
            vs[(c, c + 1)] = one;
            vs[(c + 1, c + 1)] = im;
            vs_inv[(c, c)] = one * 0.5;
            vs_inv[(c, c + 1)] = im * 0.5;
            vs_inv[(c + 1, c)] = one * 0.5;
            vs_inv[(c + 1, c + 1)] = -im * 0.5;
        }
        // mechanical parts X = -(A - mu I)^-1 B s = V (mu - Lambda)^-1 V^-1 B s
        let bc = m.view((0, n2), (n2, r)).map(|x| C64::new(x, 0.0));
        let g = &vinv_m * (&bc * &vs);
        let mut y = g.clone();
        for (k, mu) in mus.iter().enumerate() {
            for j in 0..n2 {
                y[(j, k)] = g[(j, k)] / (mu - lam_m[j]);
            }
        }
        let x = &v_m * &y;
        let mut v = DMatrix::<C64>::zeros(dim, dim);
        v.view_mut((0, 0), (n2, n2)).copy_from(&v_m);
        v.view_mut((0, n2), (n2, r)).copy_from(&x);
        v.view_mut((n2, n2), (r, r)).copy_from(&vs);
        let mut vinv = DMatrix::<C64>::zeros(dim, dim);
        vinv.view_mut((0, 0), (n2, n2)).copy_from(&vinv_m);
        vinv.view_mut((0, n2), (n2, r)).copy_from(&(-(&y * &vs_inv)));
        vinv.view_mut((n2, n2), (r, r)).copy_from(&vs_inv);
        let lam: Vec<C64> = lam_m.into_iter().chain(mus).collect();
        let terms = conjugate_terms(&lam);
        let p = funcs.map(|x| C64::new(x, 0.0)) * &v;
        Ok(Some(Propagator::Modal { lam, v, vinv, p, terms, m: m.clone(), funcs: funcs.clone() }))
    }

    fn generator(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        match self {
            Propagator::Modal { m, funcs, .. } | Propagator::Expm { m, funcs, .. } => (m, funcs),
        }
    }

    /// The fastest angular frequency that functionals `fs` see from the anchor of `seg`:
    /// modes whose share of every watched functional is below 1e-10 of its largest
    /// are left out (a stiff link's mode that no watched deformation feels sets no substep).
    fn watched_nu(&self, seg: &Segment<'_>, fs: &[usize]) -> f64 {
        match self {
            Propagator::Expm { nu, .. } => *nu,
            Propagator::Modal { lam, terms, .. } => {
                let dim = lam.len();
                let mut out = 0.0f64;
                for &f in fs {
                    // squared moduli: no square roots in a loop run once per segment and watch
                    let c2 = |j: usize| seg.cre[f * dim + j].powi(2) + seg.cim[f * dim + j].powi(2);
                    let big = terms.iter().map(|&(j, _)| c2(j)).fold(0.0, f64::max);
                    for &(j, _) in terms {
                        if c2(j) > 1e-20 * big {
                            out = out.max(lam[j].im.abs());
                        }
                    }
                }
                out
            }
        }
    }
}

/// A stretch of motion in one state from an anchor `Y0`.
///
/// For the modal propagator, the coefficients of every functional,
/// `c_fj = (w_f^T V)_j (V^-1 Y0)_j`, are kept as flat real and imaginary parts,
/// so that a functional costs `O(dim)` at any `h`.
struct Segment<'a> {
    prop: &'a Propagator,
    y0: DVector<f64>,
    a: DVector<C64>,
    cre: Vec<f64>,
    cim: Vec<f64>,
    /// Expm only: states already propagated, `(h, y(h))` in increasing `h` from `(0, y0)`.
    /// A new `y(h)` starts from the nearest one below `h`, so the cost of a sample does
    /// not grow with the segment's length (a long segment would make the run quadratic).
    known: std::cell::RefCell<Vec<(f64, DVector<f64>)>>,
    /// Modal only: the weighted exponentials `w_j e^{lambda_j h}` of the substeps and of the samples.
    steps: std::cell::RefCell<Powers>,
    samples: std::cell::RefCell<Powers>,
}

/// `w_j e^{lambda_j h}` for every summed term, advanced by one complex product per
/// term when `h` moves by the same increment as last time (substeps and output samples
/// are evenly spaced), instead of an exponential and a sine and cosine each.
#[derive(Default)]
struct Powers {
    h: f64,
    e: Vec<(f64, f64)>,
    dh: f64,
    step: Vec<(f64, f64)>,
    fresh: usize,
}

impl Powers {
    fn at(&mut self, lam: &[C64], terms: &[(usize, f64)], h: f64) -> &[(f64, f64)] {
        let dh = h - self.h;
        let same = !self.e.is_empty() && dh > 0.0 && (dh - self.dh).abs() <= 1e-13 * dh && self.fresh < 256;
        if same {
            for (e, s) in self.e.iter_mut().zip(&self.step) {
                *e = (e.0 * s.0 - e.1 * s.1, e.0 * s.1 + e.1 * s.0);
            }
            self.fresh += 1;
        } else {
            if !self.e.is_empty() && dh > 0.0 {
                self.dh = dh;
                self.step = terms
                    .iter()
                    .map(|&(j, _)| {
                        let m = (lam[j].re * dh).exp();
                        let (sn, cs) = (lam[j].im * dh).sin_cos();
                        (m * cs, m * sn)
                    })
                    .collect();
            }
            self.e = terms
                .iter()
                .map(|&(j, w)| {
                    let m = (lam[j].re * h).exp() * w;
                    let (sn, cs) = (lam[j].im * h).sin_cos();
                    (m * cs, m * sn)
                })
                .collect();
            self.fresh = 0;
        }
        // the increment actually taken (the products advance by the cached one)
        self.h = if same { self.h + self.dh } else { h };
        &self.e
    }
}

impl<'a> Segment<'a> {
    fn new(prop: &'a Propagator, y0: DVector<f64>) -> Self {
        match prop {
            Propagator::Modal { vinv, p, .. } => {
                let a = vinv * y0.map(|x| C64::new(x, 0.0));
                let (nf, dim) = (p.nrows(), p.ncols());
                let mut cre = vec![0.0; nf * dim];
                let mut cim = vec![0.0; nf * dim];
                for f in 0..nf {
                    for j in 0..dim {
                        let c = p[(f, j)] * a[j];
                        cre[f * dim + j] = c.re;
                        cim[f * dim + j] = c.im;
                    }
                }
                Segment {
                    prop,
                    y0,
                    a,
                    cre,
                    cim,
                    known: Default::default(),
                    steps: Default::default(),
                    samples: Default::default(),
                }
            }
            Propagator::Expm { .. } => {
                let known = std::cell::RefCell::new(vec![(0.0, y0.clone())]);
                Segment {
                    prop,
                    y0,
                    a: DVector::zeros(0),
                    cre: vec![],
                    cim: vec![],
                    known,
                    steps: Default::default(),
                    samples: Default::default(),
                }
            }
        }
    }

    fn y(&self, h: f64) -> DVector<f64> {
        match self.prop {
            Propagator::Modal { lam, v, terms, .. } => {
                let dim = lam.len();
                let mut out = DVector::zeros(dim);
                let mut pw = self.samples.borrow_mut();
                let e = pw.at(lam, terms, h);
                for (&(j, _), &(er, ei)) in terms.iter().zip(e) {
                    let z = C64::new(er, ei) * self.a[j];
                    for i in 0..dim {
                        let vij = v[(i, j)];
                        out[i] += vij.re * z.re - vij.im * z.im;
                    }
                }
                out
            }
            Propagator::Expm { m, cache, .. } => {
                if h <= 0.0 {
                    return expm_times(m, cache, h, &self.y0);
                }
                let mut known = self.known.borrow_mut();
                let k = known.partition_point(|(hk, _)| *hk <= h).saturating_sub(1);
                let (hk, yk) = &known[k];
                let y = expm_times(m, cache, h - hk, yk);
                if k + 1 == known.len() {
                    known.push((h, y.clone()));
                }
                y
            }
        }
    }

    /// Value and rate of functional `f` at `h`.
    fn functional(&self, f: usize, h: f64) -> (f64, f64) {
        match self.prop {
            Propagator::Modal { lam, terms, .. } => {
                let dim = lam.len();
                let (cr, ci) = (&self.cre[f * dim..(f + 1) * dim], &self.cim[f * dim..(f + 1) * dim]);
                let (mut val, mut rate) = (0.0, 0.0);
                for &(j, w) in terms {
                    let m = (lam[j].re * h).exp() * w;
                    let (sn, cs) = (lam[j].im * h).sin_cos();
                    let (er, ei) = (m * cs, m * sn);
                    let zr = cr[j] * er - ci[j] * ei;
                    let zi = cr[j] * ei + ci[j] * er;
                    val += zr;
                    rate += zr * lam[j].re - zi * lam[j].im;
                }
                (val, rate)
            }
            Propagator::Expm { m, funcs, .. } => {
                let y = self.y(h);
                let yd = m * &y;
                ((funcs.row(f) * &y)[0], (funcs.row(f) * yd)[0])
            }
        }
    }

    /// Values and rates of every functional at `h`.
    fn functionals(&self, h: f64, lay: &Layout) -> (DVector<f64>, DVector<f64>) {
        match self.prop {
            Propagator::Modal { lam, terms, .. } => {
                let dim = lam.len();
                let nf = lay.funcs.nrows();
                let mut pw = self.steps.borrow_mut();
                let e: Vec<(usize, f64, f64, f64, f64)> = terms
                    .iter()
                    .zip(pw.at(lam, terms, h))
                    .map(|(&(j, _), &(er, ei))| (j, er, ei, lam[j].re, lam[j].im))
                    .collect();
                let mut vals = DVector::zeros(nf);
                let mut rates = DVector::zeros(nf);
                for f in 0..nf {
                    let (cr, ci) = (&self.cre[f * dim..(f + 1) * dim], &self.cim[f * dim..(f + 1) * dim]);
                    let (mut val, mut rate) = (0.0, 0.0);
                    for &(j, er, ei, lr, li) in &e {
                        let zr = cr[j] * er - ci[j] * ei;
                        let zi = cr[j] * ei + ci[j] * er;
                        val += zr;
                        rate += zr * lr - zi * li;
                    }
                    vals[f] = val;
                    rates[f] = rate;
                }
                (vals, rates)
            }
            Propagator::Expm { m, funcs, .. } => {
                let y = self.y(h);
                let yd = m * &y;
                (funcs * y, funcs * yd)
            }
        }
    }
}

/// The functional index and orientation of a watch: `(f, sign, offset)`, value = sign * w_f Y - offset.
fn watch_functional(w: Watch, bps: &[Vec<f64>], nlaws: usize, gaps: &[f64], d: &Dynamics) -> (usize, f64, f64) {
    match w {
        Watch::Gate { forcing, turn_on } => {
            let p = d.forcings[forcing].when.as_ref().expect("gate watch has a probe");
            let sign = if p.above == turn_on { 1.0 } else { -1.0 };
            (nlaws + 2 * gaps.len() + forcing, sign, sign * p.level)
        }
        Watch::Clock { .. } => unreachable!("clock times bound the horizon instead"),
        Watch::Breakpoint { law, index, up } => {
            let b = bps[law][index];
            if up {
                (law, 1.0, b)
            } else {
                (law, -1.0, -b)
            }
        }
        Watch::Impact { term } => (nlaws + term, 1.0, gaps[term]),
        Watch::Release { term } => (nlaws + gaps.len() + term, 1.0, 0.0),
    }
}

fn watch_value(
    w: Watch,
    vals: &DVector<f64>,
    rates: &DVector<f64>,
    bps: &[Vec<f64>],
    nlaws: usize,
    gaps: &[f64],
    d: &Dynamics,
) -> (f64, f64) {
    match w {
        Watch::Gate { .. } => {
            let (f, sign, off) = watch_functional(w, bps, nlaws, gaps, d);
            (sign * vals[f] - off, sign * rates[f])
        }
        Watch::Clock { .. } => unreachable!("clock times bound the horizon instead"),
        Watch::Breakpoint { law, index, up } => {
            let b = bps[law][index];
            if up {
                (vals[law] - b, rates[law])
            } else {
                (b - vals[law], -rates[law])
            }
        }
        Watch::Impact { term } => (vals[nlaws + term] - gaps[term], rates[nlaws + term]),
        Watch::Release { term } => (vals[nlaws + gaps.len() + term], rates[nlaws + gaps.len() + term]),
    }
}

impl Solver<TransientProblem> for Stitching {
    fn name(&self) -> &'static str {
        "stitching"
    }

    fn supports(&self, p: &TransientProblem) -> Result<(), Unsupported> {
        if let Some(f) = p.dynamics.forcings.iter().find(|f| f.sampled.is_some()) {
            return Err(Unsupported(format!(
                "excitation {}: a sampled signal has no closed-form propagation (use rk45 or newmark)",
                f.name
            )));
        }
        for l in &p.dynamics.laws {
            if !l.law.is_piecewise_linear() {
                return Err(Unsupported(format!(
                    "link {}: law `{}` is not piecewise linear (use rk45 or newmark)",
                    p.model.links[l.link].name,
                    l.law.kind()
                )));
            }
        }
        // each linear state keeps a few dense matrices of the augmented order
        let d = &p.dynamics;
        let harmonics: usize = d.forcings.iter().map(|f| f.harmonics.len()).sum::<usize>()
            + d.grounds.iter().map(|g| g.harmonics.len()).sum::<usize>();
        let dim = 2.0 * d.n as f64 + 1.0 + 2.0 * harmonics as f64;
        let bytes = 8.0 * 8.0 * dim * dim;
        if bytes > p.settings.max_memory {
            return Err(Unsupported(format!(
                "the augmented generator of order {dim} ({harmonics} harmonics as states) would take {bytes:.3e} bytes, \
                 above the memory limit of {:.3e} (use rk45, or fewer harmonics)",
                p.settings.max_memory
            )));
        }
        Ok(())
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Exact
    }

    fn solve(&self, p: &TransientProblem, ctx: &Context<'_>) -> Result<TransientSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let d = &p.dynamics;
        let s = &p.settings;
        let n = d.n;
        let lay = layout(d);
        let bps = breakpoints(d);
        let mut contacts = Contacts::new(d, s.seed);
        let nlaws = d.laws.len();
        let samples = Samples::of(s);
        let mut sol = Recorder::new(p, self.name())?;
        let (q0, v0) = crate::events::start(p, &mut contacts, &mut sol.impacts)?;
        let mut y = DVector::zeros(lay.dim);
        y.rows_mut(0, n).copy_from(&v0);
        y.rows_mut(n, n).copy_from(&q0);
        y[2 * n] = 1.0;
        for (k, &(_, ph)) in lay.slots.iter().enumerate() {
            y[c_slot(n, k)] = ph.cos();
            y[c_slot(n, k) + 1] = ph.sin();
        }
        let mut segs = initial_segments(d, &bps, 0.0, &q0, &v0);
        let mut gates = initial_gates(d, 0.0, &q0, &v0);
        let mut cache: HashMap<Vec<usize>, Propagator> = HashMap::new();
        let mut next_sample = 0;
        let mut t0 = 0.0;
        let mut fired: Option<Watch> = None;
        let mut events = 0usize;
        let emit = |sol: &mut Recorder<'_>, t: f64, yy: &DVector<f64>| {
            sol.push(t, yy.rows(n, n).into_owned(), yy.rows(0, n).into_owned())
        };
        'segments: loop {
            let gaps = contacts.offset.clone();
            let on: Vec<bool> = (0..d.forcings.len())
                .map(|f| gates[f] && d.forcings[f].window.is_none_or(|(a, b)| t0 >= a && t0 < b))
                .collect();
            let key: Vec<usize> = segs
                .iter()
                .copied()
                .chain(contacts.stuck.iter().map(|&b| b as usize))
                .chain(on.iter().map(|&b| b as usize))
                .collect();
            if !cache.contains_key(&key) {
                let mut m = lay.m0.clone();
                for (f, slots) in lay.fslots.iter().enumerate() {
                    if !on[f] {
                        for &sl in slots {
                            for r in 0..n {
                                m[(r, c_slot(n, sl))] = 0.0;
                            }
                        }
                    }
                }
                for (i, l) in d.laws.iter().enumerate() {
                    let (sigma, kappa) = segment_line(l.law.as_ref(), &bps[i], segs[i]);
                    let ds = sigma - l.slope0;
                    for r in 0..n {
                        let u = lay.push[i][r];
                        if u == 0.0 {
                            continue;
                        }
                        for c in 0..lay.dim {
                            m[(r, c)] -= u * ds * lay.funcs[(i, c)];
                        }
                        m[(r, 2 * n)] -= u * kappa;
                    }
                }
                let mut funcs = lay.funcs.clone();
                hold_contacts(d, &contacts.stuck, &lay, nlaws, &mut m, &mut funcs)?;
                let forms = (!contacts.stuck.iter().any(|&b| b)).then(|| RegionForms {
                    d,
                    extra: (0..nlaws)
                        .map(|i| (i, segment_line(d.laws[i].law.as_ref(), &bps[i], segs[i]).0 - d.laws[i].slope0))
                        .collect(),
                });
                cache.insert(key.clone(), Propagator::build(m, funcs, &lay, forms.as_ref(), ctx)?);
            }
            let prop = &cache[&key];
            let ws: Vec<Watch> = watches(d, &bps, &segs, &contacts.stuck, &gates, t0)
                .into_iter()
                .filter(|w| !matches!(w, Watch::Clock { .. }))
                .collect();
            // a window opening or closing ends the segment: the generator changes there
            let clock = clock_times(d, t0).first().copied().filter(|&c| c < s.t_end);
            let horizon = clock.unwrap_or(s.t_end) - t0;
            let mut seg = Segment::new(prop, y.clone());
            let mut anchor = 0.0; // segment time of the current anchor, relative to t0
            let wf: Vec<(usize, f64, f64)> = ws.iter().map(|&w| watch_functional(w, &bps, nlaws, &gaps, d)).collect();
            // substeps: a quarter of the fastest period the watched functions see (none: one step);
            // the first after an event is short, so a quick return across the same switch is seen
            // (a defective state's solution has polynomial parts that no period bounds: there the
            // output interval bounds the substep too)
            let nu = prop.watched_nu(&seg, &wf.iter().map(|x| x.0).collect::<Vec<_>>());
            let quarter = if ws.is_empty() {
                horizon
            } else if nu > 0.0 {
                std::f64::consts::FRAC_PI_4 / nu
            } else {
                horizon / 64.0
            };
            let cap = if matches!(prop, Propagator::Expm { .. }) { s.dt } else { f64::INFINITY };
            let hsub = quarter.min(cap).min(horizon.max(0.0));
            // every watch on the exact state: value, rate, and (on its switch) where it heads
            let (gen, fmat) = prop.generator();
            let gy = gen * &y;
            let exact = |f: usize, sign: f64, off: f64| -> (f64, f64, f64) {
                let (mut val, mut rate, mut scale) = (0.0, 0.0, off.abs());
                for c in 0..lay.dim {
                    let w = fmat[(f, c)];
                    if w != 0.0 {
                        val += w * y[c];
                        rate += w * gy[c];
                        scale += (w * y[c]).abs();
                    }
                }
                (sign * val - off, sign * rate, scale)
            };
            let heading = |f: usize, sign: f64| -> f64 {
                let (mut yk, mut mag) = (y.clone(), y.abs());
                let absgen = gen.abs();
                for _ in 0..=lay.dim {
                    yk = gen * &yk;
                    mag = &absgen * &mag;
                    let dk = sign * (fmat.row(f) * &yk)[0];
                    let floor = 1e-10 * (fmat.row(f).abs() * &mag)[0];
                    if dk.abs() > floor && dk.is_finite() {
                        return dk.signum();
                    }
                }
                0.0
            };
            let mut armed = Vec::with_capacity(ws.len());
            let mut ga: Vec<(f64, f64)> = Vec::with_capacity(ws.len());
            for (wi, &w) in ws.iter().enumerate() {
                let (f, sign, off) = wf[wi];
                let (val, rate, scale) = exact(f, sign, off);
                if fired.is_some_and(|fw| same_switch(w, fw)) {
                    // the twin of the switch that just fired: at zero, heading away
                    armed.push(false);
                    ga.push((val.min(0.0), rate));
                } else if val.abs() <= 1e-11 * scale {
                    // on its switch: across now if the motion points across, else disarmed
                    let to = heading(f, sign);
                    armed.push(to > 0.0);
                    ga.push((if to > 0.0 { 0.0 } else { val.min(0.0) }, rate));
                } else {
                    armed.push(true);
                    ga.push((val, rate));
                }
            }
            let mut h = 0.0;
            let mut substeps = 0usize;
            if next_sample < samples.len() && samples.at(next_sample) <= t0 {
                emit(&mut sol, samples.at(next_sample), &y);
                next_sample += 1;
            }
            loop {
                if h >= horizon {
                    y = seg.y(h - anchor);
                    if let Some(c) = clock {
                        t0 = c;
                        fired = None;
                        continue 'segments;
                    }
                    break 'segments;
                }
                let step = if substeps == 0 && fired.is_some() { hsub / 16.0 } else { hsub };
                let hb = (h + step.max(1e-300)).min(horizon);
                let (vb, rb) = seg.functionals(hb - anchor, &lay);
                let mut first: Option<(f64, usize)> = None;
                for (wi, &w) in ws.iter().enumerate() {
                    let gb = watch_value(w, &vb, &rb, &bps, nlaws, &gaps, d);
                    let (g_a, gd_a) = ga[wi];
                    let (wf, wsign, woff) = wf[wi];
                    let value = |x: f64| {
                        let (fv, fr) = seg.functional(wf, x - anchor);
                        (wsign * fv - woff, wsign * fr)
                    };
                    let tol = 1e-15 * (t0 + hb).max(1e-300);
                    let mut root = None;
                    if !armed[wi] {
                        if gb.0 < 0.0 {
                            armed[wi] = true;
                        } else if gd_a < 0.0 && gb.1 > 0.0 {
                            // it left and came back within this substep: a minimum inside
                            let hstar = brent(|x| value(x).1, h, hb, gd_a, gb.1, tol);
                            let gstar = value(hstar).0;
                            if gstar < 0.0 {
                                armed[wi] = true;
                                root = Some(newton_bracketed(value, hstar, hb, gstar, gb.0, tol));
                            }
                        }
                    } else if g_a >= 0.0 {
                        // already across (or on it, heading across) at the start of a segment: an event now
                        root = Some(h);
                    } else if gb.0 >= 0.0 {
                        root = Some(newton_bracketed(value, h, hb, g_a, gb.0, tol));
                    } else if gd_a > 0.0 && gb.1 < 0.0 {
                        let hstar = brent(|x| value(x).1, h, hb, gd_a, gb.1, tol);
                        let gstar = value(hstar).0;
                        if gstar >= 0.0 {
                            root = Some(newton_bracketed(value, h, hstar, g_a, gstar, tol));
                        }
                    }
                    if let Some(r) = root {
                        if first.is_none_or(|(f, _)| r < f) {
                            first = Some((r, wi));
                        }
                    }
                    ga[wi] = gb;
                }
                let h_stop = first.map(|(r, _)| r).unwrap_or(hb);
                while next_sample < samples.len()
                    && samples.at(next_sample) <= t0 + h_stop + 1e-12 * (t0 + h_stop).abs()
                {
                    let yy = seg.y(samples.at(next_sample) - t0 - anchor);
                    emit(&mut sol, samples.at(next_sample), &yy);
                    next_sample += 1;
                }
                if let Some((he, wi)) = first {
                    events += 1;
                    if events > s.max_events {
                        return Err(too_many_events(s.max_events, t0 + he));
                    }
                    let mut ye = if he == 0.0 { y.clone() } else { seg.y(he - anchor) };
                    let te = t0 + he;
                    let q = ye.rows(n, n).into_owned();
                    let mut v = ye.rows(0, n).into_owned();
                    fire(p, &mut contacts, &mut sol, &mut segs, &mut gates, ws[wi], te, &q, &mut v);
                    ye.rows_mut(0, n).copy_from(&v);
                    fired = Some(ws[wi]);
                    y = ye;
                    t0 = te;
                    continue 'segments;
                }
                h = hb;
                substeps += 1;
                if substeps % 64 == 0 {
                    // re-anchor so that long event-free stretches keep full precision
                    let yy = seg.y(h - anchor);
                    seg = Segment::new(prop, yy);
                    anchor = h;
                }
            }
        }
        while next_sample < samples.len() {
            emit(&mut sol, samples.at(next_sample), &y);
            next_sample += 1;
        }
        Ok(sol.finish())
    }
}
