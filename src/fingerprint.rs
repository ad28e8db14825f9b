//! Model against model: the behavioural fingerprint of a file of model runs (authors' schema
//! `Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY`) beside a reference file's, level by
//! level, and how well each statistic agrees across levels (Pearson r, RMSE, mean |diff|).
//!
//! Per level (a run is one `(Trial, Idx)`; its placements in `AttemptNum` order):
//! - `solve`: share of runs with `TotalAttempts < 11`; `first`: share with `TotalAttempts == 1`;
//! - `attempts`: mean of `min(TotalAttempts, 10)` (the paper's definition);
//! - `curve`: share of runs solved by placement k, k = 1..=10;
//! - `repeat`: share of placements that repeat an earlier placement of the same run exactly
//!   (same tool, x and y), and `repeat_runs`: share of runs with at least one;
//! - `whole_y`, `whole_y_first`: share of all placements, and of first placements, whose y is a
//!   whole number (where an object-based prior with a clearance rule puts tools flush on a
//!   floor or under an object; uniform and policy samples almost never are);
//! - `same_spot_second`: among runs with a second placement, the share whose second placement
//!   takes the first one's position with another tool;
//! - `first_tools`: share of first placements per tool name.
//!
//! Pooled over levels: the share of repeats among all placements (`repeat_pooled`) and the
//! mean over levels of `attempts`.

use crate::compare::{pearson, rmse, ATTEMPT_CAP, CURVE_LEN, UNSOLVED_TOTAL};
use crate::data::ModelRow;
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};

/// One level's fingerprint.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelPrint {
    pub runs: usize,
    pub placements: usize,
    pub solve: f64,
    pub first: f64,
    pub attempts: f64,
    pub curve: Vec<f64>,
    pub repeat: f64,
    pub repeat_runs: f64,
    pub whole_y: f64,
    pub whole_y_first: f64,
    pub same_spot_second: f64,
    pub first_tools: BTreeMap<String, f64>,
    /// Counts behind the pooled shares.
    #[serde(skip)]
    repeats: usize,
}

/// The scalar statistics compared across levels, by name.
pub const SCALARS: [&str; 9] =
    ["solve", "first", "attempts", "repeat", "repeat_runs", "whole_y", "whole_y_first", "same_spot_second", "curve"];

impl LevelPrint {
    fn scalar(&self, name: &str) -> f64 {
        match name {
            "solve" => self.solve,
            "first" => self.first,
            "attempts" => self.attempts,
            "repeat" => self.repeat,
            "repeat_runs" => self.repeat_runs,
            "whole_y" => self.whole_y,
            "whole_y_first" => self.whole_y_first,
            "same_spot_second" => self.same_spot_second,
            _ => f64::NAN,
        }
    }
}

/// Fingerprints of every level of a run file, by level id.
pub fn fingerprint(rows: &[ModelRow]) -> BTreeMap<String, LevelPrint> {
    let mut runs: BTreeMap<&str, BTreeMap<i64, Vec<&ModelRow>>> = BTreeMap::new();
    for r in rows {
        runs.entry(&r.trial).or_default().entry(r.idx).or_default().push(r);
    }
    runs.into_iter().map(|(trial, rs)| (trial.to_string(), level_print(rs.into_values().collect()))).collect()
}

fn level_print(mut runs: Vec<Vec<&ModelRow>>) -> LevelPrint {
    let n = runs.len() as f64;
    let (mut solved, mut first, mut attempts) = (0usize, 0usize, 0.0);
    let mut solved_at = vec![0usize; CURVE_LEN];
    let (mut placements, mut repeats, mut repeat_runs, mut whole, mut whole_first) = (0, 0, 0, 0, 0);
    let (mut second, mut same_spot) = (0usize, 0usize);
    let mut tools: BTreeMap<String, usize> = BTreeMap::new();
    for run in &mut runs {
        run.sort_by_key(|r| r.attempt);
        // The first row's TotalAttempts, as the paper's statistics read it.
        let total = run[0].total_attempts;
        if total < UNSOLVED_TOTAL {
            solved += 1;
            for s in solved_at.iter_mut().skip(total as usize - 1) {
                *s += 1;
            }
        }
        first += (total == 1) as usize;
        attempts += total.min(ATTEMPT_CAP) as f64;
        let mut seen: HashSet<(&str, u64, u64)> = HashSet::new();
        let mut repeated = false;
        for r in run.iter() {
            placements += 1;
            if !seen.insert((r.tool.as_str(), r.x.to_bits(), r.y.to_bits())) {
                repeats += 1;
                repeated = true;
            }
            whole += (r.y == r.y.trunc()) as usize;
        }
        repeat_runs += repeated as usize;
        whole_first += (run[0].y == run[0].y.trunc()) as usize;
        *tools.entry(run[0].tool.clone()).or_default() += 1;
        if let [a, b, ..] = run.as_slice() {
            second += 1;
            same_spot += (a.x == b.x && a.y == b.y && a.tool != b.tool) as usize;
        }
    }
    let share = |k: usize, d: usize| if d == 0 { 0.0 } else { k as f64 / d as f64 };
    LevelPrint {
        runs: runs.len(),
        placements,
        solve: solved as f64 / n,
        first: first as f64 / n,
        attempts: attempts / n,
        curve: solved_at.iter().map(|&s| s as f64 / n).collect(),
        repeat: share(repeats, placements),
        repeat_runs: repeat_runs as f64 / n,
        whole_y: share(whole, placements),
        whole_y_first: whole_first as f64 / n,
        same_spot_second: share(same_spot, second),
        first_tools: tools.into_iter().map(|(t, k)| (t, k as f64 / n)).collect(),
        repeats,
    }
}

