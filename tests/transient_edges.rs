//! Transient motion at the edges (issue 21), driven through the binary by every method:
//! starts on a switch and at a stop (against closed forms), a start inside a stop,
//! stiff models, and argument values that once aborted, panicked or hung the process.

use crate::common;
use common::{imita, stderr, stdout, temp_file};

const METHODS: [&str; 4] = ["stitching", "rk45", "newmark", "auto"];

fn one_mass(name: &str, link: &str, initial: &str) -> String {
    temp_file(
        name,
        &format!(
            "[model]\nname = \"edge\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n{link}\n\
             [[outputs]]\nname = \"x\"\nkind = \"displacement\"\nbody = \"m\"\naxis = \"x\"\n[initial]\n{initial}\n"
        ),
    )
}

/// `simulate` by `method` with stitching's and rk45's tolerance at 1e-10, newmark at a step of 1e-5.
fn simulate(model: &str, method: &str, t_end: &str) -> serde_json::Value {
    let dt = if method == "newmark" { "1e-5" } else { "1e-4" };
    let o =
        imita(&["simulate", model, "--method", method, "--t-end", t_end, "--dt", dt, "--tolerance", "1e-10", "--json"]);
    assert!(o.status.success(), "{method}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn stat(v: &serde_json::Value, what: &str) -> f64 {
    v["outputs"]["x"][what].as_f64().unwrap()
}

/// Newmark's error at a step of 1e-5 on motions of about 40 rad/s: (w h)^2 / 12 per radian, a few radians.
fn tolerance(method: &str) -> f64 {
    if method == "newmark" {
        1e-5
    } else {
        1e-6
    }
}

#[test]
fn a_start_on_a_switch_moving_out_takes_the_stiff_side_by_every_method() {
    // 400 N/m plus 1200 N/m beyond z = 0.01; from z = 0.01 at 0.3 m/s the stiff region's energy:
    // F = 1600 z - 12 about z_e = 0.0075, max = z_e + sqrt((v0^2 + 1600 (0.01 - z_e)^2) / 1600)
    let model = one_mass(
        "switch.toml",
        "[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = 400.0\n\
         characteristic = { kind = \"piecewise\", switch = 0.01, stiffness = [0.0, 1200.0] }",
        "displacement = { \"m.x\" = 0.01 }\nvelocity = { \"m.x\" = 0.3 }",
    );
    let ze = 12.0 / 1600.0;
    let exact = ze + ((0.09 + 1600.0 * (0.01f64 - ze).powi(2)) / 1600.0).sqrt();
    assert!((exact - 0.0154057).abs() < 1e-7);
    for m in METHODS {
        let max = stat(&simulate(&model, m, "0.5"), "max");
        assert!((max - exact).abs() <= tolerance(m) * exact, "{m}: max {max}, exact {exact}");
    }
}

#[test]
fn a_bilinear_spring_started_from_rest_position_with_a_velocity_takes_the_side_it_moves_to() {
    // switch 0: 1600 N/m for z > 0, 400 below; damping 0.8 N s/m. Moving up from z = 0, the motion
    // is the damped oscillator of 1600 N/m until it returns: max at tan(wd t) = wd / (zeta wn).
    let model = one_mass(
        "bilinear.toml",
        "[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = 400.0\ndamping = 0.8\n\
         characteristic = { kind = \"piecewise\", switch = 0.0, stiffness = [0.0, 1200.0] }",
        "velocity = { \"m.x\" = 0.3 }",
    );
    let (wn, zeta) = (40.0f64, 0.8 / 80.0);
    let wd = wn * (1.0f64 - zeta * zeta).sqrt();
    let ts = (wd / (zeta * wn)).atan() / wd;
    let exact = 0.3 / wd * (-zeta * wn * ts).exp() * (wd * ts).sin();
    assert!((exact - 0.0073838).abs() < 1e-7, "{exact}");
    // and downward, the soft side: 400 N/m, wn = 20
    let down = one_mass(
        "bilinear-down.toml",
        "[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = 400.0\ndamping = 0.8\n\
         characteristic = { kind = \"piecewise\", switch = 0.0, stiffness = [0.0, 1200.0] }",
        "velocity = { \"m.x\" = -0.3 }",
    );
    let (wn2, zeta2) = (20.0f64, 0.8 / 40.0);
    let wd2 = wn2 * (1.0f64 - zeta2 * zeta2).sqrt();
    let ts2 = (wd2 / (zeta2 * wn2)).atan() / wd2;
    let exact_min = -0.3 / wd2 * (-zeta2 * wn2 * ts2).exp() * (wd2 * ts2).sin();
    for m in METHODS {
        let up = stat(&simulate(&model, m, "0.1"), "max");
        assert!((up - exact).abs() <= tolerance(m) * exact, "{m}: max {up}, exact {exact}");
        let lo = stat(&simulate(&down, m, "0.2"), "min");
        assert!((lo - exact_min).abs() <= tolerance(m) * exact_min.abs(), "{m}: min {lo}, exact {exact_min}");
    }
}

const STOP: &str = "[[links]]\nname = \"spring\"\nbodies = [\"m\", \"ground\"]\nstiffness = 400.0\n\
    [[links]]\nname = \"stop\"\nbodies = [\"m\", \"ground\"]\n\
    characteristic = { kind = \"impact\", gap = -0.01, restitution = 0.8 }";

#[test]
fn a_start_at_a_stop_moving_into_it_takes_the_impact_at_once_by_every_method() {
    let model = one_mass("at-stop.toml", STOP, "displacement = { \"m.x\" = -0.01 }\nvelocity = { \"m.x\" = -0.5 }");
    // rebound at 0.4 m/s from x = -0.01 on 400 N/m: amplitude sqrt(0.01^2 + (0.4 / 20)^2)
    let exact = (1e-4f64 + 4e-4).sqrt();
    for m in METHODS {
        let v = simulate(&model, m, "0.2");
        assert_eq!(v["impacts"]["count"], 1, "{m}");
        assert!((v["impacts"]["list"][0]["t"].as_f64().unwrap()).abs() < 1e-15, "{m}: the impact is at t = 0");
        let (min, max) = (stat(&v, "min"), stat(&v, "max"));
        assert!(min >= -0.01 - 1e-12, "{m}: passed the stop to {min}");
        assert!((max - exact).abs() <= tolerance(m) * exact, "{m}: max {max}, exact {exact}");
    }
}

#[test]
fn a_start_inside_a_stop_is_an_error_naming_the_link_or_is_pushed_out_on_request() {
    let model = one_mass("in-stop.toml", STOP, "displacement = { \"m.x\" = -0.012 }\nvelocity = { \"m.x\" = 0.1 }");
    for m in METHODS {
        let o = imita(&["simulate", &model, "--method", m, "--t-end", "0.1", "--dt", "1e-3"]);
        assert!(!o.status.success(), "{m}: accepted a start inside the stop");
        let e = stderr(&o);
        assert!(e.contains("link stop") && e.contains("inside the stop by 2.0"), "{m}: {e}");
        let o = imita(&["simulate", &model, "--method", m, "--t-end", "0.1", "--dt", "1e-3", "--push-out", "--json"]);
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!((v["q"]["m.x"][0].as_f64().unwrap() + 0.01).abs() < 1e-15, "{m}: pushed onto the stop");
        assert!(stat(&v, "min") >= -0.01 - 1e-12, "{m}");
    }
}

#[test]
fn stiff_and_light_models_run_by_stitching_to_closed_forms() {
    // two masses joined by 1e12 N/m, the second on 1 N/m to ground, m1 started at 1 m/s:
    // the pair moves as one body of 2 kg on 1 N/m, x = (0.5 / w) sin(w t), w = sqrt(1/2)
    let stiff = temp_file(
        "stiff.toml",
        "[model]\nname = \"stiff\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m1\"\nmass = 1.0\n\
         [[bodies]]\nname = \"m2\"\nmass = 1.0\n[[links]]\nname = \"hard\"\nbodies = [\"m1\", \"m2\"]\nstiffness = 1e12\n\
         [[links]]\nname = \"soft\"\nbodies = [\"m2\", \"ground\"]\nstiffness = 1.0\n\
         [initial]\nvelocity = { \"m1.x\" = 1.0 }\n",
    );
    let o = imita(&["simulate", &stiff, "--method", "stitching", "--t-end", "1", "--dt", "1e-3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = 0.5f64.sqrt();
    let x = v["q"]["m2.x"][1000].as_f64().unwrap();
    let exact = 0.5 / w * w.sin();
    // newmark at h = 1e-6 (its phase error (w h)^2 / 12 on the soft mode is 1e-13) is the
    // tight reference on the same assembled matrices: within the fast mode's own amplitude
    // (0.5 / sqrt(2e12) = 3.5e-7) and 1e-6 of the closed form
    let o = imita(&[
        "simulate", &stiff, "--method", "newmark", "--t-end", "1", "--dt", "1e-6", "--json", "--every", "1000000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let nm: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let xn = nm["q"]["m2.x"][1].as_f64().unwrap();
    assert!((xn - exact).abs() < 1e-6 * exact + 3.5e-7, "newmark {xn} vs {exact}");
    // stitching refines the soft mode's eigenvalue link by link (the generator's own is 6e-4 off
    // at this ratio): to the same bound as newmark's tight reference
    assert!((x - exact).abs() < 1e-6 * exact + 3.5e-7, "stitching {x} vs {exact}");
    assert!((x - xn).abs() < 1e-6 * exact + 3.5e-7, "stitching {x} vs newmark {xn}");
    // 1e-6 kg on damping 1 and stiffness 1: x = v0 / (l1 - l2) (e^{l1 t} - e^{l2 t})
    let light = one_mass(
        "light.toml",
        "[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = 1.0\ndamping = 1.0",
        "velocity = { \"m.x\" = 1.0 }",
    );
    std::fs::write(&light, std::fs::read_to_string(&light).unwrap().replace("mass = 1.0", "mass = 1e-6")).unwrap();
    let o = imita(&["simulate", &light, "--method", "stitching", "--t-end", "0.002", "--dt", "1e-5", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (m, c, k) = (1e-6f64, 1.0f64, 1.0f64);
    let disc = (c * c - 4.0 * m * k).sqrt();
    let (l1, l2) = ((-c + disc) / (2.0 * m), (-c - disc) / (2.0 * m));
    for i in [1usize, 10, 100, 200] {
        let t = i as f64 * 1e-5;
        let exact = 1.0 / (l1 - l2) * ((l1 * t).exp() - (l2 * t).exp());
        let x = v["q"]["m.x"][i].as_f64().unwrap();
        assert!((x - exact).abs() <= 1e-9 * exact.abs(), "t = {t}: {x} vs {exact}");
    }
}

#[test]
fn argument_values_that_once_aborted_or_hung_get_a_message_and_a_status() {
    let model = common::example("crumbling/impact-optimum4.toml");
    let refused: [(&[&str], &str); 6] = [
        (&["--t-end", "1", "--dt", "1e-300"], "double precision cannot tell"),
        (&["--t-end", "1", "--dt", "1e-13"], "--fine-dt"),
        (&["--t-end", "1", "--dt", "1e-3", "--tolerance", "1e-30"], "tolerance"),
        (&["--t-end", "1", "--dt", "1e-3", "--tolerance", "10"], "tolerance"),
        (&["--t-end", "1", "--dt", "1e-3", "--every", "0"], "--every"),
        (&["--t-end", "1", "--dt", "1e-3", "--max-memory=-1"], "max-memory"),
    ];
    for (args, says) in refused {
        let o = imita(&[&["simulate", model.as_str()][..], args].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    // a history that would not fit in memory is refused up front, with its size
    let o = imita(&["simulate", &model, "--t-end", "1e9", "--dt", "0.001", "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("memory limit") && stderr(&o).contains("bytes"), "{}", stderr(&o));
    // random: a realization of 1e7 harmonics (it ran for ever) and a lag beyond the simulated window
    let two = common::example("random/two-mass.toml");
    let o = imita(&["random", &two, "--method", "monte-carlo", "--terms", "10000000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--terms: expected a number between 1 and 65536, found 10000000"), "{}", stderr(&o));
    let o = imita(&["random", &two, "--method", "monte-carlo", "--tau", "1e300"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("exceeds half the kept window"), "{}", stderr(&o));
    // statistics only: 2e4 s of motion keeps one sample, not 2e7
    let o = imita(&["simulate", &model, "--t-end", "200", "--dt", "0.001"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("200001 samples"), "{}", stdout(&o));
}

#[test]
fn a_long_run_reports_progress_instead_of_hanging_silently() {
    let model = common::example("crumbling/impact-optimum4.toml");
    let mut child = common::command()
        .args(["simulate", &model, "--t-end", "1e9", "--dt", "0.001"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = std::io::BufRead::read_line(&mut std::io::BufReader::new(err), &mut line);
        let _ = tx.send(line);
    });
    let line = rx.recv_timeout(std::time::Duration::from_secs(30));
    let _ = child.kill();
    let _ = child.wait();
    let line = line.expect("no progress line within 30 s");
    assert!(line.contains("simulate: t = ") && line.contains("to go"), "{line}");
}

#[test]
fn magnitudes_that_overflow_in_assembly_are_refused_with_their_key() {
    for (mass, stiffness) in [("1e308", "1.0"), ("1e-306", "1.0"), ("1.0", "1e308")] {
        let model = temp_file(
            "extreme.toml",
            &format!(
                "[model]\nname = \"x\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = {mass}\n\
                 [[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = {stiffness}\ndamping = 1.0\n"
            ),
        );
        for cmd in
            [&["eigen", model.as_str()][..], &["simulate", &model, "--t-end", "1", "--dt", "0.01"], &["random", &model]]
        {
            let o = imita(cmd);
            assert_eq!(o.status.code(), Some(2), "{cmd:?} mass {mass}: {}", stderr(&o));
            let key = if mass != "1.0" { "bodies.m.mass" } else { "links.s.stiffness" };
            assert!(stderr(&o).contains(key) && stderr(&o).contains("outside the magnitudes"), "{}", stderr(&o));
        }
    }
}

#[test]
fn a_table_law_started_on_its_breakpoint_takes_the_side_the_motion_heads_to() {
    // the same characteristic as the piecewise case, tabulated: slope 400 below z = 0.01, 1600 above
    let model = one_mass(
        "table.toml",
        "[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\n\
         characteristic = { kind = \"table\", points = [[-1.0, -400.0], [0.01, 4.0], [1.01, 1604.0]] }",
        "displacement = { \"m.x\" = 0.01 }\nvelocity = { \"m.x\" = 0.3 }",
    );
    let ze = 12.0 / 1600.0;
    let exact = ze + ((0.09 + 1600.0 * (0.01f64 - ze).powi(2)) / 1600.0).sqrt();
    for m in METHODS {
        let max = stat(&simulate(&model, m, "0.5"), "max");
        assert!((max - exact).abs() <= tolerance(m) * exact, "{m}: max {max}, exact {exact}");
    }
}

#[test]
fn a_damping_law_started_on_its_switch_velocity_agrees_across_methods() {
    // damping 0.5 N s/m below a relative velocity of 0.3 m/s, 20 N s/m beyond; started at exactly 0.3 m/s
    // and pushed on by a constant force (the acceleration decides the side): every method the same motion
    let model = one_mass(
        "damping-switch.toml",
        "[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = 400.0\n\
         damping_characteristic = { kind = \"piecewise\", switch = 0.3, damping = [0.5, 20.0] }\n\
         [[excitations]]\nname = \"push\"\nkind = \"polyharmonic\"\nbody = \"m\"\n\
         harmonics = [{ amplitude = 50.0, frequency = 0.0, phase = 0.0 }]",
        "velocity = { \"m.x\" = 0.3 }",
    );
    let reference = stat(&simulate(&model, "rk45", "0.3"), "max");
    for m in METHODS {
        let max = stat(&simulate(&model, m, "0.3"), "max");
        let tol = if m == "newmark" { 1e-4 } else { 1e-7 };
        assert!((max - reference).abs() <= tol * reference, "{m}: max {max}, rk45 {reference}");
    }
    // and the same start with the force pulling back: the soft side, a different motion
    let back = std::fs::read_to_string(&model).unwrap().replace("amplitude = 50.0", "amplitude = -50.0");
    let back = temp_file("damping-switch-back.toml", &back);
    let lo = stat(&simulate(&back, "rk45", "0.3"), "max");
    assert!((lo - reference).abs() > 1e-3 * reference, "the force's side makes no difference: {lo} vs {reference}");
    for m in METHODS {
        let max = stat(&simulate(&back, m, "0.3"), "max");
        let tol = if m == "newmark" { 1e-4 } else { 1e-7 };
        assert!((max - lo).abs() <= tol * lo, "{m}: max {max}, rk45 {lo}");
    }
}

#[test]
fn stiff_link_beside_a_soft_one_keeps_the_soft_mode_by_every_method() {
    // 1.234567e12 N/m beside 0.7 N/m: the assembled entry k_h + k_s rounds k_s by 1e-4 (3e-4 of
    // it), so a method that used the assembled matrices would shift the soft mode by that much;
    // stitching refines its eigenvalue link by link, rk45 and newmark sum the forces link by link
    let (kh, ks) = (1.234567e12f64, 0.7f64);
    let model = temp_file(
        "stiff_generic.toml",
        &format!(
            "[model]\nname = \"stiff\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m1\"\nmass = 1.0\n\
             [[bodies]]\nname = \"m2\"\nmass = 1.0\n[[links]]\nname = \"hard\"\nbodies = [\"m1\", \"m2\"]\nstiffness = {kh:e}\n\
             [[links]]\nname = \"soft\"\nbodies = [\"m2\", \"ground\"]\nstiffness = {ks}\n\
             [initial]\nvelocity = {{ \"m1.x\" = 1.0 }}\n"
        ),
    );
    // closed form with unit masses: K = [[kh, -kh], [-kh, kh + ks]], q0 = 0, v0 = (1, 0):
    // x2(t) = sum_i u1i u2i sin(w_i t) / w_i, every term formed without cancellation
    let root = (4.0 * kh * kh + ks * ks).sqrt();
    let soft = 2.0 * kh * ks / (2.0 * kh + ks + root);
    let fast = (2.0 * kh + ks + root) / 2.0;
    let x2 = |t: f64| {
        [soft, fast]
            .iter()
            .map(|&mu| {
                // eigenvector (kh, kh - mu), normalized; kh - mu for the fast mode is -(ks + root) / 2 + ...
                let second = if mu == soft { kh - mu } else { -(root - ks) / 2.0 };
                let norm2 = kh * kh + second * second;
                kh * second / norm2 * (mu.sqrt() * t).sin() / mu.sqrt()
            })
            .sum::<f64>()
    };
    let exact = x2(1.0);
    // every method keeps two samples, t = 0 and t = 1
    for (method, dt, every) in [("stitching", "1e-3", "1000"), ("rk45", "1e-3", "1000"), ("newmark", "1e-6", "1000000")]
    {
        let o =
            imita(&["simulate", &model, "--method", method, "--t-end", "1", "--dt", dt, "--json", "--every", every]);
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let x = v["q"]["m2.x"][1].as_f64().unwrap();
        assert!((x - exact).abs() < 1e-6 * exact, "{method}: {x} vs {exact}");
    }
}
