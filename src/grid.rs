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
        let tool = level.tools[t].name.clone();
        let solved = point_outcome(&checker, level, &tool, x, y, cfg);
        GridPoint { tool, x, y, solved }
    })
}

/// One grid placement, the rule every grid path shares (`vtools grid` and the level studio's
/// solution map in wasm): `None` when the placement check refuses it, else whether it solves.
pub fn point_outcome(
    checker: &PlacementChecker,
    level: &Level,
    tool: &str,
    x: f64,
    y: f64,
    cfg: &PhysicsConfig,
) -> Option<bool> {
    let action = Action::new(tool, x, y);
    match checker.check(tool, x, y) {
        Err(_) => None,
        Ok(_) => Some(simulate_checked(checker, level, Some(&action), cfg, None).status.is_solved()),
    }
}

/// A batch of placements of one tool, one after another (a worker's chunk of the grid):
/// per point 0 = refused by the placement check, 1 = valid and not solved, 2 = solved.
pub fn chunk(level: &Level, tool: &str, points: &[(f64, f64)], cfg: &PhysicsConfig) -> Vec<u8> {
    let checker = PlacementChecker::new(level);
    points
        .iter()
        .map(|&(x, y)| match point_outcome(&checker, level, tool, x, y, cfg) {
            None => 0,
            Some(false) => 1,
            Some(true) => 2,
        })
        .collect()
}

/// One row of the authors' `guessing_stats.csv` (no header: level, tool, probability that a
/// random valid placement of that tool solves the level).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Guessing {
    pub level: String,
    pub tool: String,
    pub p: f64,
}

/// Reads `guessing_stats.csv`; `UnSupport` is the published spelling of Unsupport.
pub fn read_guessing(file: &str, text: &str) -> Result<Vec<Guessing>, crate::data::DataError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() < 3 || line.trim().is_empty() {
            continue;
        }
        let p = f[2].parse::<f64>().map_err(|_| crate::data::DataError {
            file: file.to_string(),
            line: i as u64 + 1,
            message: format!("'{}' is not a probability", f[2]),
        })?;
        let level = if f[0] == "UnSupport" { "Unsupport" } else { f[0] };
        out.push(Guessing { level: level.to_string(), tool: f[1].to_string(), p });
    }
    Ok(out)
}

/// How our grid's solve fractions compare with the authors' exhaustive ones.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GuessingFit {
    /// Level-tool pairs present in both.
    pub pairs: usize,
    pub pearson_r: Option<f64>,
    /// Levels with solutions in the authors' statistics but none on our grid.
    pub unsolvable_here: Vec<String>,
}

pub fn fit_guessing(ours: &[(String, String, f64)], theirs: &[Guessing]) -> GuessingFit {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut levels: Vec<&str> = Vec::new();
    for g in theirs {
        if let Some((_, _, p)) = ours.iter().find(|(l, t, _)| *l == g.level && *t == g.tool) {
            xs.push(g.p);
            ys.push(*p);
            if !levels.contains(&g.level.as_str()) {
                levels.push(&g.level);
            }
        }
    }
    let level_has =
        |l: &str, f: &dyn Fn(&str, &str) -> f64| theirs.iter().filter(|g| g.level == l).any(|g| f(l, &g.tool) > 0.0);
    let theirs_p = |l: &str, t: &str| theirs.iter().find(|g| g.level == l && g.tool == t).map_or(0.0, |g| g.p);
    let ours_p = |l: &str, t: &str| ours.iter().find(|(a, b, _)| a == l && b == t).map_or(0.0, |x| x.2);
    let unsolvable_here =
        levels.iter().filter(|l| level_has(l, &theirs_p) && !level_has(l, &ours_p)).map(|l| l.to_string()).collect();
    GuessingFit { pairs: xs.len(), pearson_r: crate::compare::pearson(&xs, &ys), unsolvable_here }
}
