//! Progress and interruption on the command line: bars on a terminal, lines in a log,
//! and the signal handler that lets a run stop after its series in progress.

/// A flag set by the first SIGINT or SIGTERM (the run in progress commits its series and
/// stops, `interrupted`); the second exits at once (status 130).
pub fn stop_on_signals() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, OnceLock};
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let installed = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                eprintln!("\nstopped at once: the series in progress is lost, every committed one is kept");
                std::process::exit(130);
            }
            eprintln!("\nstopping after the series in progress (again to stop at once)");
        });
        if let Err(e) = installed {
            eprintln!("warning: no signal handler ({e}): an interrupted run keeps its committed series only");
        }
        flag
    })
    .clone()
}

/// How often progress lines are written when standard error is not a terminal:
/// `IMITA_PROGRESS_EVERY` seconds (a log's taste), 10 by default.
pub fn progress_every() -> std::time::Duration {
    const DEFAULT: f64 = 10.0;
    let secs = match std::env::var("IMITA_PROGRESS_EVERY") {
        Err(_) => DEFAULT,
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(s) if s > 0.0 && s <= 1e6 => s,
            _ => {
                eprintln!("warning: IMITA_PROGRESS_EVERY={v}: expected seconds in (0, 1e6]; using {DEFAULT}");
                DEFAULT
            }
        },
    };
    std::time::Duration::from_secs_f64(secs)
}

/// Progress of a long analysis on standard error: a bar on a terminal, else a line every
/// [`progress_every`]. Nothing shows for runs shorter than a second (or that interval).
pub fn progress_reporter(what: &'static str, t_end: Option<f64>) -> imita::core::transient::Progress {
    use std::io::IsTerminal;
    use std::time::{Duration, Instant};
    let terminal = std::io::stderr().is_terminal();
    let every = progress_every();
    let start = Instant::now();
    let state = std::sync::Mutex::new((None::<indicatif::ProgressBar>, start));
    imita::core::transient::Progress(std::sync::Arc::new(move |fraction: f64| {
        let Ok(mut st) = state.lock() else { return };
        let elapsed = start.elapsed();
        if elapsed < Duration::from_secs(1).min(every) {
            return;
        }
        if terminal {
            let bar = st.0.get_or_insert_with(|| {
                let b = indicatif::ProgressBar::new(1000);
                b.set_style(
                    indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% eta {eta}")
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                b.set_message(what);
                b
            });
            bar.set_position((fraction * 1000.0) as u64);
        } else if st.1.elapsed() >= every {
            st.1 = Instant::now();
            let rate = fraction / elapsed.as_secs_f64();
            let eta = if rate > 0.0 { (1.0 - fraction) / rate } else { f64::INFINITY };
            let at = t_end.map(|t| format!("t = {:.6e} of {t:.6e} s, ", fraction * t)).unwrap_or_default();
            eprintln!(
                "{what}: {at}{:.2}% done, {:.0} s elapsed, about {:.0} s to go",
                100.0 * fraction,
                elapsed.as_secs_f64(),
                eta
            );
        }
    }))
}
