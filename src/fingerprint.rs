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
//! - `first_tools`: share of first placements per tool name;
//! - `repeat_after_spot`: among the repeats, the share whose placement just before took their
//!   spot with another tool (a tool tried at a spot coming back after another tool failed
//!   there; 0 on a level without repeats).
//! - `policy`, `policy_first`: share of all placements, and of first placements, at a spot the
//!   run first took from its policy (later tools at that spot included). With an `Origin`
//!   column (`vtools eval --origins`) that is `Origin == policy`; without one, a placement whose
//!   x and y are both float32 values (shortest float32 text): the authors' policy samples are
//!   float32 and their prior and uniform samples float64 (their no-update runs have none).
//!
//! Pooled over levels: the share of repeats among all placements (`repeat_pooled`), the share
//! of repeats right after another tool at their spot (`repeat_after_spot_pooled`) and the
//! mean over levels of `attempts`.

use crate::compare::{counted_attempts, pearson, rmse, solves, BadTotalAttempts, CURVE_LEN};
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
    pub repeat_after_spot: f64,
    pub policy: f64,
    pub policy_first: f64,
    /// Each run's `TotalAttempts` (the resampling unit of [`bootstrap`]).
    #[serde(skip)]
    totals: Vec<i64>,
    /// Counts behind the pooled shares.
    #[serde(skip)]
    repeats: usize,
    #[serde(skip)]
    repeats_after_spot: usize,
}

/// The scalar statistics compared across levels, by name.
pub const SCALARS: [&str; 12] = [
    "solve",
    "first",
    "attempts",
    "repeat",
    "repeat_runs",
    "repeat_after_spot",
    "whole_y",
    "whole_y_first",
    "same_spot_second",
    "policy",
    "policy_first",
    "curve",
];

impl LevelPrint {
    fn scalar(&self, name: &str) -> f64 {
        match name {
            "solve" => self.solve,
            "first" => self.first,
            "attempts" => self.attempts,
            "repeat" => self.repeat,
            "repeat_runs" => self.repeat_runs,
            "repeat_after_spot" => self.repeat_after_spot,
            "whole_y" => self.whole_y,
            "whole_y_first" => self.whole_y_first,
            "same_spot_second" => self.same_spot_second,
            "policy" => self.policy,
            "policy_first" => self.policy_first,
            _ => f64::NAN,
        }
    }
}

/// A placement that may be a run's first or second (by AttemptNum, ties in file order).
#[derive(Clone, Debug)]
struct Pick {
    attempt: i64,
    seq: u64,
    tool: String,
    x: f64,
    y: f64,
    total: i64,
}

/// A placement of a run: its (AttemptNum, file order), tool and spot (x, y bits).
#[derive(Clone, Debug)]
struct Placed {
    at: (i64, u64),
    tool: String,
    spot: (u64, u64),
    policy: bool,
}

/// Whether `v` is a float32 value as its shortest text prints it (the text read back as f64):
/// how the authors' policy samples are told from their float64 prior samples.
pub fn is_f32_text(v: f64) -> bool {
    let f = v as f32;
    f.is_finite() && f.to_string().parse::<f64>() == Ok(v)
}

/// One run while its rows stream by: its placements (for repeats and what comes before them;
/// bounded by the run's length), how many lie at a whole-number y, and its first two
/// placements. Rows may come in any order within the run.
#[derive(Clone, Debug, Default)]
struct RunState {
    whole: usize,
    placements: Vec<Placed>,
    first: Option<Pick>,
    second: Option<Pick>,
}

impl RunState {
    fn add(&mut self, r: &ModelRow, seq: u64) {
        self.whole += (r.y == r.y.trunc()) as usize;
        self.placements.push(Placed {
            at: (r.attempt, seq),
            tool: r.tool.clone(),
            spot: (r.x.to_bits(), r.y.to_bits()),
            policy: match &r.origin {
                Some(o) => o == "policy",
                None => is_f32_text(r.x) && is_f32_text(r.y),
            },
        });
        let p = Pick { attempt: r.attempt, seq, tool: r.tool.clone(), x: r.x, y: r.y, total: r.total_attempts };
        let before = |a: &Pick, b: &Option<Pick>| b.as_ref().is_none_or(|b| (a.attempt, a.seq) < (b.attempt, b.seq));
        if before(&p, &self.first) {
            self.second = self.first.replace(p);
        } else if before(&p, &self.second) {
            self.second = Some(p);
        }
    }
}

