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

/// One grid placement: `None` when the placement is invalid, else whether it solves.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridPoint {
    pub tool: String,
    pub x: f64,
    pub y: f64,
    pub solved: Option<bool>,
}

/// Per tool (in the level's tool order), on all cores natively.
pub fn grid(level: &Level, step: f64, cfg: &PhysicsConfig) -> Vec<(String, ToolGrid)> {
    summarize(level, &grid_points(level, step, cfg))
}

/// Counts valid and solving placements per tool.
pub fn summarize(level: &Level, points: &[GridPoint]) -> Vec<(String, ToolGrid)> {
    let mut out: Vec<(String, ToolGrid)> = level.tools.iter().map(|t| (t.name.clone(), ToolGrid::default())).collect();
    for p in points {
        if let (Some(solved), Some(entry)) = (p.solved, out.iter_mut().find(|(n, _)| *n == p.tool)) {
            entry.1.valid += 1;
            entry.1.solved += solved as usize;
        }
    }
    for (_, g) in &mut out {
        g.p = if g.valid > 0 { g.solved as f64 / g.valid as f64 } else { 0.0 };
    }
    out
}

/// Every grid placement of every tool with its outcome.
pub fn grid_points(level: &Level, step: f64, cfg: &PhysicsConfig) -> Vec<GridPoint> {
    let checker = PlacementChecker::new(level);
    let pts = points(level, step);
    let jobs: Vec<(usize, f64, f64)> =
        (0..level.tools.len()).flat_map(|t| pts.iter().map(move |&(x, y)| (t, x, y))).collect();
    crate::par::map(&jobs, |&(t, x, y)| {
        let action = Action::new(level.tools[t].name.clone(), x, y);
        let solved = match checker.check(&action.tool, x, y) {
            Err(_) => None,
            Ok(_) => Some(simulate_checked(&checker, level, Some(&action), cfg, None).status.is_solved()),
        };
        GridPoint { tool: action.tool, x, y, solved }
    })
}
