//! SVG plots of the command line (plotters): time histories, link characteristics,
//! correlation functions and the stages of a 2-D search.

use anyhow::{anyhow, Result};
use imita::core::model::{LinkDef, Model};
use imita::TransientSolution;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-12 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// A tick label that stays short at any magnitude: `0`, `2.5`, `0.013`, `1.2e5`, `-3e-7`.
pub fn tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        // four significant digits, trailing zeros dropped
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let t = format!("{v:.digits$}");
        let t = if t.contains('.') { t.trim_end_matches('0').trim_end_matches('.').to_string() } else { t };
        return t;
    }
    let t = format!("{v:.2e}");
    let (m, e) = t.split_once('e').unwrap_or((&t, "0"));
    let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
    format!("{m}e{e}")
}

/// A chart of two real axes on an SVG file.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The mesh of every plot: axis names and short tick labels ([`tick`]).
fn mesh(chart: &mut Chart<'_, '_>, x: &str, y: &str) -> Result<()> {
    chart
        .configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()
        .map_err(|e| anyhow!("{e}"))
}

/// Samples per coordinate above which a time history is drawn as its envelope
/// (the least and greatest value in each of this many time bins) instead of a line
/// through every sample, which on a long run is a solid block.
const ENVELOPE_BINS: usize = 800;

/// The coordinates against time over `[skip, t_end]` (`--skip`): a line per coordinate,
/// or on long runs its envelope per time bin, with a legend.
pub fn history(path: &str, m: &Model, sol: &TransientSolution, skip: f64) -> Result<()> {
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let first = sol.t.partition_point(|t| *t < skip);
    let (ts, qs) = (&sol.t[first..], &sol.q[first..]);
    let (y0, y1) = range(qs.iter().flat_map(|q| q.iter().copied()));
    let t0 = ts.first().copied().unwrap_or(0.0);
    let t1 = ts.last().copied().unwrap_or(1.0).max(t0 + 1e-12);
    let envelope = ts.len() > 2 * ENVELOPE_BINS;
    let caption = format!(
        "{} ({}){}",
        m.name,
        sol.method,
        if envelope { format!(": envelope of {} samples in {ENVELOPE_BINS} bins", ts.len()) } else { String::new() }
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(|e| anyhow!("{e}"))?;
    mesh(&mut chart, "t [s]", "q [m, rad]")?;
    for (i, c) in m.coordinates().iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let series = if envelope {
            // per bin: (mid time, min, max); drawn as a filled band between the two
            let bins: Vec<(f64, f64, f64)> = (0..ENVELOPE_BINS)
                .filter_map(|b| {
                    let (a, z) = (b * ts.len() / ENVELOPE_BINS, ((b + 1) * ts.len() / ENVELOPE_BINS).min(ts.len()));
                    let vals = qs[a..z].iter().map(|q| q[i]);
                    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
                    (z > a).then(|| (0.5 * (ts[a] + ts[z - 1]), lo, hi))
                })
                .collect();
            let band: Vec<(f64, f64)> =
                bins.iter().map(|b| (b.0, b.2)).chain(bins.iter().rev().map(|b| (b.0, b.1))).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(band, color.mix(0.35).filled())))
                .map_err(|e| anyhow!("{e}"))?
        } else {
            chart
                .draw_series(LineSeries::new(ts.iter().zip(qs).map(|(t, q)| (*t, q[i])), color.stroke_width(2)))
                .map_err(|e| anyhow!("{e}"))?
        };
        series.label(c.clone()).legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 20, y + 4)], color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// The elastic force (linear part plus law) of a link along its law's axis