/// A level's sums over its runs.
#[derive(Clone, Debug, Default)]
struct LevelSums {
    runs: usize,
    solved: usize,
    first: usize,
    attempts: f64,
    solved_at: [usize; CURVE_LEN],
    placements: usize,
    repeats: usize,
    repeat_runs: usize,
    repeats_after_spot: usize,
    whole: usize,
    whole_first: usize,
    second: usize,
    same_spot: usize,
    tools: BTreeMap<String, usize>,
    policy: usize,
    policy_first: usize,
    totals: Vec<i64>,
}

impl LevelSums {
    fn add(&mut self, mut run: RunState) {
        let Some(a) = run.first else { return };
        // The first placement's TotalAttempts, as the paper's statistics read it.
        let total = a.total;
        self.runs += 1;
        self.totals.push(total);
        if solves(total) {
            self.solved += 1;
            for s in self.solved_at.iter_mut().skip(total as usize - 1) {
                *s += 1;
            }
        }
        self.first += (total == 1) as usize;
        self.attempts += counted_attempts(total);
        // A repeat is a placement equal (tool, x, y) to an earlier one of the run.
        run.placements.sort_by_key(|p| p.at);
        let mut seen = HashSet::new();
        let mut repeats = 0;
        // Each spot's source is the source of the run's first placement there.
        let mut spot_policy: Vec<((u64, u64), bool)> = Vec::new();
        for (t, p) in run.placements.iter().enumerate() {
            let from_policy = match spot_policy.iter().find(|(s, _)| *s == p.spot) {
                Some(&(_, v)) => v,
                None => {
                    spot_policy.push((p.spot, p.policy));
                    p.policy
                }
            };
            self.policy += from_policy as usize;
            self.policy_first += (t == 0 && from_policy) as usize;
            if !seen.insert((&p.tool, p.spot)) {
                repeats += 1;
                let just_before = &run.placements[t - 1];
                self.repeats_after_spot += (just_before.spot == p.spot && just_before.tool != p.tool) as usize;
            }
        }
        self.placements += run.placements.len();
        self.repeats += repeats;
        self.repeat_runs += (repeats > 0) as usize;
        self.whole += run.whole;
        self.whole_first += (a.y == a.y.trunc()) as usize;
        if let Some(b) = &run.second {
            self.second += 1;
            self.same_spot += (a.x == b.x && a.y == b.y && a.tool != b.tool) as usize;
        }
        *self.tools.entry(a.tool).or_default() += 1;
    }

    fn print(mut self) -> LevelPrint {
        // Sorted, so resamples depend on the runs and not on the order the file lists them in.
        self.totals.sort_unstable();
        let n = self.runs as f64;
        let share = |k: usize, d: usize| if d == 0 { 0.0 } else { k as f64 / d as f64 };
        LevelPrint {
            runs: self.runs,
            placements: self.placements,
            solve: self.solved as f64 / n,
            first: self.first as f64 / n,
            attempts: self.attempts / n,
            curve: self.solved_at.iter().map(|&s| s as f64 / n).collect(),
            repeat: share(self.repeats, self.placements),
            repeat_runs: self.repeat_runs as f64 / n,
            whole_y: share(self.whole, self.placements),
            whole_y_first: self.whole_first as f64 / n,
            same_spot_second: share(self.same_spot, self.second),
            first_tools: self.tools.into_iter().map(|(t, k)| (t, k as f64 / n)).collect(),
            repeat_after_spot: share(self.repeats_after_spot, self.repeats),
            policy: share(self.policy, self.placements),
            policy_first: self.policy_first as f64 / n,
            repeats: self.repeats,
            repeats_after_spot: self.repeats_after_spot,
            totals: self.totals,
        }
    }
}

