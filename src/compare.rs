//! Human-versus-model comparison with the paper's definitions (see `tests/data/README.md`).
//!
//! Per level:
//! - human accuracy: share of participants with a `SuccessPlace = True` placement made in the
//!   first 120 s (`Time < 120000` ms; no published placement lies exactly on the boundary, so the
//!   paper's numbers do not decide it and we take "within the first 120 s" literally);
//! - human attempts: placements made in the first 120 s, averaged over participants (a
//!   participant is anyone with a row for the level, so one whose only placement came after
//!   120 s counts with 0 placements, unsolved);
//! - model accuracy: share of runs with `TotalAttempts < 11` (11 = all placements failed);
//! - model attempts: `min(TotalAttempts, 10)` averaged over runs; one run is one `(Trial, Idx)`.
//!
//! Only levels present in both files are compared: the practice level FridgeMagnet, which the
//! human file has and the authors' model files lack, therefore drops out of the 20-level
//! comparison (it is listed in [`Comparison::human_only`]), but counts if a model file has it.
//!
//! Across levels: Pearson r and RMSE of model against human for accuracy and attempts, and the
//! mean over levels of the per-level mean attempts, each with a percentile bootstrap 95%
//! interval that resamples participants within each level (humans) and runs within each level
//! (model), so the level set stays fixed as in the paper.

use crate::data::{self, DataError, ModelRow, PlacementRow};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::BTreeMap;

/// Human placements count if made strictly before this many ms of level time.
pub const WINDOW_MS: f64 = 120_000.0;
/// `TotalAttempts` of a run whose placements all failed.
pub const UNSOLVED_TOTAL: i64 = 11;
/// Model attempts are capped here, so an unsolved run counts 10 placements.
pub const ATTEMPT_CAP: i64 = 10;
/// Whether a model run with this `TotalAttempts` (1..=[`UNSOLVED_TOTAL`]) solved its level.
pub(crate) fn solves(total: i64) -> bool {
    (1..UNSOLVED_TOTAL).contains(&total)
}

/// The placements a model run with this `TotalAttempts` counts for mean attempts.
pub(crate) fn counted_attempts(total: i64) -> f64 {
    total.clamp(0, ATTEMPT_CAP) as f64
}

/// Cumulative solution curves run over placements 1..=CURVE_LEN.
pub const CURVE_LEN: usize = 10;

/// A model row whose `TotalAttempts` is outside 1..=[`UNSOLVED_TOTAL`]: every reader of
/// model runs (comparison, fingerprint, replay) refuses it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: line {line}: {}", self.reason())]
pub struct BadTotalAttempts {
    pub file: String,
    pub line: u64,
    pub value: i64,
}

impl BadTotalAttempts {
    /// Checks `r`'s `TotalAttempts`; `file` names the source in the error.
    pub fn check(file: &str, r: &ModelRow) -> Result<(), BadTotalAttempts> {
        if (1..=UNSOLVED_TOTAL).contains(&r.total_attempts) {
            Ok(())
        } else {
            Err(BadTotalAttempts { file: file.to_string(), line: r.line, value: r.total_attempts })
        }
    }

    fn reason(&self) -> String {
        format!("TotalAttempts {} is outside 1..={UNSOLVED_TOTAL}", self.value)
    }
}

