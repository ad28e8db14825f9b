//! The wasm build reproduces the natively computed trajectory digests bit for bit
//! (run with `wasm-pack test --node --release`).
#![cfg(target_arch = "wasm32")]

mod common;

use wasm_bindgen_test::*;

#[wasm_bindgen_test]
fn stored_digests_reproduce_in_wasm() {
    let replayed = common::replay_stored_digests();
    assert!(replayed.len() >= 8);
    for r in replayed {
        assert_eq!(r.computed, r.stored, "{}", r.placement);
    }
}
