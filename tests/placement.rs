//! The placement rules, one row per rule: inside the scene strictly, no overlap (touching
//! included) with objects, walls, goal regions, container interiors or forbidden blocks.

use vtools::catalog;
use vtools::placement::{PlacementChecker, PlacementError};
use vtools::simulate::{simulate, Action, Status};
use vtools::PhysicsConfig;

enum Expect {
    Valid,
    OutOfBounds,
    NotFinite,
    UnknownTool,
    /// Overlap with (kind, name).
    Overlap(&'static str, &'static str),
}

#[test]
fn placement_table() {
    use Expect::*;
    let table: &[(&str, &str, f64, f64, Expect)] = &[
        ("Basic", "obj3", 450.0, 400.0, Valid),
        ("Basic", "obj3", 0.0, 400.0, OutOfBounds),
        ("Basic", "obj3", 600.0, 400.0, OutOfBounds),
        ("Basic", "obj3", 450.0, -5.0, OutOfBounds),
        ("Basic", "obj3", 450.0, 600.5, OutOfBounds),
        ("Basic", "obj3", f64::NAN, 400.0, NotFinite),
        ("Basic", "obj3", 450.0, f64::INFINITY, NotFinite),
        ("Basic", "obj9", 450.0, 400.0, UnknownTool),
        ("Basic", "obj2", 100.0, 235.0, Overlap("object", "Ball")),
        ("Basic", "obj3", 200.0, 195.0, Overlap("object", "Table")),
        // The bar's underside exactly on the table top: touching counts as overlap.
        ("Basic", "obj3", 200.0, 205.0, Overlap("object", "Table")),
        ("Basic", "obj3", 200.0, 205.5, Valid),
        // The scene's walls are objects too.
        ("Basic", "obj3", 30.0, 500.0, Overlap("object", "_LeftWall")),
        // Gap's goal container: its interior forbids placement even away from its walls.
        ("Gap", "obj3", 475.0, 100.0, Overlap("container interior", "Goal")),
        ("Table_B", "obj3", 420.0, 25.0, Overlap("goal region", "Ground")),
        ("Chaining", "obj3", 300.0, 300.0, Overlap("forbidden region", "Blocker")),
        ("Chaining", "obj3", 550.0, 550.0, Valid),
    ];
    for (level, tool, x, y, expect) in table {
        let lv = catalog::load(level).unwrap();
        let r = PlacementChecker::new(&lv).check(tool, *x, *y);
        let ok = match (expect, &r) {
            (Valid, Ok(_)) => true,
            (OutOfBounds, Err(PlacementError::OutOfBounds { .. })) => true,
            (NotFinite, Err(PlacementError::NotFinite { .. })) => true,
            (UnknownTool, Err(PlacementError::UnknownTool { available, .. })) => available == "obj1, obj2, obj3",
            (Overlap(what, name), Err(PlacementError::Overlap { what: w, name: n, .. })) => w == what && n == name,
            _ => false,
        };
        assert!(ok, "{level} {tool} ({x}, {y}): got {r:?}");
    }
}

#[test]
fn invalid_placement_is_an_outcome_with_a_reason() {
    let lv = catalog::load("Basic").unwrap();
    let o = simulate(&lv, Some(&Action::new("obj2", 100.0, 235.0)), &PhysicsConfig::default());
    match o.status {
        Status::Invalid { reason } => assert!(reason.contains("overlaps object 'Ball'"), "{reason}"),
        other => panic!("expected Invalid, got {other:?}"),
    }
    assert_eq!(o.steps, 0, "nothing is simulated");
}

#[test]
fn placed_tool_is_at_the_placement_point() {
    let lv = catalog::load("Basic").unwrap();
    let placed = PlacementChecker::new(&lv).check("obj3", 450.0, 400.0).unwrap();
    assert_eq!(placed.polys.len(), 1);
    let xs: Vec<f64> = placed.polys[0].iter().map(|v| v.x).collect();
    let ys: Vec<f64> = placed.polys[0].iter().map(|v| v.y).collect();
    assert_eq!(xs.iter().cloned().fold(f64::INFINITY, f64::min), 410.0);
    assert_eq!(ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max), 405.0);
}