impl From<BadTotalAttempts> for DataError {
    fn from(e: BadTotalAttempts) -> DataError {
        let message = e.reason();
        DataError { file: e.file, line: e.line, message }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Data(#[from] DataError),
    #[error(transparent)]
    BadTotalAttempts(#[from] BadTotalAttempts),
    #[error("no level is in both files (humans: {humans:?}; model: {model:?})")]
    NoCommonLevels { humans: Vec<String>, model: Vec<String> },
}

/// Mixed into the seed of the runs-only resamples ([`Fit::r_ci_runs`]).
const RUNS_ONLY_STREAM: u64 = 0x5255_4e53; // "RUNS"

/// Bootstrap settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Number of resamples; 0 skips the intervals.
    pub bootstrap: usize,
    pub seed: u64,
    /// Targets for the accuracy r and the attempts r: with one, the comparison reports how many
    /// of the runs-alone resamples reach it ([`Fit::r_runs_reach`]).
    pub reach: [Option<f64>; 2],
}

impl Default for Options {
    fn default() -> Self {
        Options { bootstrap: 1000, seed: 0, reach: [None, None] }
    }
}

/// One participant on one level, or one model run: all the statistics need.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unit {
    /// Participant ID, or the run's Idx.
    pub id: String,
    /// 1-based placement that solved the level (humans: counted within the window).
    pub solved_at: Option<usize>,
    /// Placements counted for the attempts statistic.
    pub attempts: f64,
}

/// f64 in `total_cmp` order, as a map key.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TotalF64(f64);
impl Eq for TotalF64 {}
impl PartialOrd for TotalF64 {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for TotalF64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// One participant on one level while the file streams by. Their placements in the window,
/// in (AttemptNum, Time) order with ties in file order, decide `solved_at`: 1 + the number
/// of placements before the first successful one. Only the distinct (AttemptNum, Time) keys up
/// to the earliest success so far are kept (a later row can only come before it or count), so
/// the state is bounded by the participant's placements on the level, never by the file.
#[derive(Clone, Debug, Default)]
struct HumanUnit {
    /// Placements in the window.
    n: usize,
    /// Per key up to the earliest success: (rows, rows before the first success with this key,
    /// whether one succeeded).
    keys: BTreeMap<(i64, TotalF64), (usize, usize, bool)>,
    /// The earliest successful key so far.
    best: Option<(i64, TotalF64)>,
}

impl HumanUnit {
    fn add(&mut self, attempt: i64, time_ms: f64, success: bool) {
        self.n += 1;
        let key = (attempt, TotalF64(time_ms));
        if self.best.is_some_and(|b| key > b) {
            return;
        }
        let e = self.keys.entry(key).or_insert((0, 0, false));
        e.0 += 1;
        if !e.2 {
            if success {
                e.2 = true;
            } else {
                e.1 += 1;
            }
        }
        if success && self.best.is_none_or(|b| key < b) {
            self.best = Some(key);
            // Keys after the new earliest success only count in `n`.
            let mut tail = self.keys.split_off(&key);
            let v = tail.remove(&key).expect("just inserted");
            self.keys.insert(key, v);
        }
    }

    fn solved_at(&self) -> Option<usize> {
        let mut before = 0;
        for (rows, ahead, ok) in self.keys.values() {
            if *ok {
                return Some(before + ahead + 1);
            }
            before += rows;
        }
        None
    }
}

/// Per-participant results by level, built a row at a time ([`Self::add`]): memory grows with
/// participants x levels (each participant keeps [`HumanUnit`]'s bounded state), not with rows.
#[derive(Clone, Debug, Default)]
pub struct HumanUnits {
    levels: BTreeMap<String, BTreeMap<String, HumanUnit>>,
}

impl HumanUnits {
    pub fn add(&mut self, r: &PlacementRow) {
        let people = match self.levels.get_mut(&r.trial) {
            Some(p) => p,
            None => self.levels.entry(r.trial.clone()).or_default(),
        };
        let unit = match people.get_mut(&r.id) {
            Some(u) => u,
            None => people.entry(r.id.clone()).or_default(),
        };
        if r.time_ms < WINDOW_MS {
            unit.add(r.attempt, r.time_ms, r.success_place);
        }
    }

    pub fn finish(self) -> BTreeMap<String, Vec<Unit>> {
        self.levels
            .into_iter()
            .map(|(trial, people)| {
                let units = people
                    .into_iter()
                    .map(|(id, u)| Unit { id, solved_at: u.solved_at(), attempts: u.n as f64 })
                    .collect();
                (trial, units)
            })
            .collect()
    }
}

/// Per-participant results by level.
pub fn human_units(rows: &[PlacementRow]) -> BTreeMap<String, Vec<Unit>> {
    let mut b = HumanUnits::default();
    rows.iter().for_each(|r| b.add(r));
    b.finish()
}

/// Model runs by level, plus the runs whose rows disagree on `TotalAttempts`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelUnits {
    pub levels: BTreeMap<String, Vec<Unit>>,
    /// `(Trial, Idx)` of runs whose rows give different `TotalAttempts` (a published file
    /// reuses some Idx values); the first row's value is used, which reproduces the paper.
    pub inconsistent: Vec<(String, i64)>,
}

/// Model runs grouped a row at a time ([`Self::add`]): one `TotalAttempts` per run, so memory
/// grows with runs, not rows.
#[derive(Clone, Debug, Default)]
pub struct ModelUnitsBuilder {
    runs: BTreeMap<String, BTreeMap<i64, i64>>,
    inconsistent: Vec<(String, i64)>,
    seen_inconsistent: std::collections::HashSet<(String, i64)>,
}

impl ModelUnitsBuilder {
    /// Adds a row; `file` names the source in errors.
    pub fn add(&mut self, file: &str, r: &ModelRow) -> Result<(), CompareError> {
        BadTotalAttempts::check(file, r)?;
        let runs = match self.runs.get_mut(&r.trial) {
            Some(x) => x,
            None => self.runs.entry(r.trial.clone()).or_default(),
        };
        let first = *runs.entry(r.idx).or_insert(r.total_attempts);
        if first != r.total_attempts {
            let key = (r.trial.clone(), r.idx);
            if self.seen_inconsistent.insert(key.clone()) {
                self.inconsistent.push(key);
            }
        }
        Ok(())
    }

