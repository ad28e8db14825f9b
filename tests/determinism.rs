//! The same level, action and physics give bit-identical trajectories; the digests of a fixed
//! list of placements are stored (tests/fixtures/digests.json) and the wasm build reproduces
//! them (tests/wasm_digests.rs).

mod common;

use vtools::simulate::{simulate_recorded, Action};
use vtools::{catalog, PhysicsConfig};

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
    let replayed = common::replay_stored_digests();
    assert!(replayed.len() >= 8);
    for r in replayed {
        assert_eq!(r.computed, r.stored, "{}", r.placement);
    }
}
