//! Replays recorded placements and measures agreement with the original engine's outcome
//! (`SuccessPlace`): overall, per level, on recorded successes and failures, and on the rows
//! whose original outcome is robust to 1 px shifts.

use crate::catalog;
use crate::compare::{BadTotalAttempts, UNSOLVED_TOTAL};
use crate::data::{ModelRow, PlacementRow};
use crate::level::Level;
use crate::placement::PlacementChecker;
use crate::simulate::{simulate_checked, Action, Outcome};
use crate::world::PhysicsConfig;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Agreement {
    pub total: usize,
    pub agree: usize,
    /// Recorded successes, and how many we reproduce.
    pub successes: usize,
    pub success_agree: usize,
    pub failures: usize,
    pub fail_agree: usize,
    /// Rows marked Robust, and agreement on them.
    pub robust: usize,
    pub robust_agree: usize,
}

fn ratio(k: usize, n: usize) -> Option<f64> {
    (n > 0).then(|| k as f64 / n as f64)
}

impl Agreement {
    fn add(&mut self, recorded: bool, ours: bool, robust: Option<bool>) {
        let ok = recorded == ours;
        self.total += 1;
        self.agree += ok as usize;
        if recorded {
            self.successes += 1;
            self.success_agree += ok as usize;
        } else {
            self.failures += 1;
            self.fail_agree += ok as usize;
        }
        if robust == Some(true) {
            self.robust += 1;
            self.robust_agree += ok as usize;
        }
    }
    pub fn rate(&self) -> Option<f64> {
        ratio(self.agree, self.total)
    }
    /// success -> success
    pub fn success_rate(&self) -> Option<f64> {
        ratio(self.success_agree, self.successes)
    }
    /// fail -> fail
    pub fn fail_rate(&self) -> Option<f64> {
        ratio(self.fail_agree, self.failures)
    }
    pub fn robust_rate(&self) -> Option<f64> {
        ratio(self.robust_agree, self.robust)
    }
    /// Share of rows that solved in the original engine.
    pub fn recorded_solved(&self) -> Option<f64> {
        ratio(self.successes, self.total)
    }
    /// Share of rows that solve here.
    pub fn ours_solved(&self) -> Option<f64> {
        ratio(self.success_agree + self.failures - self.fail_agree, self.total)
    }
}

/// One placement of a model run (the authors' schema) as a recorded placement: the original
/// engine solved it exactly when it is the last placement of a solved run (a run stops at its
/// first success; `TotalAttempts` 11 marks a run whose placements all failed). Its `ID` is
/// `run IDX`. A `TotalAttempts` outside 1..=11 is refused, as `compare` refuses it (`file`
/// names the source in the error).
pub fn run_placement(file: &str, r: &ModelRow) -> Result<PlacementRow, BadTotalAttempts> {
    BadTotalAttempts::check(file, r)?;
    let solved = r.total_attempts < UNSOLVED_TOTAL;
    Ok(PlacementRow {
        line: r.line,
        id: format!("run {}", r.idx),
        trial: r.trial.clone(),
        attempt: r.attempt,
        tool: r.tool.clone(),
        x: r.x,
        y: r.y,
        time_ms: 0.0,
        success_trial: Some(solved),
        trial_order: None,
        success_place: solved && r.attempt == r.total_attempts - 1,
        robust: None,
    })
}

#[derive(Clone, Debug, Serialize)]
pub struct Disagreement {
    pub row: PlacementRow,
    pub ours: Outcome,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct ReplayReport {
    pub overall: Agreement,
    pub levels: BTreeMap<String, Agreement>,
    pub disagreements: Vec<Disagreement>,
    pub has_robust: bool,
    /// Rows left out under [`BadRows::Skip`], each with why (the first [`SKIPPED_KEPT`]).
    #[serde(skip)]
    pub skipped: Vec<ReplayError>,
    /// How many rows were left out under [`BadRows::Skip`].
    #[serde(skip)]
    pub skipped_count: usize,
}

/// A row that names something the project does not have, with its line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    #[error("line {line}: {source}")]
    UnknownLevel { line: u64, source: catalog::CatalogError },
    /// The level exists but has no such tool: the row is from another level or mistyped, and
    /// counting it as a failed placement would bias the agreement silently.
    #[error("line {line}: level '{level}' has no tool '{tool}' (it has {available})")]
    UnknownTool { line: u64, level: String, tool: String, available: String },
}

/// Why [`Replayer::add_level`] refused a level: its id is taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LevelClash {
    #[error("level id '{0}' is a built-in level (rename the file)")]
    BuiltIn(String),
    #[error("level id '{0}' is given twice")]
    Twice(String),
}

/// What to do with a row whose level or tool is unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BadRows {
    /// Stop at the first one.
    Fail,
    /// Leave it out and report it in [`ReplayReport::skipped`].
    Skip,
}

/// The levels (and placement checkers) met so far, or why the catalog has no such level.
type Levels = BTreeMap<String, Result<(Level, PlacementChecker), catalog::CatalogError>>;

