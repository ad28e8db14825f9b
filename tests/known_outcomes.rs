//! Recorded human placements of every original level (robust rows: the original engine gives
//! the same outcome for every 1 px shift) that succeeded and that failed, and, for every
//! validation level, a placement that solves it and one that fails, replay to their outcome.
//! Fixtures: tests/fixtures/known_outcomes.json (tests/make-fixtures.py).

use serde::Deserialize;
use std::collections::BTreeMap;
use vtools::simulate::{simulate, Action, Status};
use vtools::{catalog, PhysicsConfig};

#[derive(Deserialize)]
struct Known {
    level: String,
    tool: String,
    x: f64,
    y: f64,
    solved: bool,
    source: String,
}

fn fixtures() -> Vec<Known> {
    serde_json::from_str(include_str!("fixtures/known_outcomes.json")).unwrap()
}

#[test]
fn fixtures_cover_every_level_both_ways() {
    let mut seen: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for k in fixtures() {
        let e = seen.entry(k.level.clone()).or_default();
        if k.solved {
            e.0 += 1
        } else {
            e.1 += 1
        }
    }
    for e in catalog::ENTRIES {
        let (s, f) = seen.get(e.id).copied().unwrap_or_default();
        assert!(s >= 1 && f >= 1, "{}: {s} solving and {f} failing placements in the fixtures", e.id);
    }
}

#[test]
fn known_placements_reproduce() {
    let cfg = PhysicsConfig::default();
    let mut wrong = Vec::new();
    for k in fixtures() {
        let level = catalog::load(&k.level).unwrap();
        let o = simulate(&level, Some(&Action::new(k.tool.clone(), k.x, k.y)), &cfg);
        assert!(
            !matches!(o.status, Status::Invalid { .. }),
            "{} {} ({}, {}): {:?}",
            k.level,
            k.tool,
            k.x,
            k.y,
            o.status
        );
        if o.status.is_solved() != k.solved {
            wrong.push(format!(
                "{} {} ({}, {}) [{}]: expected solved={}, got {:?}",
                k.level, k.tool, k.x, k.y, k.source, k.solved, o.status
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn no_level_is_solved_without_a_tool() {
    let cfg = PhysicsConfig::default();
    for e in catalog::ENTRIES {
        let level = catalog::load(e.id).unwrap();
        let o = simulate(&level, None, &cfg);
        assert_eq!(o.status, Status::NotSolved, "{} is solved with no tool placed", e.id);
    }
}
