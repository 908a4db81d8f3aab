//! Records a hash of this crate's sources (`IMITA_REGISTRY_SOURCE`), part of the build
//! fingerprint a dynamic plugin must share with the host.

include!("../core/source_hash.rs");

fn main() {
    println!("cargo:rustc-env=IMITA_REGISTRY_SOURCE={}", source_hash());
}
