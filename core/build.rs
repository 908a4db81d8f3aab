//! Records what a dynamic plugin must share with the host: the compiler's version (the Rust
//! ABI is not stable) and a hash of this crate's sources (`IMITA_CORE_SOURCE`).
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
}