/// Why a row cannot be replayed, if it cannot: its level is unknown or lacks its tool.
fn check(levels: &mut Levels, r: &PlacementRow) -> Option<ReplayError> {
    if !levels.contains_key(&r.trial) {
        let entry = catalog::load(&r.trial).map(|level| {
            let checker = PlacementChecker::new(&level);
            (level, checker)
        });
        // Unknown ids are remembered up to a bound, so a file of garbage names cannot grow it.
        if entry.is_ok() || levels.len() < 1000 {
            levels.insert(r.trial.clone(), entry);
        } else if let Err(source) = entry {
            return Some(ReplayError::UnknownLevel { line: r.line, source });
        }
    }
    match &levels[&r.trial] {
        Err(source) => Some(ReplayError::UnknownLevel { line: r.line, source: source.clone() }),
        Ok((level, _)) => (!level.tools.iter().any(|t| t.name == r.tool)).then(|| ReplayError::UnknownTool {
            line: r.line,
            level: r.trial.clone(),
            tool: r.tool.clone(),
            available: level.tools.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", "),
        }),
    }
}

/// Rows left out under [`BadRows::Skip`]: at most this many reasons are kept (all are counted).
pub const SKIPPED_KEPT: usize = 20;

/// Replays rows chunk by chunk and aggregates as it goes, so a caller reading a file a chunk at
/// a time needs memory for one chunk, the levels met and the disagreements it keeps.
pub struct Replayer<'a> {
    cfg: &'a PhysicsConfig,
    bad: BadRows,
    levels: Levels,
    report: ReplayReport,
}

impl<'a> Replayer<'a> {
    pub fn new(cfg: &'a PhysicsConfig, bad: BadRows) -> Self {
        Replayer { cfg, bad, levels: BTreeMap::new(), report: ReplayReport::default() }
    }

    /// Adds a level besides the built-in ones (e.g. a level file): rows whose `Trial` is its
    /// id replay on it. Refused if the id is a built-in level's or one added before. Add the
    /// levels before the first [`Replayer::push`] (rows pushed earlier were matched without it).
    pub fn add_level(&mut self, level: Level) -> Result<(), LevelClash> {
        if catalog::entry(&level.id).is_some() {
            return Err(LevelClash::BuiltIn(level.id));
        }
        // An `Err` entry is an id earlier rows named and the catalog lacks: known from now on.
        if let Some(Ok(_)) = self.levels.get(&level.id) {
            return Err(LevelClash::Twice(level.id));
        }
        let checker = PlacementChecker::new(&level);
        self.levels.insert(level.id.clone(), Ok((level, checker)));
        Ok(())
    }

    /// Replays `rows` (in parallel natively) and adds them to the report; each disagreement
    /// goes to `disagree` (which may keep it or write it out). A placement our check refuses
    /// counts as a failure, as in the original re-run; a row whose level or tool is unknown is
    /// an error, or is left out and counted with `BadRows::Skip`.
    pub fn push(&mut self, rows: &[PlacementRow], disagree: &mut dyn FnMut(Disagreement)) -> Result<(), ReplayError> {
        let mut keep = Vec::with_capacity(rows.len());
        for r in rows {
            match (check(&mut self.levels, r), self.bad) {
                (None, _) => keep.push(r),
                (Some(e), BadRows::Fail) => return Err(e),
                (Some(e), BadRows::Skip) => {
                    self.report.skipped_count += 1;
                    if self.report.skipped.len() < SKIPPED_KEPT {
                        self.report.skipped.push(e);
                    }
                }
            }
        }
        let levels = &self.levels;
        let cfg = self.cfg;
        let outcomes = crate::par::map(&keep, |r: &&PlacementRow| {
            let (level, checker) = levels[&r.trial].as_ref().ok().expect("checked above");
            simulate_checked(checker, level, Some(&Action::new(r.tool.clone(), r.x, r.y)), cfg, None)
        });
        let report = &mut self.report;
        for (&r, o) in keep.iter().zip(outcomes) {
            let ours = o.status.is_solved();
            report.has_robust |= r.robust.is_some();
            report.overall.add(r.success_place, ours, r.robust);
            report.levels.entry(r.trial.clone()).or_default().add(r.success_place, ours, r.robust);
            if ours != r.success_place {
                disagree(Disagreement { row: r.clone(), ours: o });
            }
        }
        Ok(())
    }

    pub fn finish(self) -> ReplayReport {
        self.report
    }
}

/// Replays every row (in parallel natively); see [`Replayer::push`]. The report keeps every
/// disagreement.
pub fn replay(rows: &[PlacementRow], cfg: &PhysicsConfig, bad: BadRows) -> Result<ReplayReport, ReplayError> {
    let mut r = Replayer::new(cfg, bad);
    let mut dis = Vec::new();
    r.push(rows, &mut |d| dis.push(d))?;
    let mut report = r.finish();
    report.disagreements = dis;
    Ok(report)
}
