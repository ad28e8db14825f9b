//! The same level, action and physics give bit-identical trajectories; the digests of a fixed
//! list of placements are stored (tests/fixtures/digests.json) and the wasm build reproduces
//! them (tests/wasm_digests.rs).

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

#[test]
fn same_run_twice_same_digest() {
    let level = catalog::load("Towers_B").unwrap();
    let action = Action::new("obj2", 304.0, 548.0);
    let cfg = PhysicsConfig::default();
    let (o1, t1) = simulate_recorded(&level, Some(&action), &cfg, 1);
    let (o2, t2) = simulate_recorded(&level, Some(&action), &cfg, 1);
    assert_eq!(o1, o2);
    assert_eq!(t1, t2);
    assert_eq!(t1.digest(), t2.digest());
    // A 0.001 px change of the placement changes the trajectory: the digest sees every bit.
    let (_, t3) = simulate_recorded(&level, Some(&Action::new("obj2", 304.001, 548.0)), &cfg, 1);
    assert_ne!(t1.digest(), t3.digest());
}

#[test]
fn stored_digests_reproduce_natively() {
    let fixtures: Vec<Digest> = serde_json::from_str(include_str!("fixtures/digests.json")).unwrap();
    assert!(fixtures.len() >= 8);
    let cfg = PhysicsConfig::default();
    for f in fixtures {
        let level = catalog::load(&f.level).unwrap();
        let (o, t) = simulate_recorded(&level, Some(&Action::new(f.tool.clone(), f.x, f.y)), &cfg, f.every);
        let status = serde_json::to_value(&o.status).unwrap()["status"].as_str().unwrap().to_string();
        assert_eq!(
            (status, o.steps, t.digest()),
            (f.status.clone(), f.steps, f.digest.clone()),
            "{} {} ({}, {})",
            f.level,
            f.tool,
            f.x,
            f.y
        );
    }
}
