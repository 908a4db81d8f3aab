//! Records a hash of this crate's sources (`IMITA_REGISTRY_SOURCE`) and its enabled features
//! (`IMITA_REGISTRY_FEATURES`), parts of the build fingerprint a dynamic plugin must share
//! with the host.

include!("../core/source_hash.rs");

fn main() {
    println!("cargo:rustc-env=IMITA_REGISTRY_SOURCE={}", source_hash());
    let mut features: Vec<String> = std::env::vars()
        .filter_map(|(k, _)| k.strip_prefix("CARGO_FEATURE_").map(|f| f.to_lowercase().replace('_', "-")))
        .collect();
    features.sort();
    let features = if features.is_empty() { "(none)".to_string() } else { features.join(" ") };
    println!("cargo:rustc-env=IMITA_REGISTRY_FEATURES={features}");
}
