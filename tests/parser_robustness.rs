//! Seeded mutations of valid models: the parser either accepts the text or
//! returns a located error; it never panics. (The cargo-fuzz target in
//! `fuzz/` explores the same property without a seed list.)

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SEEDS: [&str; 2] = [
    include_str!("../examples/crumbling/model.toml"),
    r#"[model]
name = "p"
structure = "spatial"
[[bodies]]
name = "b"
mass = 1.0
inertia = [[2.0, 0.1, 0.0], [0.1, 2.0, 0.0], [0.0, 0.0, 3.0]]
position = [0.0, 0.0, 0.5]
[[links]]
name = "s"
bodies = ["b", "ground"]
at = [0.3, 0.2, 0.0]
stiffness = [1e4, 1e4, 2e4]
damping = [10.0, 10.0, 10.0]
characteristic = { kind = "table", axis = "z", points = [[-0.1, -3e3], [0.0, 0.0], [0.05, 1e3]] }
damping_characteristic = { kind = "piecewise", switch = 0.1, damping = [10.0, 50.0] }
[[excitations]]
name = "road"
kind = "random"
link = "s"
road = { D = 5.782e-6, u = 2.08, velocity = 19.444, wavelength = 40.0 }
source = "road"
[[excitations]]
name = "m"
kind = "polyharmonic"
body = "b"
dof = "rx"
harmonics = [{ amplitude = 10.0, frequency = 30.0, phase = 0.5 }]
[[outputs]]
name = "a"
kind = "acceleration"
body = "b"
axis = "z"
at = [0.5, 0.0, 0.0]
[initial]
displacement = { "b.z" = 0.01 }
"#,
];

const TOKENS: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e400",
    "\"\"",
    "[]",
    "{}",
    "[[]]",
    "\"ground\"",
    "true",
    "=",
    "[",
    "\"",
    "0x10",
];

fn mutate(rng: &mut ChaCha8Rng, text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for _ in 0..rng.random_range(1..4) {
        if lines.is_empty() {
            break;
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..6) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => {
                // replace the value of a key
                if let Some(eq) = lines[i].find('=') {
                    let tok = TOKENS[rng.random_range(0..TOKENS.len())];
                    lines[i] = format!("{} {tok}", &lines[i][..=eq]);
                }
            }
            3 => {
                let tok = TOKENS[rng.random_range(0..TOKENS.len())];
                let mut l = lines[i].clone();
                let at = (0..=l.len())
                    .filter(|&k| l.is_char_boundary(k))
                    .nth(rng.random_range(0..=l.chars().count()))
                    .unwrap_or(0);
                l.insert_str(at, tok);
                lines[i] = l;
            }
            4 => {
                let j = rng.random_range(0..lines.len());
                lines.swap(i, j);
            }
            _ => {
                let keep = rng.random_range(0..lines[i].chars().count().max(1));
                lines[i] = lines[i].chars().take(keep).collect();
            }
        }
    }
    lines.join("\n")
}

#[test]
fn mutated_models_never_panic_the_parser() {
    let engine = imita::Engine::new().unwrap();
    for (k, seed) in SEEDS.iter().enumerate() {
        engine.parse_model("seed.toml", seed).unwrap_or_else(|e| panic!("seed {k} must be valid: {e}"));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let (mut ok, mut refused) = (0, 0);
    for i in 0..4000 {
        let text = mutate(&mut rng, SEEDS[i % SEEDS.len()]);
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| engine.parse_model("m.toml", &text)));
        match result {
            Ok(Ok(model)) => {
                ok += 1;
                // a model that parses must assemble or fail cleanly, and eigen must not panic
                let _ = engine.eigen(&model, &imita::EigenOptions::default());
            }
            Ok(Err(e)) => {
                refused += 1;
                let msg = e.to_string();
                assert!(msg.starts_with("m.toml:"), "error without location: {msg}");
            }
            Err(_) => panic!("parser panicked on:\n{text}"),
        }
    }
    assert!(ok > 100 && refused > 1000, "mutations too mild or too harsh: {ok} accepted, {refused} refused");
}
