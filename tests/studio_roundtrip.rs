//! The level studio's shared path (web/studio.js through src/wasm.rs `gridChunk`): the
//! solution map's chunks (`grid::chunk`) give, point for point, what `vtools grid` computes
//! (`grid::grid_points`), so the page's fractions are the CLI's. (The round trip of every
//! shipped level through the studio's export is checked in www-tests/tests/studio.test.mjs.)

use vtools::grid;
use vtools::{catalog, PhysicsConfig};

#[test]
fn chunks_equal_the_cli_grid_point_for_point() {
    let cfg = PhysicsConfig::default();
    for id in ["Basic", "Catapult"] {
        let lv = catalog::load(id).unwrap();
        let step = 40.0;
        let native = grid::grid_points(&lv, step, &cfg).unwrap();
        let pts = grid::points(&lv, step).unwrap();
        let mut from_chunks = Vec::new();
        for tool in lv.tool_names() {
            // Uneven chunks, as the page's workers take them.
            for c in pts.chunks(7) {
                for (code, &(x, y)) in grid::chunk(&lv, &tool, c, &cfg).into_iter().zip(c) {
                    from_chunks.push((tool.clone(), x, y, code));
                }
            }
        }
        assert_eq!(native.len(), from_chunks.len(), "{id}: number of placements");
        for p in &native {
            let (_, _, _, code) =
                from_chunks.iter().find(|(t, x, y, _)| *t == p.tool && *x == p.x && *y == p.y).unwrap();
            let expected = match p.solved {
                None => 0,
                Some(false) => 1,
                Some(true) => 2,
            };
            assert_eq!(*code, expected, "{id} {} at ({}, {})", p.tool, p.x, p.y);
        }
        assert!(native.iter().any(|p| p.solved == Some(true)), "{id}: some grid placement solves at {step} px");
    }
}
