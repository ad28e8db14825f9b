//! Replays recorded placements and measures agreement with the original engine's outcome
//! (`SuccessPlace`): overall, per level, on recorded successes and failures, and on the rows
//! whose original outcome is robust to 1 px shifts.

use crate::catalog;
use crate::data::PlacementRow;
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
    /// Rows left out under [`BadRows::Skip`], each with why.
    #[serde(skip)]
    pub skipped: Vec<ReplayError>,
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

/// What to do with a row whose level or tool is unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BadRows {
    /// Stop at the first one.
    Fail,
    /// Leave it out and report it in [`ReplayReport::skipped`].
    Skip,
}

/// The level (and its placement checker) of every row, checking each row's level and tool.
/// Returns the rows to replay and the ones left out.
fn resolve<'a>(
    rows: &'a [PlacementRow],
    bad: BadRows,
) -> Result<(BTreeMap<&'a str, (Level, PlacementChecker)>, Vec<&'a PlacementRow>, Vec<ReplayError>), ReplayError> {
    let mut levels: BTreeMap<&str, Option<(Level, PlacementChecker)>> = BTreeMap::new();
    let mut keep = Vec::with_capacity(rows.len());
    let mut skipped = Vec::new();
    for r in rows {
        let entry = levels.entry(r.trial.as_str()).or_insert_with(|| None);
        let problem = if entry.is_none() {
            match catalog::load(&r.trial) {
                Ok(level) => {
                    let checker = PlacementChecker::new(&level);
                    *entry = Some((level, checker));
                    None
                }
                Err(source) => Some(ReplayError::UnknownLevel { line: r.line, source }),
            }
        } else {
            None
        };
        let problem = problem.or_else(|| {
            let (level, _) = entry.as_ref()?;
            (!level.tools.iter().any(|t| t.name == r.tool)).then(|| ReplayError::UnknownTool {
                line: r.line,
                level: r.trial.clone(),
                tool: r.tool.clone(),
                available: level.tools.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", "),
            })
        });
        match (problem, bad) {
            (None, _) => keep.push(r),
            (Some(e), BadRows::Fail) => return Err(e),
            (Some(e), BadRows::Skip) => skipped.push(e),
        }
    }
    let levels = levels.into_iter().filter_map(|(k, v)| Some((k, v?))).collect();
    Ok((levels, keep, skipped))
}

/// Replays every row (in parallel natively). A placement our check refuses counts as a
/// failure, as in the original re-run; a row whose level or tool is unknown is an error, or
/// is left out and reported with `BadRows::Skip`.
pub fn replay(rows: &[PlacementRow], cfg: &PhysicsConfig, bad: BadRows) -> Result<ReplayReport, ReplayError> {
    let (levels, rows, skipped) = resolve(rows, bad)?;
    let outcomes = crate::par::map(&rows, |r: &&PlacementRow| {
        let (level, checker) = &levels[r.trial.as_str()];
        simulate_checked(checker, level, Some(&Action::new(r.tool.clone(), r.x, r.y)), cfg, None)
    });
    let mut report =
        ReplayReport { has_robust: rows.iter().any(|r| r.robust.is_some()), skipped, ..Default::default() };
    for (&r, o) in rows.iter().zip(outcomes) {
        let ours = o.status.is_solved();
        report.overall.add(r.success_place, ours, r.robust);
        report.levels.entry(r.trial.clone()).or_default().add(r.success_place, ours, r.robust);
        if ours != r.success_place {
            report.disagreements.push(Disagreement { row: r.clone(), ours: o });
        }
    }
    Ok(report)
}
