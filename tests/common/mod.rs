//! The stored trajectory digests (tests/fixtures/digests.json), replayed alike by the native
//! test (determinism.rs) and the wasm one (wasm_digests.rs).

use serde::Deserialize;
use vtools::simulate::{simulate_recorded, Action};
use vtools::{catalog, PhysicsConfig};

#[derive(Deserialize)]
struct Digest {
    level: String,
    tool: String,
    x: f64,
    y: f64,
    every: u32,
    status: String,
    steps: u32,
    digest: String,
}

/// One stored placement replayed: (status, steps, digest) stored and computed now.
pub struct Replayed {
    pub placement: String,
    pub stored: (String, u32, String),
    pub computed: (String, u32, String),
}

/// Replays every stored placement with the default physics.
pub fn replay_stored_digests() -> Vec<Replayed> {
    let fixtures: Vec<Digest> = serde_json::from_str(include_str!("../fixtures/digests.json")).unwrap();
    let cfg = PhysicsConfig::default();
    fixtures
        .into_iter()
        .map(|f| {
            let level = catalog::load(&f.level).unwrap();
            let (o, t) = simulate_recorded(&level, Some(&Action::new(f.tool.clone(), f.x, f.y)), &cfg, f.every);
            let status = serde_json::to_value(&o.status).unwrap()["status"].as_str().unwrap().to_string();
            Replayed {
                placement: format!("{} {} ({}, {})", f.level, f.tool, f.x, f.y),
                stored: (f.status, f.steps, f.digest),
                computed: (status, o.steps, t.digest()),
            }
        })
        .collect()
}