/// Agreement of one statistic across levels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatFit {
    /// Pearson r (`None` with fewer than 2 points or a constant side).
    pub r: Option<f64>,
    pub rmse: f64,
    /// Mean absolute difference.
    pub mad: f64,
    /// Means over levels of the model and of the reference.
    pub model_mean: f64,
    pub reference_mean: f64,
}

impl StatFit {
    fn new(model: &[f64], reference: &[f64]) -> StatFit {
        let n = model.len().max(1) as f64;
        StatFit {
            r: pearson(model, reference),
            rmse: if model.is_empty() { 0.0 } else { rmse(model, reference) },
            mad: model.iter().zip(reference).map(|(a, b)| (a - b).abs()).sum::<f64>() / n,
            model_mean: model.iter().sum::<f64>() / n,
            reference_mean: reference.iter().sum::<f64>() / n,
        }
    }
}

/// A model file's fingerprint beside a reference file's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelComparison {
    /// Levels in both files: (model, reference).
    pub levels: BTreeMap<String, [LevelPrint; 2]>,
    /// Across levels, by statistic name (see [`SCALARS`]; `curve` pools levels x placements,
    /// `first_tools` pools levels x tools).
    pub fits: BTreeMap<String, StatFit>,
    /// Share of repeats among all placements of the compared levels: model, reference.
    pub repeat_pooled: [f64; 2],
    /// Levels in one file only.
    pub model_only: Vec<String>,
    pub reference_only: Vec<String>,
}

/// Compares two run files level by level.
pub fn compare_models(model: &[ModelRow], reference: &[ModelRow]) -> ModelComparison {
    let (a, b) = (fingerprint(model), fingerprint(reference));
    let levels: BTreeMap<String, [LevelPrint; 2]> =
        a.iter().filter_map(|(k, m)| b.get(k).map(|r| (k.clone(), [m.clone(), r.clone()]))).collect();
    let mut fits = BTreeMap::new();
    for name in SCALARS {
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for [m, r] in levels.values() {
            if name == "curve" {
                xs.extend(&m.curve);
                ys.extend(&r.curve);
            } else {
                xs.push(m.scalar(name));
                ys.push(r.scalar(name));
            }
        }
        fits.insert(name.to_string(), StatFit::new(&xs, &ys));
    }
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for [m, r] in levels.values() {
        let names: std::collections::BTreeSet<&String> = m.first_tools.keys().chain(r.first_tools.keys()).collect();
        for t in names {
            xs.push(m.first_tools.get(t).copied().unwrap_or(0.0));
            ys.push(r.first_tools.get(t).copied().unwrap_or(0.0));
        }
    }
    fits.insert("first_tools".to_string(), StatFit::new(&xs, &ys));
    let pooled = |i: usize| {
        let (rep, pl) = levels.values().fold((0, 0), |(r, p), l| (r + l[i].repeats, p + l[i].placements));
        if pl == 0 {
            0.0
        } else {
            rep as f64 / pl as f64
        }
    };
    ModelComparison {
        repeat_pooled: [pooled(0), pooled(1)],
        model_only: a.keys().filter(|k| !b.contains_key(*k)).cloned().collect(),
        reference_only: b.keys().filter(|k| !a.contains_key(*k)).cloned().collect(),
        levels,
        fits,
    }
}
