//! Simulation speed on recorded placements: one thread, time from world construction to the
//! end of the run, per placement. The clock is passed in (native `Instant`, or the host's
//! `performance.now()` in wasm) so the same code measures both builds.

use crate::catalog;
use crate::data::PlacementRow;
use crate::placement::PlacementChecker;
use crate::replay::ReplayError;
use crate::simulate::{simulate_checked, Action};
use crate::world::PhysicsConfig;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize)]
pub struct LevelBench {
    pub placements: usize,
    pub median_ms: f64,
    pub placements_per_s: f64,
    /// Physics steps per placement, on average.
    pub mean_steps: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub median_ms: f64,
    pub placements_per_s: f64,
    pub placements: usize,
    pub levels: BTreeMap<String, LevelBench>,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The first `per_level` rows of each level, in file order.
pub fn first_per_level(rows: &[PlacementRow], per_level: usize) -> Vec<PlacementRow> {
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    rows.iter()
        .filter(|r| {
            let n = seen.entry(r.trial.as_str()).or_default();
            *n += 1;
            *n <= per_level
        })
        .cloned()
        .collect()
}

/// Times every row once; `now_ms` is a monotonic clock in milliseconds.
pub fn bench(rows: &[PlacementRow], cfg: &PhysicsConfig, now_ms: &dyn Fn() -> f64) -> Result<BenchReport, ReplayError> {
    let mut per_level: BTreeMap<String, (Vec<f64>, u64)> = BTreeMap::new();
    let mut all = Vec::with_capacity(rows.len());
    let mut cache = BTreeMap::new();
    for r in rows {
        if !cache.contains_key(&r.trial) {
            let level = catalog::load(&r.trial).map_err(|source| ReplayError::UnknownLevel { line: r.line, source })?;
            cache.insert(r.trial.clone(), level);
        }
        let level = &cache[&r.trial];
        let action = Action::new(r.tool.clone(), r.x, r.y);
        let t0 = now_ms();
        let checker = PlacementChecker::new(level);
        let o = simulate_checked(&checker, level, Some(&action), cfg, None);
        let dt = now_ms() - t0;
        let e = per_level.entry(r.trial.clone()).or_default();
        e.0.push(dt);
        e.1 += o.steps as u64;
        all.push(dt);
    }
    let total_ms: f64 = all.iter().sum();
    let levels = per_level
        .into_iter()
        .map(|(k, (mut v, steps))| {
            let n = v.len();
            let sum: f64 = v.iter().sum();
            let b = LevelBench {
                placements: n,
                median_ms: median(&mut v),
                placements_per_s: if sum > 0.0 { n as f64 * 1000.0 / sum } else { 0.0 },
                mean_steps: steps as f64 / n as f64,
            };
            (k, b)
        })
        .collect();
    Ok(BenchReport {
        placements: all.len(),
        median_ms: median(&mut all),
        placements_per_s: if total_ms > 0.0 { rows.len() as f64 * 1000.0 / total_ms } else { 0.0 },
        levels,
    })
}
