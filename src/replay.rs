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
}

/// An unknown level in a placement file, with its line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {source}")]
pub struct ReplayError {
    pub line: u64,
    pub source: catalog::CatalogError,
}

/// Replays every row (in parallel natively). A placement our check refuses counts as a
/// failure, as in the original re-run.
pub fn replay(rows: &[PlacementRow], cfg: &PhysicsConfig) -> Result<ReplayReport, ReplayError> {
    let mut levels: BTreeMap<&str, (Level, PlacementChecker)> = BTreeMap::new();
    for r in rows {
        if !levels.contains_key(r.trial.as_str()) {
            let level = catalog::load(&r.trial).map_err(|source| ReplayError { line: r.line, source })?;
            let checker = PlacementChecker::new(&level);
            levels.insert(r.trial.as_str(), (level, checker));
        }
    }
    let outcomes = crate::par::map(rows, |r| {
        let (level, checker) = &levels[r.trial.as_str()];
        simulate_checked(checker, level, Some(&Action::new(r.tool.clone(), r.x, r.y)), cfg, None)
    });
    let mut report = ReplayReport { has_robust: rows.iter().any(|r| r.robust.is_some()), ..Default::default() };
    for (r, o) in rows.iter().zip(outcomes) {
        let ours = o.status.is_solved();
        report.overall.add(r.success_place, ours, r.robust);
        report.levels.entry(r.trial.clone()).or_default().add(r.success_place, ours, r.robust);
        if ours != r.success_place {
            report.disagreements.push(Disagreement { row: r.clone(), ours: o });
        }
    }
    Ok(report)
}