    pub fn finish(self) -> ModelUnits {
        let levels = self
            .runs
            .into_iter()
            .map(|(trial, rs)| {
                let units = rs
                    .into_iter()
                    .map(|(idx, total)| Unit {
                        id: idx.to_string(),
                        solved_at: solves(total).then_some(total as usize),
                        attempts: counted_attempts(total),
                    })
                    .collect();
                (trial, units)
            })
            .collect();
        ModelUnits { levels, inconsistent: self.inconsistent }
    }
}

/// Groups model rows into runs. `file` names the source in errors.
pub fn model_units(file: &str, rows: &[ModelRow]) -> Result<ModelUnits, CompareError> {
    let mut b = ModelUnitsBuilder::default();
    for r in rows {
        b.add(file, r)?;
    }
    Ok(b.finish())
}

fn accuracy(units: &[Unit]) -> f64 {
    units.iter().filter(|u| u.solved_at.is_some()).count() as f64 / units.len() as f64
}

fn mean_attempts(units: &[Unit]) -> f64 {
    units.iter().map(|u| u.attempts).sum::<f64>() / units.len() as f64
}

/// Fraction solved by placement k, k = 1..=CURVE_LEN.
fn curve(units: &[Unit]) -> Vec<f64> {
    (1..=CURVE_LEN)
        .map(|k| units.iter().filter(|u| u.solved_at.is_some_and(|s| s <= k)).count() as f64 / units.len() as f64)
        .collect()
}

/// One level's statistics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelStats {
    pub participants: usize,
    pub runs: usize,
    pub human_accuracy: f64,
    pub model_accuracy: f64,
    pub human_attempts: f64,
    pub model_attempts: f64,
    /// Fraction of participants solved by placement k (index k - 1), within the window.
    pub human_curve: Vec<f64>,
    /// Fraction of runs solved by placement k (index k - 1).
    pub model_curve: Vec<f64>,
}

/// Model-against-human fit of one statistic across levels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// Pearson r; `None` (JSON null) with fewer than 2 levels or no variance on a side.
    pub r: Option<f64>,
    pub rmse: f64,
    /// Bootstrap 95% intervals (`None` without resamples).
    pub r_ci: Option<[f64; 2]>,
    pub rmse_ci: Option<[f64; 2]>,
    /// The 95% interval of r when only the model's runs are resampled and the people stay as
    /// recorded: how far another file of the same number of runs of the same model could land
    /// from this r, which is what a target on this r (against these people) has to allow for.
    pub r_ci_runs: Option<[f64; 2]>,
    /// With a target in [`Options::reach`]: the share of those runs-alone resamples whose r is at
    /// least the target, i.e. how often another file of as many runs of this model would meet it.
    pub r_runs_reach: Option<f64>,
    /// Means over levels.
    pub human_mean: f64,
    pub model_mean: f64,
}

/// Mean over levels of the per-level mean attempts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeanAttempts {
    pub human: f64,
    pub model: f64,
    pub human_ci: Option<[f64; 2]>,
    pub model_ci: Option<[f64; 2]>,
}

/// The comparison. Serializes to `{"levels":…,"accuracy":…,"attempts":…,"mean_attempts":…}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    pub levels: BTreeMap<String, LevelStats>,
    pub accuracy: Fit,
    pub attempts: Fit,
    pub mean_attempts: MeanAttempts,
    /// Levels only in the human file (left out).
    #[serde(skip)]
    pub human_only: Vec<String>,
    /// Levels only in the model file (left out).
    #[serde(skip)]
    pub model_only: Vec<String>,
    /// See [`ModelUnits::inconsistent`].
    #[serde(skip)]
    pub inconsistent_runs: Vec<(String, i64)>,
    /// Resamples whose Pearson r was undefined (left out of the r intervals): accuracy, attempts.
    #[serde(skip)]
    pub undefined_resamples: [usize; 2],
}

