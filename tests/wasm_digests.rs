//! The wasm build reproduces the natively computed trajectory digests bit for bit
//! (run with `wasm-pack test --node --release`).
#![cfg(target_arch = "wasm32")]

use serde::Deserialize;
use vtools::simulate::{simulate_recorded, Action};
use vtools::{catalog, PhysicsConfig};
use wasm_bindgen_test::*;

#[derive(Deserialize)]
struct Digest {
    level: String,
    tool: String,
    x: f64,
    y: f64,
    every: u32,
    steps: u32,
    digest: String,
}

#[wasm_bindgen_test]
fn stored_digests_reproduce_in_wasm() {
    let fixtures: Vec<Digest> = serde_json::from_str(include_str!("fixtures/digests.json")).unwrap();
    let cfg = PhysicsConfig::default();
    for f in fixtures {
        let level = catalog::load(&f.level).unwrap();
        let (o, t) = simulate_recorded(&level, Some(&Action::new(f.tool.clone(), f.x, f.y)), &cfg, f.every);
        assert_eq!((o.steps, t.digest()), (f.steps, f.digest.clone()), "{} {} ({}, {})", f.level, f.tool, f.x, f.y);
    }
}
