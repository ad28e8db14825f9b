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

/// The most grid points per tool: a 0.6 px grid of a 600 x 600 scene. A tiny step would
/// otherwise ask for billions of placements, or never end once `x + step == x`.
pub const MAX_POINTS: f64 = 1_000_000.0;

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("the grid step must be a positive number of pixels, got {0}")]
    BadStep(f64),
    #[error(
        "a {step} px grid of the {width} x {height} scene has {points:.0} points per tool, more than {max}; \
         use a step of at least {min_step:.2} px",
        max = MAX_POINTS
    )]
    TooManyPoints { step: f64, width: f64, height: f64, points: f64, min_step: f64 },
}

/// The grid points strictly inside the scene: step, 2 step, ... below the far edge.
pub fn points(level: &Level, step: f64) -> Result<Vec<(f64, f64)>, GridError> {
    if !(step > 0.0 && step.is_finite()) {
        return Err(GridError::BadStep(step));
    }
    let (width, height) = (level.dims.x, level.dims.y);
    let per_axis = |len: f64| ((len / step).ceil() - 1.0).max(0.0);
    let n = per_axis(width) * per_axis(height);
    if n > MAX_POINTS {
        let min_step = (width * height / MAX_POINTS).sqrt();
        return Err(GridError::TooManyPoints { step, width, height, points: n, min_step });
    }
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
    Ok(out)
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
pub fn grid(level: &Level, step: f64, cfg: &PhysicsConfig) -> Result<Vec<(String, ToolGrid)>, GridError> {
    Ok(summarize(level, &grid_points(level, step, cfg)?))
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
pub fn grid_points(level: &Level, step: f64, cfg: &PhysicsConfig) -> Result<Vec<GridPoint>, GridError> {
    let checker = PlacementChecker::new(level);
    let pts = points(level, step)?;
    let jobs: Vec<(usize, f64, f64)> =
        (0..level.tools.len()).flat_map(|t| pts.iter().map(move |&(x, y)| (t, x, y))).collect();
    Ok(crate::par::map(&jobs, |&(t, x, y)| {
        let tool = level.tools[t].name.clone();
        let solved = point_outcome(&checker, level, &tool, x, y, cfg);
        GridPoint { tool, x, y, solved }
    }))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_that_is_not_a_positive_size_or_too_small_is_refused() {
        let lv = crate::catalog::load("Basic").unwrap();
        for bad in [0.0, -10.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(points(&lv, bad), Err(GridError::BadStep(_))), "step {bad}");
        }
        // 1e-20 never moved x on (x + step == x); 0.001 asked for 3.6e11 points.
        for tiny in [1e-20, 0.001, 0.5] {
            match points(&lv, tiny) {
                Err(GridError::TooManyPoints { points, min_step, .. }) => {
                    assert!(points > MAX_POINTS && (min_step - 0.6).abs() < 1e-9, "step {tiny}: {points} {min_step}")
                }
                other => panic!("step {tiny}: {other:?}"),
            }
        }
        // The smallest step the message names is accepted, and the count is the estimate's.
        let n = points(&lv, 0.6).unwrap().len();
        assert!(n as f64 <= MAX_POINTS && n > 990_000, "{n} points at 0.6 px");
        assert_eq!(points(&lv, 50.0).unwrap().len(), 11 * 11);
    }
}