/// against deformation, and the dissipative force against its rate.
pub fn link(path: &str, l: &LinkDef) -> Result<()> {
    let axis = l.characteristic.as_ref().or(l.damping_characteristic.as_ref()).map(|c| c.axis).unwrap_or(0);
    let curves: Vec<(&str, f64, Option<&std::sync::Arc<dyn imita::core::Link>>)> = vec![
        ("elastic force against deformation z [m]", l.stiffness[axis], l.characteristic.as_ref().map(|c| &c.law)),
        (
            "dissipative force against rate dz/dt [m/s]",
            l.damping[axis],
            l.damping_characteristic.as_ref().map(|c| &c.law),
        ),
    ];
    let root = SVGBackend::new(path, (1000, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let panels = root.split_evenly((1, 2));
    for ((title, linear, law), area) in curves.into_iter().zip(panels.iter()) {
        let bps = law.map(|f| f.breakpoints()).unwrap_or_default();
        let span = bps.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(if law.is_some() { 0.0 } else { 1.0 });
        let span = if span == 0.0 { 1.0 } else { 2.0 * span };
        let zs: Vec<f64> = (0..=400).map(|i| -span + 2.0 * span * i as f64 / 400.0).collect();
        let force = |z: f64| linear * z + law.map(|f| f.force(z)).unwrap_or(0.0);
        let (f0, f1) = range(zs.iter().map(|&z| force(z)));
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{}: {}", l.name, title), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(-span..span, f0..f1)
            .map_err(|e| anyhow!("{e}"))?;
        mesh(&mut chart, "", "F [N]")?;
        chart
            .draw_series(LineSeries::new(zs.iter().map(|&z| (z, force(z))), BLUE.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?;
        if let Some(imp) = law.and_then(|f| f.impact()) {
            let g = imp.gap;
            chart.draw_series(LineSeries::new([(g, f0), (g, f1)], RED.stroke_width(2))).map_err(|e| anyhow!("{e}"))?;
        }
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Correlation functions K_ii(tau) of every coordinate.
pub fn correlations(path: &str, m: &Model, tau: &[f64], k: &[nalgebra::DMatrix<f64>]) -> Result<()> {
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let (y0, y1) = range(k.iter().flat_map(|x| x.diagonal().iter().copied().collect::<Vec<_>>()));
    let t1 = tau.last().copied().unwrap_or(1.0).max(1e-12);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{}: correlation functions K_qq(tau)", m.name), ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t1, y0..y1)
        .map_err(|e| anyhow!("{e}"))?;
    mesh(&mut chart, "tau [s]", "K")?;
    for (i, c) in m.coordinates().iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(tau.iter().zip(k).map(|(t, x)| (*t, x[(i, i)])), color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(c.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// The stages of a 2-D search (a quarter, half, three quarters and all of its
/// series): trial points so far by series, the subregions and penalty boxes of
/// that stage, and the extremes found.
pub fn search(
    path: &str,
    bounds: &imita::core::Bounds,
    history: &[(Vec<Vec<f64>>, imita::core::Regions)],
    extremes: &[imita::core::Extreme],
) -> Result<()> {
    if bounds.lower.len() != 2 {
        return Err(super::BadArgument(format!(
            "--plot draws 2-D searches only; this one has {} dimensions",
            bounds.lower.len()
        ))
        .into());
    }
    let root = SVGBackend::new(path, (1100, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let panels = root.split_evenly((2, 2));
    let total = history.len().max(1);
    let (x0, x1, y0, y1) = (bounds.lower[0], bounds.upper[0], bounds.lower[1], bounds.upper[1]);
    for (k, panel) in panels.iter().enumerate() {
        let upto = (total * (k + 1)).div_ceil(4).min(history.len());
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("series 1..{upto} of {}", history.len()), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| anyhow!("{e}"))?;
        mesh(&mut chart, "x1", "x2")?;
        for (s, (points, _)) in history.iter().take(upto).enumerate() {
            let color = HSLColor(0.66 * (1.0 - s as f64 / total as f64), 0.8, 0.45);
            chart
                .draw_series(points.iter().map(|p| Circle::new((p[0], p[1]), 2, color.filled())))
                .map_err(|e| anyhow!("{e}"))?;
        }
        if let Some((_, regions)) = history.get(upto.saturating_sub(1)) {
            let rect = |b: &imita::core::Bounds| [(b.lower[0], b.lower[1]), (b.upper[0], b.upper[1])];
            chart
                .draw_series(regions.subregions.iter().map(|b| Rectangle::new(rect(b), BLACK.stroke_width(1))))
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .draw_series(regions.penalties.iter().map(|b| Rectangle::new(rect(b), RED.mix(0.25).filled())))
                .map_err(|e| anyhow!("{e}"))?;
        }
        if k == 3 {
            chart
                .draw_series(extremes.iter().map(|e| Cross::new((e.x[0], e.x[1]), 6, BLACK.stroke_width(2))))
                .map_err(|e| anyhow!("{e}"))?;
        }
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// A run's plots in `dir`: best F against evaluations (log scale), the MQN of
/// the best compromises as bars (which quantity binds), and 2-D projections of
/// the trial points on consecutive pairs of design variables (best points darker).
pub fn run(
    dir: &str,
    task: &imita::task::Task,
    meta: &imita::registry::RunMeta,
    rows: &[imita::registry::PointRow],
    report: &imita::task::RunReport,
) -> Result<()> {
    let e = |e: &dyn std::fmt::Display| anyhow!("{e}");
    std::fs::create_dir_all(dir)?;
    // 1. best F so far
    let mut best = f64::INFINITY;
    let curve: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let f = r.f1 + r.f2 + r.f3;
            if f < best {
                best = f;
            }
            best.is_finite().then(|| ((i + 1) as f64, best.max(1e-12)))
        })
        .collect();
    let path = format!("{dir}/objective.svg");
    let root = SVGBackend::new(&path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (lo, hi) = range(curve.iter().map(|p| p.1.log10()));
    let n = rows.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("run {}: best F against evaluations", meta.id), ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n, lo..hi)
        .map_err(|x| e(&x))?;
    mesh(&mut chart, "evaluations", "log10 F")?;
    chart
        .draw_series(LineSeries::new(curve.iter().map(|(i, f)| (*i, f.log10())), BLUE.stroke_width(2)))
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;

    // 2. MQN bars of the best compromises
    let path = format!("{dir}/compromise.svg");
    let root = SVGBackend::new(&path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let names: Vec<String> = task.minimized().iter().map(|m| m.name.clone()).collect();
    let designs = report.best.len().min(5);
    let groups = names.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption("normalized minimized quantities (MQN) of the best designs", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(60)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..groups as f64, -1.5f64..2.3)
        .map_err(|x| e(&x))?;
    chart.configure_mesh().x_labels(0).disable_x_mesh().y_desc("MQN").draw().map_err(|x| e(&x))?;
    // the quantity's name under its group of bars
    chart
        .draw_series(
            names.iter().enumerate().map(|(g, n)| {
                Text::new(n.clone(), (g as f64 + 0.3, -1.35), ("sans-serif", 14).into_font().color(&BLACK))
            }),
        )
        .map_err(|x| e(&x))?;
    for (d, b) in report.best.iter().take(designs).enumerate() {
        let color = Palette99::pick(d).to_rgba();
        let w = 0.8 / designs.max(1) as f64;
        chart
            .draw_series(names.iter().enumerate().map(|(g, n)| {
                let v = b.normalized.get(n).copied().unwrap_or(0.0).clamp(-1.5, 1.5);
                let x0 = g as f64 + 0.1 + d as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w, v)], color.filled())
            }))
            .map_err(|x| e(&x))?
            .label(format!("design {} (F = {:.4e})", d + 1, b.f))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    if designs > 0 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;

    // 3. projections on (x1, x2), (x3, x4), ...: every design variable in some panel
    // (an odd last one beside the first; a single one against log10 F)
    let m = task.variables.len();
    let mut pairs: Vec<(usize, Option<usize>)> = (0..m / 2).map(|k| (2 * k, Some(2 * k + 1))).collect();
    if m % 2 == 1 {
        pairs.push((m - 1, (m > 1).then_some(0)));
    }
    let path = format!("{dir}/projections.svg");
    let cols = pairs.len().clamp(1, 3);
    let rows_n = pairs.len().div_ceil(cols).max(1);
    let root = SVGBackend::new(&path, (420 * cols as u32, 420 * rows_n as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let top = rows.len() / 10;
    let root = root
        .titled(
            &format!(
                "run {}: trial points on pairs of design variables; red: the best {top} by F (a tenth), blue: the other {}",
                meta.id,
                rows.len() - top
            ),
            ("sans-serif", 16),
        )
        .map_err(|x| e(&x))?;
    let areas = root.split_evenly((rows_n, cols));
    let mut order: Vec<usize> = (0..rows.len()).collect();
    let total = |r: &imita::registry::PointRow| r.f1 + r.f2 + r.f3;
    order.sort_by(|a, b| total(&rows[*b]).total_cmp(&total(&rows[*a])));
    let flog = |r: &imita::registry::PointRow| total(r).max(1e-300).log10();
    let (flo, fhi) = range(rows.iter().map(flog).filter(|v| v.is_finite()));
    for ((i, j), area) in pairs.iter().zip(areas.iter()) {
        let vi = &task.variables[*i];
        let (ylo, yhi, ydesc) = match j {
            Some(j) => (task.variables[*j].min, task.variables[*j].max, task.variables[*j].name.clone()),
            None => (flo, fhi, "log10 F".to_string()),
        };
        let mut chart = ChartBuilder::on(area)
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(vi.min..vi.max, ylo..yhi)
            .map_err(|x| e(&x))?;
        mesh(&mut chart, vi.name.as_str(), ydesc.as_str())?;
        chart
            .draw_series(order.iter().enumerate().map(|(rank, &k)| {
                let good = rank + top >= rows.len();
                let style = if good { RED.filled() } else { BLUE.mix(0.25).filled() };
                let y = match j {
                    Some(j) => rows[k].x[*j],
                    None => flog(&rows[k]),
                };
                Circle::new((rows[k].x[*i], y), if good { 3 } else { 2 }, style)
            }))
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// Modelled against measured force, one dot per sample and a colour per
/// realization, with the diagonal a perfect model would lie on.
pub fn identification(
    path: &str,
    data: &[imita::identify::Realization],
    model: &dyn Fn(f64, f64) -> f64,
) -> Result<()> {
    let root = SVGBackend::new(path, (800, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let (lo, hi) = range(data.iter().flat_map(|r| r.f.iter().copied()));
    let mut chart = ChartBuilder::on(&root)
        .caption("modelled against measured link force", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, lo..hi)
        .map_err(|e| anyhow!("{e}"))?;
    chart.configure_mesh().x_desc("measured").y_desc("modelled").draw().map_err(|e| anyhow!("{e}"))?;
    chart.draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.stroke_width(1))).map_err(|e| anyhow!("{e}"))?;
    for (k, r) in data.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        // at most 4000 dots per realization
        let stride = (r.f.len() / 4000).max(1);
        chart
            .draw_series(
                (0..r.f.len())
                    .step_by(stride)
                    .map(|i| Circle::new((r.f[i], model(r.z[i], r.v[i])), 1, color.mix(0.5).filled())),
            )
            .map_err(|e| anyhow!("{e}"))?
            .label(r.name.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// A section of the criterion: F along one varied variable (the points where a pure
/// constraint is violated in red, the held design as a vertical line), or over two as a
/// heat map of log10 F (violating cells hatched darker, the design as a cross).
pub fn section(path: &str, task: &imita::task::Task, s: &imita::task::section::Section) -> Result<()> {
    let e = |e: &dyn std::fmt::Display| anyhow!("{e}");
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let caption = format!("run {}, design {}: section of F ({})", s.run, s.spec.design, task.name);
    match s.axes.as_slice() {
        [a] => {
            let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (p.at[0], p.f)).collect();
            let (x0, x1) = range(pts.iter().map(|p| p.0));
            let (y0, y1) = range(pts.iter().map(|p| p.1));
            let mut chart = ChartBuilder::on(&root)
                .caption(caption, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|x| e(&x))?;
            mesh(&mut chart, &a.name, "F")?;
            chart.draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2))).map_err(|x| e(&x))?;
            chart
                .draw_series(s.points.iter().map(|p| {
                    let c = if p.step == 1 { RED } else { BLUE };
                    Circle::new((p.at[0], p.f), 3, c.filled())
                }))
                .map_err(|x| e(&x))?;
            chart
                .draw_series(LineSeries::new([(a.design, y0), (a.design, y1)], BLACK.stroke_width(1)))
                .map_err(|x| e(&x))?;
        }
        [a, b] => {
            let n = (a.values.len(), b.values.len());
            let logs: Vec<f64> = s.points.iter().map(|p| p.f.max(1e-300).log10()).collect();
            let (lo, hi) = range(logs.iter().copied());
            let cell = |v: &[f64], k: usize| {
                let h = if v.len() > 1 { 0.5 * (v[1] - v[0]) } else { 0.5 };
                (v[k] - h, v[k] + h)
            };
            let (ax0, ax1) = (cell(&a.values, 0).0, cell(&a.values, n.0 - 1).1);
            let (bx0, bx1) = (cell(&b.values, 0).0, cell(&b.values, n.1 - 1).1);
            let mut chart = ChartBuilder::on(&root)
                .caption(format!("{caption}: log10 F"), ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(ax0..ax1, bx0..bx1)
                .map_err(|x| e(&x))?;
            mesh(&mut chart, &a.name, &b.name)?;
            chart
                .draw_series(s.points.iter().enumerate().map(|(k, p)| {
                    let (i, j) = (k / n.1, k % n.1);
                    let t = ((logs[k] - lo) / (hi - lo)).clamp(0.0, 1.0);
                    let c = if p.step == 1 {
                        RGBColor((80.0 + 60.0 * t) as u8, 0, 0)
                    } else {
                        RGBColor(
                            (255.0 * t) as u8,
                            (255.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8,
                            (255.0 * (1.0 - t)) as u8,
                        )
                    };
                    let (u0, u1) = cell(&a.values, i);
                    let (w0, w1) = cell(&b.values, j);
                    Rectangle::new([(u0, w0), (u1, w1)], c.filled())
                }))
                .map_err(|x| e(&x))?;
            chart.draw_series([Cross::new((a.design, b.design), 8, BLACK.stroke_width(2))]).map_err(|x| e(&x))?;
        }
        _ => return Err(anyhow!("a section has one or two varied variables")),
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