/// Fingerprints of every level of a run file, by level id (rows of a run may be anywhere).
pub fn fingerprint(rows: &[ModelRow]) -> BTreeMap<String, LevelPrint> {
    let mut runs: BTreeMap<&str, BTreeMap<i64, RunState>> = BTreeMap::new();
    for (seq, r) in rows.iter().enumerate() {
        runs.entry(&r.trial).or_default().entry(r.idx).or_default().add(r, seq as u64);
    }
    runs.into_iter()
        .map(|(trial, rs)| {
            let mut sums = LevelSums::default();
            rs.into_values().for_each(|run| sums.add(run));
            (trial.to_string(), sums.print())
        })
        .collect()
}

/// Why [`Fingerprinter::add`] refused a row.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FingerprintError {
    #[error(transparent)]
    BadTotalAttempts(#[from] BadTotalAttempts),
    /// A run's rows are not together (every file `vtools eval` and the authors wrote has them
    /// together); [`fingerprint`] on the rows in memory handles it.
    #[error("{file}: line {line}: run {idx} of {trial} continues after other runs' rows")]
    RunSplit { file: String, line: u64, trial: String, idx: i64 },
}

/// [`fingerprint`] a row at a time, for a file whose runs' rows are together: only the open
/// run's state is kept (its placements), each finished run is added to its level's
/// sums, and the finished runs' Idx values, kept per level as ranges, detect a run that comes
/// back ([`FingerprintError::RunSplit`]). Files write a level's runs in Idx order, so the
/// ranges are one or a few per level and memory does not grow with the file; in the worst case
/// (Idx values in random order) it grows by one range per run, never with a run's rows.
#[derive(Debug, Default)]
pub struct Fingerprinter {
    file: String,
    levels: BTreeMap<String, LevelSums>,
    open: Option<(String, i64, RunState)>,
    finished: BTreeMap<String, Ranges>,
    seq: u64,
}

/// A set of integers as disjoint inclusive ranges, start -> end.
#[derive(Debug, Default)]
struct Ranges(BTreeMap<i64, i64>);

impl Ranges {
    fn contains(&self, x: i64) -> bool {
        self.0.range(..=x).next_back().is_some_and(|(_, &end)| end >= x)
    }

    fn insert(&mut self, x: i64) {
        if self.contains(x) {
            return;
        }
        let left = self.0.range(..x).next_back().filter(|(_, &end)| end == x - 1).map(|(&s, _)| s);
        let right = x.checked_add(1).and_then(|n| self.0.remove(&n).map(|end| end));
        let start = left.unwrap_or(x);
        self.0.insert(start, right.unwrap_or(x));
    }
}

impl Fingerprinter {
    /// `file` names the source in errors.
    pub fn new(file: &str) -> Self {
        Fingerprinter { file: file.to_string(), ..Default::default() }
    }

    fn close(&mut self) {
        if let Some((trial, idx, run)) = self.open.take() {
            self.finished.entry(trial.clone()).or_default().insert(idx);
            self.levels.entry(trial).or_default().add(run);
        }
    }

    pub fn add(&mut self, r: &ModelRow) -> Result<(), FingerprintError> {
        BadTotalAttempts::check(&self.file, r)?;
        let same = self.open.as_ref().is_some_and(|(t, i, _)| *t == r.trial && *i == r.idx);
        if !same {
            self.close();
            if self.finished.get(&r.trial).is_some_and(|f| f.contains(r.idx)) {
                let (file, line, trial, idx) = (self.file.clone(), r.line, r.trial.clone(), r.idx);
                return Err(FingerprintError::RunSplit { file, line, trial, idx });
            }
            self.open = Some((r.trial.clone(), r.idx, RunState::default()));
        }
        self.seq += 1;
        self.open.as_mut().expect("opened above").2.add(r, self.seq);
        Ok(())
    }

