//! Dynamic plugins through the binary: the example shared library adds a real
//! method that agrees with the built-in one; bad plugins are refused or
//! contained, never crash the host.

use crate::common;
use common::{command, example, fresh_dir, imita, plugin, stderr, stdout};

fn dispersion(args: &[&str]) -> Vec<f64> {
    let o = imita(args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["dispersion"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect()
}

#[test]
fn methods_json_shows_a_loaded_plugin_with_its_path_as_origin() {
    let lib = plugin("imita-example-dylib");
    let o = imita(&["--plugin", &lib, "methods", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = v["methods"].as_array().unwrap().iter().find(|m| m["name"] == "modal-lyapunov").expect("listed");
    assert_eq!(m["kind"], "random");
    assert_eq!(m["origin"], lib.as_str());
    // the crates the plugin links (imita-random) are not registered a second time
    assert_eq!(v["methods"].as_array().unwrap().iter().filter(|m| m["name"] == "lyapunov").count(), 1);
}

#[test]
fn the_example_plugin_method_agrees_with_bartels_stewart() {
    let lib = plugin("imita-example-dylib");
    let model = example("random/two-mass.toml");
    let want = dispersion(&["random", &model, "--method", "lyapunov", "--json"]);
    let got = dispersion(&["--plugin", &lib, "random", &model, "--method", "modal-lyapunov", "--json"]);
    for (a, b) in got.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-10 * b.abs(), "{a} vs {b}");
    }
}

#[test]
fn plugins_are_found_in_the_directories_of_imita_plugin_path() {
    let dir = fresh_dir("plugin-path");
    let lib = plugin("imita-example-dylib");
    let copy = dir.join(std::path::Path::new(&lib).file_name().unwrap());
    std::fs::copy(&lib, &copy).unwrap();
    let o = command().env("IMITA_PLUGIN_PATH", &dir).args(["methods", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains(&copy.display().to_string()), "{}", stdout(&o));
}

#[test]
fn a_plugin_built_against_another_core_version_is_refused_showing_both_sides() {
    let o = imita(&["--plugin", &plugin("imita-plugin-wrong-version"), "methods"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("imita-core version mismatch"), "{err}");
    assert!(
        err.contains("plugin has 0.0.0-wrong") && err.contains(&format!("host has {}", env!("CARGO_PKG_VERSION"))),
        "{err}"
    );
}

/// `command --OPTION panicking` with the panicking fixture loaded is a failed
/// analysis (exit 1, not an abort by signal) whose message has `want`, and
/// `command --OPTION healthy` runs.
fn a_panic_is_an_error(command: &str, option: &str, panicking: &str, healthy: &str, want: &str) {
    let lib = plugin("imita-plugin-panicking");
    let model = example("random/two-mass.toml");
    let o = imita(&["--plugin", &lib, command, &model, option, panicking]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(want), "{err}");
    let o = imita(&["--plugin", &lib, command, &model, option, healthy]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_panic_inside_a_plugin_becomes_an_error_and_the_host_survives() {
    let want = "plugin `imita-plugin-panicking` failed: panicked: this fixture always panics";
    a_panic_is_an_error("random", "--method", "panicking", "lyapunov", want);
}

#[test]
fn a_plugin_linear_algebra_whose_constructor_panics_becomes_an_error() {
    let want = "panicked: this fixture's linear algebra cannot be built";
    a_panic_is_an_error("eigen", "--linalg", "panicking-linalg", "nalgebra", want);
}

#[test]
fn loading_a_plugin_twice_is_a_duplicate_naming_both_origins() {
    let lib = plugin("imita-example-dylib");
    let dir = fresh_dir("dup");
    let copy = dir.join("libcopy.so");
    std::fs::copy(&lib, &copy).unwrap();
    let o = imita(&["--plugin", &lib, "--plugin", copy.to_str().unwrap(), "methods"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("duplicate random method `modal-lyapunov`"), "{err}");
    assert!(err.contains(&lib) && err.contains("libcopy.so"), "{err}");
}

#[test]
fn a_missing_plugin_file_is_a_clear_error() {
    let o = imita(&["--plugin", "/nonexistent/libnothing.so", "methods"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("plugin /nonexistent/libnothing.so: cannot load: no such file"), "{}", stderr(&o));
    // a file that is not a library: the loader's own reason, not only "dlopen failed"
    let bad = common::temp_file("not-a-library.so", "not a library");
    let o = imita(&["--plugin", &bad, "methods"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("dlopen failed: ") && stderr(&o).contains("not-a-library.so:"), "{}", stderr(&o));
}

#[test]
fn a_plugin_that_panics_on_every_trial_point_is_reported_once_with_its_count() {
    // an optimization whose random analysis is the panicking fixture: every trial point fails
    let lib = plugin("imita-plugin-panicking");
    let dir = fresh_dir("panics");
    std::fs::copy(example("random/two-mass.toml"), dir.join("model.toml")).unwrap();
    let task = dir.join("task.toml");
    std::fs::write(
        &task,
        "[task]\nname = \"p\"\nmodel = \"model.toml\"\nmax_evals = 50\n\n[[variables]]\nname = \"k\"\n\
         path = \"links.suspension.stiffness\"\nbounds = [1e4, 3e4]\n\n[[analyses]]\nname = \"r\"\nkind = \"random\"\n\
         method = \"panicking\"\n\n[criterion]\nexpression = \"r.upper_x.rms\"\n",
    )
    .unwrap();
    let o = imita(&["--plugin", &lib, "--db", dir.join("db").to_str().unwrap(), "optimize", task.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("thread '"), "the plugin's own panic messages are silent: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("panicked")).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].contains("plugin `imita-plugin-panicking`: method `panicking` panicked 50 times")
            && lines[0].contains("this fixture always panics"),
        "{err}"
    );
    // and the run says that nothing could be simulated
    assert!(stdout(&o).contains("no design could be simulated in 50 evaluations"), "{}", stdout(&o));
}

#[test]
fn a_plugin_whose_methods_name_another_origin_is_an_error_naming_the_fix() {
    let lib = plugin("imita-plugin-wrong-origin");
    let o = imita(&["--plugin", &lib, "methods"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("registered no method (it holds `misnamed` under origin `my-plugin`)")
            && e.contains("must give `origin: env!(\"CARGO_PKG_NAME\")` (here `imita-plugin-wrong-origin`)"),
        "{e}"
    );
}

#[test]
fn a_plugin_built_with_panic_abort_is_refused_naming_the_profile_fix() {
    // the fixture's own crate compiled with `-C panic=abort` (its dependencies as they are):
    // a panic in it would abort the host, so the declaration's strategy must be refused
    let exe_dir = std::path::Path::new(env!("CARGO_BIN_EXE_imita")).parent().unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut c = std::process::Command::new(cargo);
    c.args(["rustc", "-p", "imita-plugin-panic-abort", "--target-dir"])
        .arg(exe_dir.parent().unwrap())
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    if exe_dir.file_name().is_some_and(|n| n == "release") {
        c.arg("--release");
    }
    let o = c.args(["--", "-C", "panic=abort"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lib = exe_dir.join(format!(
        "{}imita_plugin_panic_abort{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    let o = imita(&["--no-db", "--plugin", lib.to_str().unwrap(), "methods"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("panic strategy mismatch: plugin has abort, host has unwind")
            && e.contains("set `panic = \"unwind\"` in the plugin's profile"),
        "{e}"
    );
}

#[test]
fn a_plugin_with_another_layout_of_a_shared_dependency_is_refused_showing_both() {
    let o = imita(&["--no-db", "--plugin", &plugin("imita-plugin-other-layout"), "methods"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("nalgebra layout mismatch: plugin has DMatrix<f64> 32/8 (nalgebra 0.36), host has DMatrix<f64> "),
        "{e}"
    );
    assert!(e.contains("build the plugin with the engine's Cargo.lock"), "{e}");
}

#[test]
fn a_plugin_that_registers_no_method_is_an_error_naming_the_fix() {
    let o = imita(&["--no-db", "--plugin", &plugin("imita-plugin-empty"), "methods"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("registered no method;") && e.contains("and a plugin needs at least one"), "{e}");
}

#[test]
fn a_bad_library_on_the_plugin_path_is_skipped_with_one_warning() {
    // a refused library and a good one in the same directory: the command runs with the good one
    let dir = fresh_dir("plugin-path-bad");
    std::fs::copy(plugin("imita-plugin-wrong-version"), dir.join("libbad.so")).unwrap();
    std::fs::copy(plugin("imita-example-dylib"), dir.join("libgood.so")).unwrap();
    let o = command().env("IMITA_PLUGIN_PATH", &dir).args(["methods"]).output().unwrap();
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert_eq!(
        e.lines().filter(|l| l.contains("warning: skipping a plugin found through IMITA_PLUGIN_PATH")).count(),
        1,
        "{e}"
    );
    assert!(e.contains("libbad.so") && e.contains("imita-core version mismatch"), "{e}");
    assert!(stdout(&o).contains("modal-lyapunov"), "the good plugin is loaded: {}", stdout(&o));
    // named explicitly, the same library stays an error
    let o = imita(&["--plugin", dir.join("libbad.so").to_str().unwrap(), "methods"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_method_whose_contract_says_named_only_is_neither_chosen_nor_trained() {
    let lib = plugin("imita-plugin-panicking");
    let model = example("random/two-mass.toml");
    // predicted the fastest of all (1e-14 s), yet the automatic choice passes it over
    let o = imita(&["--no-db", "--plugin", &lib, "selector", "explain", &model, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = v["kinds"]["random"]["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "reference-only")
        .expect("listed");
    assert_eq!((c["automatic"].as_bool(), c["trained"].as_bool()), (Some(false), Some(false)), "{c}");
    assert!(c["refused"].as_str().unwrap().contains("its contract keeps it to runs that name it"), "{c}");
    // named, it runs (and hands over to the host's choice, so it equals the plain run)
    let named = imita(&["--no-db", "--plugin", &lib, "random", &model, "--method", "reference-only", "--json"]);
    assert!(named.status.success(), "{}", stderr(&named));
    let plain = imita(&["--no-db", "random", &model, "--json"]);
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_slice(&plain.stdout).unwrap(), serde_json::from_slice(&named.stdout).unwrap());
    assert_eq!(a["dispersion"], b["dispersion"]);
    // train times the others and leaves it out
    let dir = fresh_dir("contract-train");
    let db = dir.join("timings.sled");
    let o = imita(&["--db", db.to_str().unwrap(), "--plugin", &lib, "train", "--kinds", "random", "--budget", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = imita(&["--db", db.to_str().unwrap(), "--plugin", &lib, "selector", "stats"]);
    let stats = stdout(&o);
    assert!(stats.contains("lyapunov") && !stats.contains("reference-only"), "{stats}");
}

#[test]
fn a_failing_automatic_choice_falls_back_to_the_next_candidate_and_says_so() {
    let lib = plugin("imita-plugin-panicking");
    let model = example("random/two-mass.toml");
    let plain = imita(&["--no-db", "random", &model, "--json"]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    // with the plugin, auto's first choice is `panicking-fast` (predicted 1e-12 s): it panics
    let o = imita(&["--no-db", "--plugin", &lib, "random", &model, "--json"]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let notes: Vec<&str> = e.lines().filter(|l| l.starts_with("note: the automatic choice failed")).collect();
    assert_eq!(notes.len(), 1, "{e}");
    assert!(notes[0].contains("`panicking-fast`") && notes[0].contains("always panics"), "{e}");
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_slice(&plain.stdout).unwrap(), serde_json::from_slice(&o.stdout).unwrap());
    assert_eq!(a["method"], b["method"], "the fallback is the choice made without the plugin");
    assert_eq!(a["rms"], b["rms"]);
    // named explicitly, a failing method stays an error (exit 1)
    let o = imita(&["--no-db", "--plugin", &lib, "random", &model, "--method", "panicking-fast"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn a_host_panic_in_a_callback_from_a_plugin_comes_back_as_an_error() {
    // the fixture calls the host's linear algebra with mismatched shapes: the host's
    // backend panics on the host's side of the boundary, and must not unwind into the plugin
    let lib = plugin("imita-plugin-panicking");
    let o =
        imita(&["--no-db", "--plugin", &lib, "random", &example("random/two-mass.toml"), "--method", "host-panics"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "a failed analysis, not an abort: {e}");
    assert!(e.contains("the host panicked in `linalg.solve` called from a plugin"), "{e}");
}

#[test]
fn the_fingerprint_carries_the_locked_versions_of_every_shared_dependency() {
    // independent of the build script's reading of the manifests: the lock file cargo built from
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.lock")).unwrap();
    let locked: Vec<(&str, &str)> = lock
        .split("[[package]]")
        .filter_map(|p| {
            let field = |k: &str| p.lines().find_map(|l| l.strip_prefix(k)).map(|v| v.trim_matches('"'));
            Some((field("name = ")?, field("version = ")?))
        })
        .collect();
    let shared = imita_core::shared_versions();
    let names: Vec<&str> = shared.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["nalgebra", "num-complex", "rand", "rand_core", "rand_chacha"]);
    let fingerprint = imita_registry::dynamic::fingerprint();
    for (name, version) in shared {
        let versions: Vec<&str> = locked.iter().filter(|(n, _)| *n == name).map(|(_, v)| *v).collect();
        assert_eq!(versions, [version], "{name}: the lock has {versions:?}");
        let key = format!("{name} version");
        assert!(fingerprint.iter().any(|(k, v)| *k == key && v == version), "{key} not in {fingerprint:?}");
    }
}