/// Pearson correlation; `None` with fewer than 2 points or a constant side.
pub fn pearson(xs: &[f64], ys: &[f64]) -> Option<f64> {
    let n = xs.len();
    if n < 2 || ys.len() != n {
        return None;
    }
    let (mx, my) = (mean(xs), mean(ys));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// Root mean squared difference.
pub fn rmse(xs: &[f64], ys: &[f64]) -> f64 {
    (xs.iter().zip(ys).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / xs.len() as f64).sqrt()
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Percentile interval (linear interpolation between order statistics); `None` if empty.
pub(crate) fn interval(mut v: Vec<f64>) -> Option<[f64; 2]> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let h = p * (v.len() - 1) as f64;
        let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
        v[lo] + (h - lo as f64) * (v[hi] - v[lo])
    };
    Some([q(0.025), q(0.975)])
}

/// Across-level statistics of per-level (human, model) accuracy and attempts.
struct Summary {
    acc_r: Option<f64>,
    acc_rmse: f64,
    att_r: Option<f64>,
    att_rmse: f64,
    human_att: f64,
    model_att: f64,
}

fn summarize(ha: &[f64], ma: &[f64], ht: &[f64], mt: &[f64]) -> Summary {
    Summary {
        acc_r: pearson(ha, ma),
        acc_rmse: rmse(ha, ma),
        att_r: pearson(ht, mt),
        att_rmse: rmse(ht, mt),
        human_att: mean(ht),
        model_att: mean(mt),
    }
}

fn resample(units: &[Unit], rng: &mut ChaCha8Rng, out: &mut Vec<Unit>) {
    out.clear();
    out.extend((0..units.len()).map(|_| units[rng.random_range(0..units.len())].clone()));
}

/// Compares grouped human and model units over the levels both have.
pub fn compare_units(
    humans: &BTreeMap<String, Vec<Unit>>,
    model: &ModelUnits,
    opts: &Options,
) -> Result<Comparison, CompareError> {
    let common: Vec<&String> =
        humans.keys().filter(|k| model.levels.contains_key(*k) && !humans[*k].is_empty()).collect();
    if common.is_empty() {
        return Err(CompareError::NoCommonLevels {
            humans: humans.keys().cloned().collect(),
            model: model.levels.keys().cloned().collect(),
        });
    }
    let pairs: Vec<(&[Unit], &[Unit])> =
        common.iter().map(|k| (humans[*k].as_slice(), model.levels[*k].as_slice())).collect();
    let levels: BTreeMap<String, LevelStats> = common
        .iter()
        .zip(&pairs)
        .map(|(k, (h, m))| {
            let s = LevelStats {
                participants: h.len(),
                runs: m.len(),
                human_accuracy: accuracy(h),
                model_accuracy: accuracy(m),
                human_attempts: mean_attempts(h),
                model_attempts: mean_attempts(m),
                human_curve: curve(h),
                model_curve: curve(m),
            };
            ((*k).clone(), s)
        })
        .collect();
    let col = |f: fn(&LevelStats) -> f64| levels.values().map(f).collect::<Vec<f64>>();
    let (ha, ma) = (col(|s| s.human_accuracy), col(|s| s.model_accuracy));
    let (ht, mt) = (col(|s| s.human_attempts), col(|s| s.model_attempts));
    let point = summarize(&ha, &ma, &ht, &mt);

    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut boot: [Vec<f64>; 6] = Default::default();
    let mut undefined = [0usize; 2];
    let (mut hb, mut mb) = (Vec::new(), Vec::new());
    let n = pairs.len();
    let (mut bha, mut bma, mut bht, mut bmt) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for _ in 0..opts.bootstrap {
        for (i, (h, m)) in pairs.iter().enumerate() {
            resample(h, &mut rng, &mut hb);
            resample(m, &mut rng, &mut mb);
            (bha[i], bht[i], bma[i], bmt[i]) = (accuracy(&hb), mean_attempts(&hb), accuracy(&mb), mean_attempts(&mb));
        }
        let s = summarize(&bha, &bma, &bht, &bmt);
        match s.acc_r {
            Some(r) => boot[0].push(r),
            None => undefined[0] += 1,
        }
        match s.att_r {
            Some(r) => boot[2].push(r),
            None => undefined[1] += 1,
        }
        boot[1].push(s.acc_rmse);
        boot[3].push(s.att_rmse);
        boot[4].push(s.human_att);
        boot[5].push(s.model_att);
    }
    let [acc_r, acc_e, att_r, att_e, h_att, m_att] = boot.map(interval);

    // The people fixed, the runs resampled: a second stream, so the intervals above stay as
    // they were for the same seed.
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ RUNS_ONLY_STREAM);
    let mut runs_only: [Vec<f64>; 2] = Default::default();
    for _ in 0..opts.bootstrap {
        for (i, (_, m)) in pairs.iter().enumerate() {
            resample(m, &mut rng, &mut mb);
            (bma[i], bmt[i]) = (accuracy(&mb), mean_attempts(&mb));
        }
        runs_only[0].extend(pearson(&ha, &bma));
        runs_only[1].extend(pearson(&ht, &bmt));
    }
    let [acc_reach, att_reach] = [0, 1].map(|i| {
        let (target, rs) = (opts.reach[i]?, &runs_only[i]);
        (!rs.is_empty()).then(|| rs.iter().filter(|&&r| r >= target).count() as f64 / rs.len() as f64)
    });
    let [acc_r_runs, att_r_runs] = runs_only.map(interval);

    Ok(Comparison {
        accuracy: Fit {
            r: point.acc_r,
            rmse: point.acc_rmse,
            r_ci: acc_r,
            rmse_ci: acc_e,
            r_ci_runs: acc_r_runs,
            r_runs_reach: acc_reach,
            human_mean: mean(&ha),
            model_mean: mean(&ma),
        },
        attempts: Fit {
            r: point.att_r,
            rmse: point.att_rmse,
            r_ci: att_r,
            rmse_ci: att_e,
            r_ci_runs: att_r_runs,
            r_runs_reach: att_reach,
            human_mean: point.human_att,
            model_mean: point.model_att,
        },
        mean_attempts: MeanAttempts {
            human: point.human_att,
            model: point.model_att,
            human_ci: h_att,
            model_ci: m_att,
        },
        levels,
        human_only: humans.keys().filter(|k| !model.levels.contains_key(*k)).cloned().collect(),
        model_only: model.levels.keys().filter(|k| !humans.contains_key(*k)).cloned().collect(),
        inconsistent_runs: model.inconsistent.clone(),
        undefined_resamples: undefined,
    })
}