    pub fn finish(mut self) -> BTreeMap<String, LevelPrint> {
        self.close();
        debug_assert!(self.finished.values().all(|r| r.0.iter().all(|(s, e)| s <= e)));
        self.levels.into_iter().map(|(k, s)| (k, s.print())).collect()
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
    /// Share of those repeats that come right after another tool at their spot.
    pub repeat_after_spot_pooled: [f64; 2],
    /// Levels in one file only.
    pub model_only: Vec<String>,
    pub reference_only: Vec<String>,
    /// Bootstrap 95% intervals of `solve`, `first` and `attempts`, by name (empty until
    /// [`bootstrap`] fills them).
    pub intervals: BTreeMap<String, StatIntervals>,
}

/// The statistics [`bootstrap`] resamples: those read off each run's `TotalAttempts`, each a
/// level's value from its runs' totals, read as the fingerprint and `vtools compare --humans` read them.
type TotalsStat = fn(&[i64]) -> f64;
const RESAMPLED: [(&str, TotalsStat); 3] = [
    ("solve", |t| t.iter().filter(|&&v| solves(v)).count() as f64 / t.len().max(1) as f64),
    ("first", |t| t.iter().filter(|&&v| v == 1).count() as f64 / t.len().max(1) as f64),
    ("attempts", |t| t.iter().map(|&v| counted_attempts(v)).sum::<f64>() / t.len().max(1) as f64),
];

/// Percentile bootstrap 95% intervals of one statistic's agreement across levels.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StatIntervals {
    /// Of Pearson r (`None` when every resample had a constant side).
    pub r: Option<[f64; 2]>,
    /// Of the mean absolute difference.
    pub mad: Option<[f64; 2]>,
}

/// Fills `cmp.intervals` from `resamples` resamples (0: leaves them empty) that draw each
/// level's runs with replacement, in both files independently. The run noise of the two files
/// is in the intervals: a file compared with itself gets a `mad` interval of what two files of
/// the same model and size differ by (its point value is 0), the floor under any target on
/// that difference.
pub fn bootstrap(cmp: &mut ModelComparison, resamples: usize, seed: u64) {
    use rand::{Rng, SeedableRng};
    cmp.intervals.clear();
    if resamples == 0 {
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // Per statistic, in the order of RESAMPLED: the resampled r and mean |diff| values, and
    // one resample's per-level values of both files.
    let mut draws: [(Vec<f64>, Vec<f64>); RESAMPLED.len()] = Default::default();
    let mut values: [(Vec<f64>, Vec<f64>); RESAMPLED.len()] = Default::default();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..resamples {
        for (x, y) in &mut values {
            x.clear();
            y.clear();
        }
        for [m, r] in cmp.levels.values() {
            for (src, out) in [(&m.totals, &mut a), (&r.totals, &mut b)] {
                out.clear();
                out.extend((0..src.len()).map(|_| src[rng.random_range(0..src.len())]));
            }
            for ((_, stat), (x, y)) in RESAMPLED.iter().zip(&mut values) {
                x.push(stat(&a));
                y.push(stat(&b));
            }
        }
        for ((x, y), (rs, mads)) in values.iter().zip(&mut draws) {
            let fit = StatFit::new(x, y);
            rs.extend(fit.r);
            mads.push(fit.mad);
        }
    }
    for ((name, _), (r, mad)) in RESAMPLED.iter().zip(draws) {
        let iv = StatIntervals { r: crate::compare::interval(r), mad: crate::compare::interval(mad) };
        cmp.intervals.insert(name.to_string(), iv);
    }
}

/// Compares two run files level by level.
pub fn compare_models(model: &[ModelRow], reference: &[ModelRow]) -> ModelComparison {
    compare_prints(fingerprint(model), fingerprint(reference))
}

/// Compares two files' fingerprints (from [`fingerprint`] or a [`Fingerprinter`]).
pub fn compare_prints(a: BTreeMap<String, LevelPrint>, b: BTreeMap<String, LevelPrint>) -> ModelComparison {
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
    let ratio = |k: usize, d: usize| if d == 0 { 0.0 } else { k as f64 / d as f64 };
    let pooled = |i: usize| {
        let (rep, pl) = levels.values().fold((0, 0), |(r, p), l| (r + l[i].repeats, p + l[i].placements));
        ratio(rep, pl)
    };
    let after_spot = |i: usize| {
        let (a, rep) = levels.values().fold((0, 0), |(a, r), l| (a + l[i].repeats_after_spot, r + l[i].repeats));
        ratio(a, rep)
    };
    ModelComparison {
        repeat_pooled: [pooled(0), pooled(1)],
        repeat_after_spot_pooled: [after_spot(0), after_spot(1)],
        model_only: a.keys().filter(|k| !b.contains_key(*k)).cloned().collect(),
        reference_only: b.keys().filter(|k| !a.contains_key(*k)).cloned().collect(),
        levels,
        fits,
        intervals: BTreeMap::new(),
    }
}
