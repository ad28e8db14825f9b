//! The named models: the full SSUP model and the paper's ablations, each a set of switches
//! the one agent loop in `mod.rs` reads.

use super::{AgentConfig, AgentError};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Sample (object-based prior), simulate (noisy internal model), update (REINFORCE).
    Ssup,
    /// Proposals uniform over the scene instead of the object-based prior.
    NoPrior,
    /// No internal simulation of proposals: the initial samples are scored, then each placement
    /// is the best action in memory while one clears the threshold, else a fresh proposal;
    /// learning comes from real outcomes (the other tools at a failed spot enter memory at
    /// the observed reward).
    NoSim,
    /// Nothing is learnt or remembered, so nothing imagined changes what the model does: each
    /// placement is a fresh draw from the prior (a uniform tool). The authors' no-update runs
    /// behave so: their chance of solving is the same at every attempt (Falling_A .29, .39,
    /// .33, .35 at attempts 1-4; Bridge .21, .18, .18, .22), where a model that acted on what it
    /// imagined would solve most often at its first attempt (see the README's table).
    NoUpdate,
    /// Uniformly random valid placements, nothing learnt.
    Guessing,
}

/// Where proposals come from when they are not drawn from the policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampler {
    /// The object-based prior.
    Prior,
    /// Uniform valid placements over the scene.
    Uniform,
}

impl Model {
    pub const ALL: [Model; 5] = [Model::Ssup, Model::NoPrior, Model::NoSim, Model::NoUpdate, Model::Guessing];

    pub fn as_str(self) -> &'static str {
        match self {
            Model::Ssup => "ssup",
            Model::NoPrior => "no-prior",
            Model::NoSim => "no-sim",
            Model::NoUpdate => "no-update",
            Model::Guessing => "guessing",
        }
    }

    /// The proposal distribution used for initial samples and epsilon-exploration.
    pub fn sampler(self) -> Sampler {
        match self {
            Model::NoPrior | Model::Guessing => Sampler::Uniform,
            Model::Ssup | Model::NoSim | Model::NoUpdate => Sampler::Prior,
        }
    }

    /// Does the model always score proposals with noisy internal simulations before acting
    /// (and learn from them)? `no-update` may imagine too: see [`Self::imagines`].
    pub fn simulates(self) -> bool {
        matches!(self, Model::Ssup | Model::NoPrior)
    }

    /// Does the model imagine proposals before acting under `cfg`: the models that
    /// [`Self::simulates`], and `no-update` with `no_update_imagines`?
    pub fn imagines(self, cfg: &AgentConfig) -> bool {
        self.simulates() || (self == Model::NoUpdate && cfg.no_update_imagines)
    }

    /// Does a run start by scoring initial prior samples in imagination (the memory's first
    /// entries)? The no-update model has no policy to initialise; the no-simulation model,
    /// like the authors' (its first placement is the best-scored initial sample as often as
    /// the full model's), imagines only these.
    pub fn scores_initial_samples(self) -> bool {
        matches!(self, Model::Ssup | Model::NoPrior | Model::NoSim)
    }

    /// Does the model remember scored and tried actions across placements (and after a failed
    /// attempt, put the other tools at the same spot in memory)? Without it (no-update), each
    /// placement comes from a fresh batch of proposals and nothing is ever tried twice.
    pub fn remembers(self) -> bool {
        !matches!(self, Model::NoUpdate | Model::Guessing)
    }

    /// Does the model learn a policy (REINFORCE updates)?
    pub fn updates(self) -> bool {
        matches!(self, Model::Ssup | Model::NoPrior | Model::NoSim)
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Model {
    type Err = AgentError;
    fn from_str(s: &str) -> Result<Model, AgentError> {
        Model::ALL.iter().copied().find(|m| m.as_str() == s).ok_or_else(|| AgentError::UnknownModel(s.to_string()))
    }
}
