//! Every placement of every tool on a uniform grid: how many are valid and what fraction of
//! those solve the level. This is the shape of each level's solution region and the exact
//! solve probability of a random valid placement (the paper's "guessing" baseline).

use crate::level::Level;
use crate::placement::PlacementChecker;
use crate::simulate::{simulate_checked, Action};
use crate::world::PhysicsConfig;
use serde::Serialize;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ToolGrid {
    pub valid: usize,
    pub solved: usize,
    /// solved / valid (0 when nothing is valid).
    pub p: f64,
}

/// The grid points strictly inside the scene: step, 2 step, ... below the far edge.
pub fn points(level: &Level, step: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut x = step;
    while x < level.dims.x {
        let mut y = step;
        while y < level.dims.y {
            out.push((x, y));
            y += step;
        }
        x += step;
    }
    out
}

/// Per tool (in the level's tool order), on all cores natively.
pub fn grid(level: &Level, step: f64, cfg: &PhysicsConfig) -> Vec<(String, ToolGrid)> {
    let checker = PlacementChecker::new(level);
    let pts = points(level, step);
    let jobs: Vec<(usize, f64, f64)> =
        (0..level.tools.len()).flat_map(|t| pts.iter().map(move |&(x, y)| (t, x, y))).collect();
    let results = crate::par::map(&jobs, |&(t, x, y)| {
        let action = Action::new(level.tools[t].name.clone(), x, y);
        if checker.check(&action.tool, x, y).is_err() {
            return None;
        }
        Some(simulate_checked(&checker, level, Some(&action), cfg, None).status.is_solved())
    });
    let mut out: Vec<(String, ToolGrid)> = level.tools.iter().map(|t| (t.name.clone(), ToolGrid::default())).collect();
    for (&(t, _, _), r) in jobs.iter().zip(results) {
        if let Some(solved) = r {
            out[t].1.valid += 1;
            out[t].1.solved += solved as usize;
        }
    }
    for (_, g) in &mut out {
        g.p = if g.valid > 0 { g.solved as f64 / g.valid as f64 } else { 0.0 };
    }
    out
}
