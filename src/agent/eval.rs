//! Many model runs per level, in the authors' CSV schema
//! (`Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY`), on all cores natively.
//!
//! Each run's seed is a hash of (seed, level, run index), so the output does not depend on
//! the number of threads or on sharding: `--shard i/n` takes the runs whose global index
//! (level position x runs + run index) is i mod n, and merging the shards gives the file a
//! single run writes. Levels are always written in catalog order.

use super::{Agent, AgentConfig, AgentError, Attempt, Model};
use crate::catalog;
use crate::data::{read_model_rows, write_model_rows, ModelRow};
use crate::level::Level;
use crate::world::PhysicsConfig;
use sha2::{Digest, Sha256};
use std::str::FromStr;

/// Runs `index` mod `count` of an evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl FromStr for Shard {
    type Err = AgentError;
    fn from_str(s: &str) -> Result<Shard, AgentError> {
        let bad = || AgentError::Shard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// The seed of run `idx` on `level`.
pub fn run_seed(seed: u64, level: &str, idx: usize) -> u64 {
    let mut h = Sha256::new();
    h.update(seed.to_le_bytes());
    h.update(level.as_bytes());
    h.update([0]);
    h.update((idx as u64).to_le_bytes());
    let d = h.finalize();
    u64::from_le_bytes(d[..8].try_into().expect("a sha256 digest has 32 bytes"))
}

/// Position of a level in the catalog (unknown ids after all known ones).
fn catalog_pos(id: &str) -> usize {
    catalog::ENTRIES.iter().position(|e| e.id == id).unwrap_or(usize::MAX)
}

/// A level list in catalog order without repeats.
pub fn catalog_order(ids: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = ids.iter().map(|s| s.to_string()).collect();
    v.sort_by_key(|id| catalog_pos(id));
    v.dedup();
    v
}

/// One finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    pub level: String,
    pub idx: usize,
    pub attempts: Vec<Attempt>,
    pub solved: bool,
    pub sims: u64,
}

impl RunResult {
    /// The run's rows: k rows with TotalAttempts k if solved at placement k, else
    /// `max_attempts` rows with TotalAttempts `max_attempts`.
    pub fn rows(&self, max_attempts: usize) -> Vec<ModelRow> {
        let total = if self.solved { self.attempts.len() } else { max_attempts };
        self.attempts
            .iter()
            .enumerate()
            .map(|(i, a)| ModelRow {
                line: 0,
                trial: self.level.clone(),
                idx: self.idx as i64,
                attempt: i as i64,
                total_attempts: total as i64,
                tool: a.tool.clone(),
                x: a.x,
                y: a.y,
                origin: None,
            })
            .collect()
    }
}

/// One model run from start to end.
pub fn run_one(
    level: &Level,
    model: Model,
    cfg: &AgentConfig,
    physics: &PhysicsConfig,
    seed: u64,
    idx: usize,
) -> Result<RunResult, AgentError> {
    let mut agent =
        Agent::with_physics(level.clone(), model, cfg.clone(), run_seed(seed, &level.id, idx), physics.clone())?;
    agent.run();
    Ok(RunResult {
        level: level.id.clone(),
        idx,
        solved: agent.solved(),
        attempts: agent.attempts().to_vec(),
        sims: agent.sims(),
    })
}

/// What to evaluate.
#[derive(Clone, Debug)]
pub struct EvalSpec {
    /// The levels, in the order their runs are written (the CLI: catalog order, then files
    /// in the order given).
    pub levels: Vec<Level>,
    pub model: Model,
    pub cfg: AgentConfig,
    pub physics: PhysicsConfig,
    pub runs: usize,
    pub seed: u64,
    pub shard: Option<Shard>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct EvalResult {
    pub runs: Vec<RunResult>,
    /// Internal simulations over all runs.
    pub sims: u64,
    /// Placements in the world over all runs.
    pub placements: u64,
}

impl EvalResult {
    pub fn rows(&self, max_attempts: usize) -> Vec<ModelRow> {
        self.runs.iter().flat_map(|r| r.rows(max_attempts)).collect()
    }

    pub fn csv(&self, max_attempts: usize) -> String {
        write_model_rows(&self.rows(max_attempts))
    }

    /// [`Self::csv`] with one more column, `Origin`: where each placement came from
    /// (`initial`, `policy`, `prior`, `uniform`, `counterfactual`). Readers of the authors'
    /// schema ignore it.
    pub fn csv_with_origins(&self, max_attempts: usize) -> String {
        let plain = self.csv(max_attempts);
        let mut lines = plain.lines();
        let mut s = format!("{},Origin\n", lines.next().unwrap_or_default());
        let origins = self.runs.iter().flat_map(|r| &r.attempts).map(|a| serde_json::to_value(a.origin));
        for (line, origin) in lines.zip(origins) {
            let origin = origin.ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default();
            s.push_str(&format!("{line},{origin}\n"));
        }
        s
    }
}

/// The (level position, run index) pairs of an evaluation (this shard's only).
pub fn jobs(levels: usize, runs: usize, shard: Option<Shard>) -> Vec<(usize, usize)> {
    (0..levels * runs).filter(|g| shard.is_none_or(|s| g % s.count == s.index)).map(|g| (g / runs, g % runs)).collect()
}

/// Runs the evaluation (in parallel natively; results in order); `done` is called after
/// each run, from any thread (progress bars).
pub fn eval(spec: &EvalSpec, done: &(dyn Fn() + Sync)) -> Result<EvalResult, AgentError> {
    spec.cfg.validate()?;
    let levels = &spec.levels;
    let jobs = jobs(levels.len(), spec.runs, spec.shard);
    let results = crate::par::map(&jobs, |&(l, idx)| {
        let r = run_one(&levels[l], spec.model, &spec.cfg, &spec.physics, spec.seed, idx);
        done();
        r
    });
    let runs: Vec<RunResult> = results.into_iter().collect::<Result<_, _>>()?;
    let sims = runs.iter().map(|r| r.sims).sum();
    let placements = runs.iter().map(|r| r.attempts.len() as u64).sum();
    Ok(EvalResult { runs, sims, placements })
}

/// Joins shard files (name, text) into the file one unsharded evaluation writes: rows
/// sorted by catalog level order, then run index, then attempt.
pub fn merge(files: &[(String, String)]) -> Result<String, AgentError> {
    let mut rows: Vec<ModelRow> = Vec::new();
    for (name, text) in files {
        let (r, _) = read_model_rows(name, text, false)?;
        rows.extend(r);
    }
    rows.sort_by(|a, b| {
        (catalog_pos(&a.trial), &a.trial, a.idx, a.attempt).cmp(&(catalog_pos(&b.trial), &b.trial, b.idx, b.attempt))
    });
    for w in rows.windows(2) {
        if (w[0].trial.as_str(), w[0].idx, w[0].attempt) == (w[1].trial.as_str(), w[1].idx, w[1].attempt) {
            return Err(AgentError::Merge(format!(
                "run {} of {} appears in more than one input (lines {} and {})",
                w[0].idx, w[0].trial, w[0].line, w[1].line
            )));
        }
    }
    Ok(write_model_rows(&rows))
}
