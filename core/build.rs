//! Records what a dynamic plugin must share with the host: the compiler's version (the Rust
//! ABI is not stable), a hash of this crate's sources (`IMITA_CORE_SOURCE`), the exact
//! versions of the dependencies whose types cross the boundary (`IMITA_SHARED_VERSIONS`),
//! this crate's features (`IMITA_CORE_FEATURES`) and the profile (`IMITA_PROFILE`).
use std::path::{Path, PathBuf};
use std::process::Command;

include!("source_hash.rs");

fn main() {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown rustc".into());
    println!("cargo:rustc-env=IMITA_RUSTC_VERSION={version}");
    println!("cargo:rustc-env=IMITA_CORE_SOURCE={}", source_hash());
    println!("cargo:rerun-if-env-changed=RUSTC");
    match shared_versions() {
        Ok(v) => println!("cargo:rustc-env=IMITA_SHARED_VERSIONS={v}"),
        Err(e) => {
            println!("cargo::error=imita-core: {e}");
            std::process::exit(1);
        }
    }
    let mut features: Vec<String> = std::env::vars()
        .filter_map(|(k, _)| k.strip_prefix("CARGO_FEATURE_").map(|f| f.to_lowercase().replace('_', "-")))
        .collect();
    features.sort();
    let features = if features.is_empty() { "(none)".to_string() } else { features.join(" ") };
    println!("cargo:rustc-env=IMITA_CORE_FEATURES={features}");
    let opt = std::env::var("OPT_LEVEL").unwrap_or_else(|_| "?".into());
    let debug = std::env::var("CARGO_CFG_DEBUG_ASSERTIONS").is_ok();
    let profile = format!("opt-level {opt}, debug-assertions {}", if debug { "on" } else { "off" });
    println!("cargo:rustc-env=IMITA_PROFILE={profile}");
}

/// The exact version of each dependency listed in `package.metadata.imita.shared`, as
/// `name version` joined by `,`; each must be required as `=x.y.z` here or in the
/// workspace's `[workspace.dependencies]` (for `workspace = true`), so that the version
/// cargo builds is the one written (an exact requirement leaves the resolver no choice).
fn shared_versions() -> Result<String, String> {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").map_err(|e| e.to_string())?);
    let manifest = read(&root.join("Cargo.toml"))?;
    let shared = manifest
        .get("package")
        .and_then(|p| p.get("metadata"))
        .and_then(|m| m.get("imita"))
        .and_then(|i| i.get("shared"))
        .and_then(|s| s.as_array())
        .ok_or("Cargo.toml: expected `package.metadata.imita.shared`, a list of dependency names")?;
    let deps = manifest.get("dependencies").and_then(|d| d.as_table()).ok_or("Cargo.toml: no [dependencies]")?;
    let mut workspace: Option<(PathBuf, toml::Table)> = None;
    let mut out = Vec::new();
    for name in shared {
        let name = name.as_str().ok_or("Cargo.toml: `package.metadata.imita.shared` holds a non-string")?;
        let dep =
            deps.get(name).ok_or_else(|| format!("Cargo.toml: shared dependency `{name}` is not a dependency"))?;
        let (file, spec) = if dep.get("workspace").and_then(|w| w.as_bool()) == Some(true) {
            if workspace.is_none() {
                workspace = Some(workspace_manifest(&root)?);
            }
            let (path, table) = workspace.as_ref().expect("just set");
            let spec = table
                .get("workspace")
                .and_then(|w| w.get("dependencies"))
                .and_then(|d| d.get(name))
                .ok_or_else(|| format!("{}: `workspace.dependencies.{name}` is missing", path.display()))?;
            (path.clone(), spec.clone())
        } else {
            (root.join("Cargo.toml"), dep.clone())
        };
        let req = match &spec {
            toml::Value::String(s) => Some(s.as_str()),
            toml::Value::Table(t) => t.get("version").and_then(|v| v.as_str()),
            _ => None,
        };
        let exact = req.and_then(|r| r.trim().strip_prefix('=')).map(str::trim);
        let Some(version) = exact.filter(|v| v.split('.').count() == 3) else {
            return Err(format!(
                "{}: dependency `{name}` must be pinned exactly (version = \"=x.y.z\"), found {}: its types \
                 cross the plugin boundary, so host and plugin must build the same version",
                file.display(),
                req.map(|r| format!("\"{r}\"")).unwrap_or_else(|| "no version".into())
            ));
        };
        out.push(format!("{name} {version}"));
    }
    Ok(out.join(","))
}

fn read(path: &Path) -> Result<toml::Table, String> {
    println!("cargo:rerun-if-changed={}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.parse::<toml::Table>().map_err(|e| format!("{}: {e}", path.display()))
}

/// The nearest `Cargo.toml` above the crate that declares `[workspace]`.
fn workspace_manifest(root: &Path) -> Result<(PathBuf, toml::Table), String> {
    let mut dir = root.parent();
    while let Some(d) = dir {
        let path = d.join("Cargo.toml");
        if path.exists() {
            let table = read(&path)?;
            if table.contains_key("workspace") {
                return Ok((path, table));
            }
        }
        dir = d.parent();
    }
    Err("a dependency says `workspace = true` but no workspace Cargo.toml was found above the crate".into())
}