/// Compares parsed rows. `model_file` names the model source in errors.
pub fn compare(
    humans: &[PlacementRow],
    model_file: &str,
    model: &[ModelRow],
    opts: &Options,
) -> Result<Comparison, CompareError> {
    compare_units(&human_units(humans), &model_units(model_file, model)?, opts)
}

/// Reads both CSVs and compares them. Unreadable model lines are skipped (one published file
/// has a few) and returned; unreadable human lines are errors.
pub fn compare_csv(
    humans_file: &str,
    humans_text: &str,
    model_file: &str,
    model_text: &str,
    opts: &Options,
) -> Result<(Comparison, Vec<DataError>), CompareError> {
    let mut humans = HumanUnits::default();
    for r in data::placements(humans_file, humans_text.as_bytes())? {
        humans.add(&r?);
    }
    let (model, skipped) = data::read_model_rows(model_file, model_text, true)?;
    let model = model_units(model_file, &model)?;
    Ok((compare_units(&humans.finish(), &model, opts)?, skipped))
}

/// Reads both CSVs a record at a time, aggregating as it goes (memory grows with participants
/// and runs, not with rows): the streaming form of [`compare_csv`] that `vtools compare` uses.
/// Unreadable model lines are skipped and counted (as in [`compare_csv`]); unreadable human
/// lines are errors unless `skip_bad_humans`. Returns the comparison and what each reader left
/// out (humans, model).
pub fn compare_readers<H: std::io::Read, M: std::io::Read>(
    humans: data::PlacementReader<H>,
    model: data::ModelReader<M>,
    skip_bad_humans: bool,
    opts: &Options,
) -> Result<(Comparison, data::Skipped, data::Skipped), CompareError> {
    let mut hu = HumanUnits::default();
    let mut humans = humans.skip_bad(skip_bad_humans);
    for r in &mut humans {
        hu.add(&r?);
    }
    let mut model = model.skip_bad(true);
    let mut mu = ModelUnitsBuilder::default();
    let file = model.file().to_string();
    for r in &mut model {
        mu.add(&file, &r?)?;
    }
    let cmp = compare_units(&hu.finish(), &mu.finish(), opts)?;
    Ok((cmp, humans.skipped().clone(), model.skipped().clone()))
}
