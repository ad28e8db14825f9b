//! The SSUP model (Sample, Simulate, Update; Allen, Smith & Tenenbaum 2020, Algorithm 1) and
//! its ablations, as an incremental state machine: [`Agent::step`] does one unit of work (one
//! scored sample, one proposal, one counterfactual or one real attempt) and returns an
//! [`AgentEvent`], so a browser can show the model thinking and the CLI can print the same
//! JSON lines.
//!
//! 1. Sample: `n_init_per_tool` prior samples per tool, each scored by `n_sims` noisy
//!    simulations, initialise the policy by REINFORCE.
//! 2. Loop: propose from the policy (from the prior with probability `epsilon`), score it;
//!    above `threshold` act on it, else update with the imagined reward; after
//!    `max_proposals` proposals without acting, act on the best imagined action not tried yet.
//!    A real attempt uses the game's noiseless physics; a failure updates the policy with the
//!    observed reward and the two other tools are imagined at the same position and learnt
//!    from too.
//! 3. Stop on success or after `max_attempts` placements.
//!
//! Determinism: every decision comes from one ChaCha8 stream seeded by the caller (noisy
//! simulations get seeds drawn from it); math is libm's; nothing reads a clock. The same
//! seed gives the same events natively and in wasm.

pub mod eval;
pub mod models;
pub mod policy;
pub mod prior;
pub mod reward;

pub use models::Model;

use crate::catalog::CatalogError;
use crate::data::DataError;
use crate::level::Level;
use crate::noise::{NoiseRng, SceneNoise, SceneNoiseParams};
use crate::placement::PlacementChecker;
use crate::simulate::Action;
use crate::world::PhysicsConfig;
use models::Sampler;
use policy::{Policy, StepRule};
pub use policy::{PolicyOptimizer, PolicyParam, PolicyState, ToolGaussian};
use prior::{Prior, PriorY, Proposer};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Scenes drawn again for one imagined run with `scene_redraw_overlap`.
const SCENE_REDRAWS: usize = 20;

/// Everything that can go wrong in the agent, its evaluation and its files.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AgentError {
    #[error("unknown model '{0}' (models: ssup, no-prior, no-sim, no-update, guessing)")]
    UnknownModel(String),
    #[error("level {level}: no movable object for the object-based prior")]
    NoMovableObject { level: String },
    #[error("level {level} has no tools")]
    NoTools { level: String },
    #[error("level {level}: no valid placement of tool {tool} found in {tries} samples")]
    NoValidPlacement { level: String, tool: String, tries: usize },
    #[error("agent config: {0}")]
    Config(String),
    #[error("bad shard '{0}' (expected i/n with 0 <= i < n)")]
    Shard(String),
    #[error("{0}")]
    Merge(String),
    #[error(transparent)]
    Catalog(#[from] CatalogError),
    #[error(transparent)]
    Data(#[from] DataError),
    #[error(transparent)]
    Physics(#[from] crate::world::PhysicsConfigError),
}

/// Every parameter of the model, with the defaults of `shared/notes/ssup.md` (parameters
/// marked there as re-implementation consensus, and the learning rate, were chosen on the
/// original levels: see the README). Missing JSON fields take the default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentConfig {
    /// Noisy simulations per scored action.
    pub n_sims: usize,
    /// T: proposals without acting before acting on the best imagined action.
    pub max_proposals: usize,
    /// Act on a proposal whose mean imagined reward exceeds this.
    pub threshold: f64,
    /// Probability of proposing from the prior instead of the policy.
    pub epsilon: f64,
    /// With a value, a model that imagines takes every proposal from its sampler (the prior;
    /// uniform for no-prior) until some imagined or real reward has exceeded it, so a policy
    /// that has learnt nothing is not searched; none: the policy from the first proposal.
    pub prior_until_reward: Option<f64>,
    /// REINFORCE step size for imagined rewards (with `policy_param: "scaled"`, parameters
    /// in units of `policy_sd`; with `"raw"`, px).
    pub learning_rate: f64,
    /// REINFORCE step size for the outcome of a real attempt and for the counterfactual
    /// rewards imagined after it; none: `learning_rate`.
    pub learning_rate_real: Option<f64>,
    /// How the policy's Gaussians are parameterised (see [`PolicyParam`]).
    pub policy_param: PolicyParam,
    /// With `policy_param: "raw"`: plain gradient steps (`sgd`) or Adam's (`adam`, each
    /// parameter moving about the learning rate per update; see [`PolicyOptimizer`]).
    pub policy_optimizer: PolicyOptimizer,
    /// The tool weights' (logits') learning rate as a multiple of the Gaussians' (1: the same).
    pub logit_lr_scale: f64,
    /// With a value, a policy proposal draws at most this many points; when none of them is a
    /// valid placement the proposal is spent (it counts towards T, with nothing imagined,
    /// remembered or learnt; when it is the T-th, the model acts on the best action in
    /// memory). None: up to `max_resample` draws, then one from the prior.
    pub policy_tries: Option<usize>,
    /// On a proposal whose imagined reward exceeds `threshold`: act on that proposal
    /// (`proposal`) or on the best-valued action in memory (`best`).
    pub act_on: ActOn,
    /// Whether a placement's search starts by looking in memory: act at once on the best
    /// action there if its value clears the threshold (see [`MemoryFirst`]).
    pub memory_first: MemoryFirst,
    /// After `max_proposals` proposals without one clearing the threshold (see [`Fallback`]).
    pub fallback: Fallback,
    /// What the memory of scored actions does with an action once tried in the world.
    pub memory: MemoryRule,
    /// With `memory: "average"`: the weight of one real outcome against one imagined simulation.
    pub real_weight: f64,
    /// The best action in memory is never the action just tried.
    pub exclude_last: bool,
    /// Among equally valued actions in memory, take the one remembered last (the newest
    /// proposal) instead of the first.
    pub ties_to_latest: bool,
    /// With a value, a failed real attempt enters the memory (`replace`, `average`) with this
    /// value instead of its reward (e.g. 0: a failure counts as no success at all).
    pub failure_value: Option<f64>,
    /// A failed real attempt teaches the policy its reward minus this (0: the reward itself),
    /// so that with a positive shift a near miss pushes the Gaussians away and widens them
    /// instead of drawing them onto the spot that just failed.
    pub failure_learning_shift: f64,
    /// With a value, a failed real attempt whose reward is at or below it teaches the policy
    /// nothing (none: every failure teaches). Default 0: in the authors' runs a policy can stay
    /// bit for bit unchanged over several failures that moved nothing (README, "Draws shared by
    /// ten runs").
    pub failure_learning_skip_at_or_below: Option<f64>,
    /// A counterfactual imagining (another tool at the spot of a failed attempt) of an
    /// action already in memory replaces its value, a real failure included, instead of
    /// pooling with it: a tool tried at a spot comes back once another tool fails there
    /// (the authors' runs: 2,340 of their 3,619 exact repeats come two placements after the
    /// original, with the other tool at the same spot in between).
    pub reimagine_replaces: bool,
    /// A counterfactual's value pools its simulations with the real reward of the failed
    /// attempt at its spot, weighted as this many simulations (0: simulations only): another
    /// tool where the world just failed is believed less than imagination alone says.
    pub counterfactual_real_weight: f64,
    /// `no-update`: each placement is chosen as the full model chooses a proposal (fresh
    /// prior draws scored in imagination, the first whose mean reward exceeds `threshold`,
    /// else after `no_update_max_proposals` the best of them), with nothing learnt or kept
    /// from one placement to the next; off: each placement is a fresh prior draw, nothing
    /// imagined.
    /// On by default: the authors' no-update runs avoid, on Towers_A, Bridge and Table_A,
    /// the placements their imagination rules out (README, "The no-update ablation").
    pub no_update_imagines: bool,
    /// `no-update` only: the floor (px) of the normaliser of its imagined rewards, in place
    /// of `reward_min_base` (none: `reward_min_base`). With 100 px and threshold 0.7 a draw
    /// clears the threshold when the goal object comes within 30 px of the goal, or within
    /// 30% of the no-action distance where that is over 100 px: where the scene alone brings
    /// the goal object near the goal (Falling_A/B, Table_B) nearly every draw clears it, as
    /// in the authors' no-update runs, which solve there no more often than raw prior draws.
    pub no_update_reward_min_base: Option<f64>,
    /// `no-update` only: T, the proposals of one placement before it acts on the best of them,
    /// in place of `max_proposals` (none: `max_proposals`). With 3 instead of 5 its imagination
    /// filters as much as the authors' no-update runs show on the levels whose goal object
    /// starts far from the goal (Unsupport, Chaining, Launch_B, Towers_B: README, "The
    /// no-update ablation").
    pub no_update_max_proposals: Option<usize>,
    /// Largest change of a log-sd in one update.
    pub max_step: f64,
    /// Precondition the Gaussian part of the REINFORCE step by the inverse Fisher
    /// information (natural gradient), so the step size does not depend on the current sd.
    pub natural_gradient: bool,
    /// Prior samples per tool that initialise the policy.
    pub n_init_per_tool: usize,
    /// Noisy simulations per initial prior sample; none: `n_sims`. Fewer make the choice
    /// among the initial samples less sharp (the first placement is often the best of them).
    pub n_sims_init: Option<usize>,
    /// Prior: x uniform over the object's x-extent widened by this on its left (px), and on
    /// its right too unless `prior_x_margin_right` is set.
    pub prior_x_margin: f64,
    /// Prior: the widening on the object's right (px); none: `prior_x_margin`.
    pub prior_x_margin_right: Option<f64>,
    /// Prior (`prior_y: "below"`): a point drawn above the scene is resampled instead of being
    /// moved under the ceiling.
    pub prior_reject_above: bool,
    /// Prior (`prior_y: "below"`): a tool reaching above the scene is resampled instead of being
    /// moved back under the ceiling.
    pub prior_reject_top: bool,
    /// Prior (`prior_y: "below"`): which drawn points go just under their object: `overlap`
    /// (the tool would overlap it), `centre` (the tool's bounding box holds its centre),
    /// `below_centre` or `below_bottom` (an overlapping point below its centre or bottom edge).
    pub prior_under: prior::PriorUnder,
    /// With `prior_under: "centre"`: how far the tool's middle may be from the object's centre,
    /// in half-widths of the tool's bounding box (1: the box holds the centre).
    pub prior_under_reach: f64,
    /// Prior: how the object a sample is drawn near is chosen (`uniform`, `width`, `area`).
    pub prior_object_weight: prior::ObjectWeight,
    /// Prior: points drawn near one chosen object before another is chosen (1: a new object
    /// per draw; see `Prior::object_tries`).
    pub prior_object_tries: usize,
    /// Prior: with a value > 0, an x drawn in a margin is replaced by the object's edge
    /// minus (plus) |N(0, this)| px: Gaussian tails instead of flat margins.
    pub prior_x_tail_sd: f64,
    /// Prior: how y is drawn (`gaussian` around the object's centre, `above_below`, `edge`,
    /// or `mixed`: `gaussian` or `above_below` with equal probability per draw).
    pub prior_y: PriorY,
    /// Prior: sd of y around the object's centre (px) for `gaussian`, of the distance from
    /// the object's edge for `edge`.
    pub prior_y_sd: f64,
    /// Prior: a colliding point drawn above (below) an object slides up (down) in steps of
    /// this many px until valid, before it is resampled; 0 resamples at once.
    pub prior_slide_step: f64,
    /// Prior: a drawn point is moved so the tool lies wholly above (below) its object and
    /// inside the scene, this many px clear; 0 leaves points as drawn (see `Prior::clearance`).
    pub prior_clearance: f64,
    /// Samples drawn at most to find one valid placement.
    pub max_resample: usize,
    /// Policy start: every tool's mean (px) and sd (px), uniform tool weights.
    pub policy_mean: [f64; 2],
    /// Where each tool's Gaussian goes once the initial samples are scored (see [`PolicyInit`]).
    pub policy_init: PolicyInit,
    pub policy_sd: f64,
    /// Bounds kept on the policy's sds (px).
    pub policy_sd_min: f64,
    pub policy_sd_max: f64,
    /// Collision noise of the internal model: contact-normal rotation sd (rad) and
    /// restitution sd.
    pub sd_direction: f64,
    pub sd_elasticity: f64,
    /// Collision noise on every step of a contact (the authors' engine perturbs each
    /// pre-solve) instead of only on its first step.
    pub noise_every_step: bool,
    /// Scene noise of the internal model, drawn once per imagined run (the authors' noisy
    /// world has 5, 5 and 0.1): the sd (px) of the shift of each group of touching objects
    /// (walls apart), of the jitter of each movable object where it rests, and of the factor
    /// on gravity. An imagined placement that overlaps the shifted scene counts as a
    /// simulation with reward 0 (the authors' noisy placement returns no outcome for it),
    /// unless `scene_redraw_overlap`.
    pub sd_position_static: f64,
    pub sd_position_moving: f64,
    pub sd_gravity: f64,
    /// sd (px, per axis) of where an imagined placement lands, drawn once per imagined run:
    /// the whole scene shifted rigidly against the tool (walls included), so only the
    /// precision of the placement is blurred. A landing spot that overlaps the scene scores 0
    /// unless `scene_redraw_overlap`.
    pub sd_position_tool: f64,
    /// A shifted scene that the imagined placement overlaps is drawn again (up to 20 times,
    /// then the scene as the level has it) instead of scoring 0.
    pub scene_redraw_overlap: bool,
    /// Placements before giving up.
    pub max_attempts: usize,
    /// Reward clamping: the normaliser d_min(no action) is at least `reward_min_base` px, and
    /// rewards below `reward_floor` are raised to it.
    pub reward_min_base: f64,
    pub reward_floor: f64,
    /// What the reward divides d_min by (see [`reward::Norm`]): `no_action`, `start` or
    /// `start_each`.
    pub reward_norm: reward::Norm,
    /// Record, for every scored event (`prior_sample`, `proposal`, `simulated`), the imagined
    /// paths of the goal objects (the browser's "watch the model" mode). Off by default, so
    /// the CLI's events are unchanged.
    pub record_paths: bool,
    /// The model's mental simulator: overrides of the game's physics for its internal
    /// (imagined) simulations, and for the no-action run that normalises the reward. Real
    /// attempts always use the game's exact physics.
    pub imagination: Imagination,
}

/// Overrides of the game's [`PhysicsConfig`] for the model's imagined simulations (each
/// `None` keeps the game's value). The internal model is an approximate simulator (noisy
/// already), so it need not pay for the game's exactness: see the README for what each
/// setting saves and what it does to the fit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Imagination {
    /// Contact-solver iterations per step (the game: 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pgs_iterations: Option<usize>,
    /// End an imagined run once every body is slower than this (px/s) for `rest_ticks`
    /// ticks (the game: 0.05 px/s for 30 ticks, chosen to change no recorded outcome).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rest_speed: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rest_ticks: Option<u32>,
    /// Level-time horizon of an imagined run (s; the game: 20).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon_s: Option<f64>,
    /// Physics steps per tick of an imagined run (the game: 11 of 0.01 s). Fewer, longer
    /// steps cover the same physical time per tick: dt = game dt x game steps / this.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps_per_tick: Option<u32>,
    /// Let resting bodies sleep in imagined runs (the game: never).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sleeping: Option<bool>,
    /// Contact recycling in imagined runs (see `PhysicsConfig::contact_recycling`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_recycling: Option<bool>,
}

impl Imagination {
    /// The default mental simulator: the game's steps, with an end once every body is slower
    /// than 10 px/s for 0.3 s (the game waits for 0.05 px/s over 3 s). On 3,000 of the authors' no-update
    /// placements it agrees with the game as well as the game's own settings do, where 5 steps
    /// per tick missed more solutions (see the README). `{}` is the game's.
    pub fn model() -> Imagination {
        Imagination { rest_speed: Some(10.0), rest_ticks: Some(3), ..Imagination::default() }
    }

    /// The physics of imagined runs, given the game's.
    pub fn apply(&self, game: &PhysicsConfig) -> PhysicsConfig {
        let mut p = game.clone();
        if let Some(v) = self.pgs_iterations {
            p.pgs_iterations = v;
        }
        if let Some(v) = self.rest_speed {
            p.rest_speed = v;
        }
        if let Some(v) = self.rest_ticks {
            p.rest_ticks = v;
        }
        if let Some(v) = self.horizon_s {
            p.horizon_s = v;
        }
        if let Some(v) = self.sleeping {
            p.sleeping = v;
        }
        if let Some(v) = self.contact_recycling {
            p.contact_recycling = v;
        }
        if let Some(n) = self.steps_per_tick {
            p.dt = game.dt * f64::from(game.steps_per_tick) / f64::from(n);
            p.steps_per_tick = n;
        }
        p
    }

    fn validate(&self) -> Result<(), AgentError> {
        let ok = self.pgs_iterations.is_none_or(|v| v >= 1)
            && self.rest_speed.is_none_or(|v| v.is_finite() && v >= 0.0)
            && self.horizon_s.is_none_or(|v| v.is_finite() && v > 0.0)
            && self.steps_per_tick.is_none_or(|v| v >= 1);
        if ok {
            Ok(())
        } else {
            Err(AgentError::Config(
                "imagination: pgs_iterations >= 1, steps_per_tick >= 1, rest_speed >= 0 and horizon_s > 0 (finite)"
                    .to_string(),
            ))
        }
    }
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            n_sims: 4,
            max_proposals: 5,
            threshold: 0.7,
            epsilon: 0.2,
            learning_rate: 0.1,
            learning_rate_real: Some(1000.0),
            policy_param: PolicyParam::Raw,
            policy_optimizer: PolicyOptimizer::Sgd,
            logit_lr_scale: 1.0,
            policy_tries: None,
            act_on: ActOn::Best,
            memory_first: MemoryFirst::Never,
            fallback: Fallback::Best,
            memory: MemoryRule::Average,
            real_weight: 8.0,
            exclude_last: true,
            ties_to_latest: true,
            failure_value: Some(0.0),
            failure_learning_shift: 3.0,
            failure_learning_skip_at_or_below: Some(0.0),
            reimagine_replaces: false,
            counterfactual_real_weight: 0.0,
            no_update_imagines: true,
            no_update_reward_min_base: Some(100.0),
            no_update_max_proposals: Some(3),
            max_step: 0.5,
            natural_gradient: false,
            n_init_per_tool: 3,
            n_sims_init: None,
            prior_x_margin: 20.0,
            prior_x_margin_right: Some(0.0),
            prior_x_tail_sd: 0.0,
            prior_object_tries: 1,
            prior_object_weight: prior::ObjectWeight::Uniform,
            prior_reject_above: true,
            prior_reject_top: false,
            prior_under: prior::PriorUnder::BelowCentre,
            prior_under_reach: 1.0,
            prior_until_reward: None,
            prior_y: PriorY::Below,
            prior_y_sd: 200.0,
            prior_slide_step: 0.0,
            prior_clearance: 3.0,
            max_resample: 1000,
            policy_mean: [300.0, 300.0],
            policy_init: PolicyInit::Fixed,
            policy_sd: 50.0,
            policy_sd_min: 5.0,
            policy_sd_max: 300.0,
            sd_direction: 0.1,
            sd_elasticity: 0.1,
            noise_every_step: true,
            sd_position_static: 0.0,
            sd_position_moving: 0.0,
            sd_gravity: 0.0,
            sd_position_tool: 0.0,
            scene_redraw_overlap: false,
            max_attempts: 11,
            reward_min_base: 1.0,
            reward_floor: -1.0,
            reward_norm: reward::Norm::NoAction,
            record_paths: false,
            imagination: Imagination::model(),
        }
    }
}

impl AgentConfig {
    /// Parses a JSON config; missing fields take their defaults, unknown fields are errors.
    pub fn from_json(text: &str) -> Result<AgentConfig, AgentError> {
        // The error names the field (`imagination.rest_ticks: invalid type: ...`).
        let de = &mut serde_json::Deserializer::from_str(text);
        let c: AgentConfig = serde_path_to_error::deserialize(de).map_err(|e| AgentError::Config(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// The prior's widening on an object's right: `prior_x_margin_right`, else `prior_x_margin`.
    pub fn x_margin_right(&self) -> f64 {
        self.prior_x_margin_right.unwrap_or(self.prior_x_margin)
    }

    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |m: &str| Err(AgentError::Config(m.to_string()));
        if self.n_sims == 0 {
            return bad("n_sims must be at least 1");
        }
        if self.n_sims_init == Some(0) {
            return bad("n_sims_init must be at least 1");
        }
        if self.policy_optimizer == PolicyOptimizer::Adam && self.policy_param != PolicyParam::Raw {
            return bad("policy_optimizer \"adam\" needs policy_param \"raw\"");
        }
        if self.policy_tries == Some(0) {
            return bad("policy_tries must be at least 1");
        }
        if self.max_attempts == 0 || self.max_proposals == 0 || self.max_resample == 0 {
            return bad("max_attempts, max_proposals and max_resample must be at least 1");
        }
        if self.no_update_max_proposals == Some(0) {
            return bad("no_update_max_proposals must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.epsilon) {
            return bad("epsilon must be within [0, 1]");
        }
        if !(self.policy_sd > 0.0 && self.policy_sd_min > 0.0 && self.policy_sd_min <= self.policy_sd_max) {
            return bad("policy sds must be positive with policy_sd_min <= policy_sd_max");
        }
        if self.failure_learning_skip_at_or_below.is_some_and(|v| !v.is_finite()) {
            return bad("failure_learning_skip_at_or_below must be finite");
        }
        if !self.failure_learning_shift.is_finite() {
            return bad("failure_learning_shift must be finite");
        }
        if self.failure_value.is_some_and(|v| !v.is_finite()) {
            return bad("failure_value must be finite");
        }
        if self.prior_until_reward.is_some_and(|v| !v.is_finite()) {
            return bad("prior_until_reward must be finite");
        }
        if !(self.counterfactual_real_weight.is_finite() && self.counterfactual_real_weight >= 0.0) {
            return bad("counterfactual_real_weight must be finite and >= 0");
        }
        if !(self.real_weight.is_finite() && self.real_weight > 0.0) {
            return bad("real_weight must be finite and positive");
        }
        if self.learning_rate_real.is_some_and(|v| !(v.is_finite() && v >= 0.0)) {
            return bad("learning_rate_real must be finite and >= 0");
        }
        // Each number finite and on its side of zero; the message names the field.
        let checks: [(&str, f64, f64); 22] = [
            ("prior_under_reach", self.prior_under_reach, 0.0),
            ("logit_lr_scale", self.logit_lr_scale, 0.0),
            ("threshold", self.threshold, f64::NEG_INFINITY),
            ("learning_rate", self.learning_rate, 0.0),
            ("max_step", self.max_step, f64::NEG_INFINITY),
            ("prior_x_margin", self.prior_x_margin, f64::NEG_INFINITY),
            ("prior_x_margin_right", self.x_margin_right(), f64::NEG_INFINITY),
            ("prior_x_tail_sd", self.prior_x_tail_sd, 0.0),
            ("prior_y_sd", self.prior_y_sd, f64::MIN_POSITIVE),
            ("prior_slide_step", self.prior_slide_step, 0.0),
            ("prior_clearance", self.prior_clearance, 0.0),
            ("policy_mean[0]", self.policy_mean[0], f64::NEG_INFINITY),
            ("policy_mean[1]", self.policy_mean[1], f64::NEG_INFINITY),
            ("sd_direction", self.sd_direction, f64::NEG_INFINITY),
            ("sd_elasticity", self.sd_elasticity, f64::NEG_INFINITY),
            ("sd_position_static", self.sd_position_static, 0.0),
            ("sd_position_moving", self.sd_position_moving, 0.0),
            ("sd_gravity", self.sd_gravity, 0.0),
            ("sd_position_tool", self.sd_position_tool, 0.0),
            ("reward_floor", self.reward_floor, f64::NEG_INFINITY),
            ("reward_min_base", self.reward_min_base, f64::MIN_POSITIVE),
            ("no_update_reward_min_base", self.no_update_reward_min_base.unwrap_or(1.0), f64::MIN_POSITIVE),
        ];
        for (name, v, min) in checks {
            if !v.is_finite() {
                return Err(AgentError::Config(format!("{name} must be finite, got {v}")));
            }
            if v < min {
                let side = if min > 0.0 { "positive" } else { ">= 0" };
                return Err(AgentError::Config(format!("{name} must be {side}, got {v}")));
            }
        }
        self.imagination.validate()
    }
}

/// Where the policy's Gaussians start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyInit {
    /// At `policy_mean`, moved only by the REINFORCE steps on the initial samples.
    #[default]
    Fixed,
    /// Once the initial samples are scored, each tool's mean moves to its best-scored sample
    /// (the first of equals), sd `policy_sd`: the policy searches where the prior found most.
    BestSample,
    /// Each tool's mean moves to the mean of its initial samples, sd `policy_sd`.
    SampleMean,
}

/// What a proposal that clears the threshold leads to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActOn {
    /// Act on that proposal.
    Proposal,
    /// Act on the best-valued action in memory (the proposal itself, or a better one scored
    /// earlier).
    Best,
}

/// When a model that imagines looks in its memory before proposing (see
/// [`AgentConfig::memory_first`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MemoryFirst {
    /// Never: every placement's search proposes, and the memory is consulted only once a
    /// proposal clears the threshold or `max_proposals` pass.
    #[default]
    Never,
    /// Before the first placement: an initial sample that clears the threshold is acted on
    /// without further proposals, so the first placement comes from the scored prior samples
    /// whenever one of them looks good enough.
    FirstPlacement,
    /// Before every placement: the model acts on a remembered action clearing the threshold
    /// (an initial sample, a proposal or a counterfactual) before imagining anything new.
    EveryPlacement,
}

/// What a model that imagines acts on once `max_proposals` proposals passed without one
/// clearing the threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fallback {
    /// The best-valued action in memory (the paper's rule).
    Best,
    /// The last proposal, whatever it imagined: where imagined successes are rare, the
    /// placement is as good as a draw of the sampler.
    Last,
}

/// What the memory of scored actions keeps of an action tried in the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MemoryRule {
    /// It leaves the memory: the world is deterministic, so it is never tried again.
    Forget,
    /// It stays, valued at the reward observed in the world.
    Replace,
    /// It stays, valued at the weighted mean of its imagined simulations and real outcomes
    /// (each real outcome weighs `real_weight` simulations): a near miss keeps much of its
    /// value and can be the best again later, after the alternatives have been tried.
    Average,
}

/// Where a proposal came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    Policy,
    Prior,
    Uniform,
}

/// Where an action in memory came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// An initial prior sample.
    Initial,
    /// A proposal of the loop, from the policy, the prior or the uniform sampler.
    Policy,
    Prior,
    Uniform,
    /// Another tool at the spot of a failed attempt.
    Counterfactual,
}

impl From<Source> for Origin {
    fn from(s: Source) -> Origin {
        match s {
            Source::Policy => Origin::Policy,
            Source::Prior => Origin::Prior,
            Source::Uniform => Origin::Uniform,
        }
    }
}

/// Why an action was taken in the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// Its imagined reward exceeded the threshold.
    Threshold,
    /// `max_proposals` passed without acting: the `fallback` (the best imagined action so
    /// far, or with `fallback: "last"` the last proposal).
    Best,
    /// A model without simulation acts on its proposals.
    Direct,
}

/// The imagined paths of one scored event: for each of its `n_sims` noisy simulations in
/// turn, and within one simulation for each goal object in turn (the condition's objects in
/// its order; for AnyInGoal every counted body in creation order), the object's (x, y) world
/// position (px) at placement and after every 0.1 s tick until the imagined run ended (goal
/// reached, everything at rest, or the horizon). Empty unless `record_paths`.
pub type Paths = Vec<Vec<[f64; 2]>>;

/// A proposal before it is imagined; `valid: false`: the policy's draws all overlapped the
/// scene (`policy_tries`), and the proposal is spent.
struct Proposed {
    tool: usize,
    x: f64,
    y: f64,
    source: Source,
    valid: bool,
}

/// What one [`Agent::step`] did. `sims` is the number of internal simulations so far.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum AgentEvent {
    /// An initial prior sample, scored by simulation.
    PriorSample {
        tool: String,
        x: f64,
        y: f64,
        reward: f64,
        sims: u64,
        /// With `record_paths`: see [`Paths`].
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        paths: Paths,
    },
    /// A proposal of the loop, scored by simulation.
    Proposal {
        tool: String,
        x: f64,
        y: f64,
        reward: f64,
        source: Source,
        sims: u64,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        paths: Paths,
    },
    /// After a failed attempt: another tool imagined at the same position.
    Simulated {
        tool: String,
        x: f64,
        y: f64,
        reward: f64,
        sims: u64,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        paths: Paths,
    },
    /// A placement in the world (noiseless physics); `attempt` counts from 1.
    Action {
        attempt: usize,
        tool: String,
        x: f64,
        y: f64,
        solved: bool,
        reward: f64,
        reason: Reason,
        /// Where the action came from; `repeat`: it was tried before.
        origin: Origin,
        repeat: bool,
        sims: u64,
    },
    Solved {
        attempts: usize,
        sims: u64,
    },
    GaveUp {
        attempts: usize,
        sims: u64,
    },
}

impl AgentEvent {
    pub fn is_terminal(&self) -> bool {
        matches!(self, AgentEvent::Solved { .. } | AgentEvent::GaveUp { .. })
    }
}

/// A placement made in the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    pub tool: String,
    pub x: f64,
    pub y: f64,
    pub solved: bool,
    /// Where the action came from (see [`Origin`]).
    pub origin: Origin,
}

/// An action in the memory with its current value.
#[derive(Clone, Debug)]
struct Candidate {
    tool: usize,
    x: f64,
    y: f64,
    /// Mean imagined reward, updated by real outcomes (see [`MemoryRule`]).
    reward: f64,
    /// How many simulations (and weighted real outcomes) the value averages.
    weight: f64,
    origin: Origin,
}

impl Candidate {
    fn new(tool: usize, x: f64, y: f64, reward: f64, weight: f64, origin: Origin) -> Candidate {
        Candidate { tool, x, y, reward, weight, origin }
    }

    fn is(&self, tool: usize, x: f64, y: f64) -> bool {
        self.tool == tool && self.x == x && self.y == y
    }

    /// Folds `weight` more evidence of mean `reward` into the value.
    fn pool(&mut self, reward: f64, weight: f64) {
        let w = self.weight + weight;
        self.reward = (self.reward * self.weight + reward * weight) / w;
        self.weight = w;
    }
}

enum Work {
    Act(Candidate, Reason),
    Imagine { tool: usize, x: f64, y: f64 },
}

pub struct Agent {
    level: Level,
    model: Model,
    cfg: AgentConfig,
    /// The game's physics (real attempts).
    physics: PhysicsConfig,
    /// The model's mental simulator (`cfg.imagination` applied to `physics`).
    imagined: PhysicsConfig,
    rng: ChaCha8Rng,
    checker: PlacementChecker,
    /// The internal model's scene noise (`None`: off).
    scene: Option<SceneNoise>,
    proposer: Proposer,
    policy: Policy,
    /// d_min without a tool (`None` when the goal object is the tool itself).
    baseline: Option<f64>,
    /// Initial samples drawn so far (their tools go round-robin).
    init_done: usize,
    work: VecDeque<Work>,
    /// The memory: every scored action with its value (under `MemoryRule::Forget`, the ones
    /// not tried yet).
    candidates: Vec<Candidate>,
    /// Actions tried in the world (tool, x, y), in order: the last is never taken again
    /// with `exclude_last`, and under `MemoryRule::Forget` none is imagined again as a
    /// counterfactual.
    tried: Vec<(usize, f64, f64)>,
    since_action: usize,
    /// The reward of the last real attempt (counterfactuals at its spot pool with it).
    last_real: f64,
    /// The highest reward learnt from or acted on so far (-inf before any). Until it is
    /// positive the no-sim model, which has no imagined rewards to start from, proposes from
    /// the prior; with `prior_until_reward`, every model that imagines does until it exceeds
    /// that value.
    best_reward: f64,
    attempts: Vec<Attempt>,
    sims: u64,
    finished: Option<AgentEvent>,
}

impl Agent {
    /// A new run of `model` on `level` with the default physics.
    pub fn new(level: Level, model: Model, cfg: AgentConfig, seed: u64) -> Result<Agent, AgentError> {
        Agent::with_physics(level, model, cfg, seed, PhysicsConfig::default())
    }

    /// A new run with the caller's physics (the same settings the game uses).
    pub fn with_physics(
        level: Level,
        model: Model,
        cfg: AgentConfig,
        seed: u64,
        physics: PhysicsConfig,
    ) -> Result<Agent, AgentError> {
        cfg.validate()?;
        physics.validate()?;
        cfg.imagination.apply(&physics).validate()?;
        if level.tools.is_empty() {
            return Err(AgentError::NoTools { level: level.id.clone() });
        }
        let checker = PlacementChecker::new(&level);
        let proposer = match model.sampler() {
            Sampler::Prior => Proposer::Prior(
                Prior::new(&level, &physics, cfg.prior_x_margin, cfg.prior_y, cfg.prior_y_sd)?
                    .with_right_margin(cfg.x_margin_right())
                    .with_slide(cfg.prior_slide_step)
                    .with_clearance(cfg.prior_clearance)
                    .with_x_tail(cfg.prior_x_tail_sd)
                    .with_object_tries(cfg.prior_object_tries)
                    .with_reject_above(cfg.prior_reject_above)
                    .with_reject_top(cfg.prior_reject_top)
                    .with_under(cfg.prior_under, cfg.prior_under_reach)
                    .with_object_weight(cfg.prior_object_weight),
            ),
            Sampler::Uniform => Proposer::Uniform { width: level.dims.x, height: level.dims.y },
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Fail now, not mid-run, on a level where some tool cannot be placed at all (where the
        // sampler finds no place, `sample_tool` falls back to uniform draws).
        let uniform = Proposer::Uniform { width: level.dims.x, height: level.dims.y };
        for t in &level.tools {
            let tries = cfg.max_resample.saturating_mul(10);
            if proposer.sample_valid(&mut rng, &checker, &t.name, tries).is_none()
                && uniform.sample_valid(&mut rng, &checker, &t.name, tries).is_none()
            {
                return Err(AgentError::NoValidPlacement { level: level.id.clone(), tool: t.name.clone(), tries });
            }
        }
        let mut policy = Policy::with_param(
            cfg.policy_param,
            level.tools.len(),
            cfg.policy_mean,
            cfg.policy_sd,
            (cfg.policy_sd_min, cfg.policy_sd_max),
            (level.dims.x, level.dims.y),
        );
        policy.set_optimizer(cfg.policy_optimizer);
        let imagined = cfg.imagination.apply(&physics);
        let scene_params = SceneNoiseParams {
            sd_static: cfg.sd_position_static,
            sd_moving: cfg.sd_position_moving,
            sd_gravity: cfg.sd_gravity,
            sd_tool: cfg.sd_position_tool,
        };
        let scene = (!scene_params.is_zero()).then(|| SceneNoise::new(&level, scene_params));
        let mut agent = Agent {
            level,
            model,
            cfg,
            physics,
            imagined,
            rng,
            checker,
            scene,
            proposer,
            policy,
            baseline: None,
            init_done: 0,
            work: VecDeque::new(),
            candidates: Vec::new(),
            tried: Vec::new(),
            since_action: 0,
            last_real: 0.0,
            best_reward: f64::NEG_INFINITY,
            attempts: Vec::new(),
            sims: 0,
            finished: None,
        };
        // The normaliser is the model's own (noiseless) imagining of the run without a tool.
        let m = reward::measure(&agent.checker, &agent.level, None, &agent.imagined, None, false, false)
            .expect("a run without a placement needs no placement check");
        agent.sims += 1;
        agent.baseline = m.d_min.is_finite().then_some(m.d_min);
        Ok(agent)
    }

    pub fn model(&self) -> Model {
        self.model
    }

    pub fn level(&self) -> &Level {
        &self.level
    }

    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// The current policy as plain data: per tool, its mixture weight and its Gaussian's
    /// mean and sds (px), in the level's tool order.
    pub fn policy_state(&self) -> PolicyState {
        self.policy.state(&self.level.tool_names())
    }

    /// The memory's current value of tool `tool` at (x, y), if that action is in memory.
    pub fn memory_value(&self, tool: &str, x: f64, y: f64) -> Option<f64> {
        let k = self.level.tools.iter().position(|t| t.name == tool)?;
        self.candidates.iter().find(|c| c.is(k, x, y)).map(|c| c.reward)
    }

    /// d_min of the run without a tool, the reward's normaliser.
    pub fn baseline(&self) -> Option<f64> {
        self.baseline
    }

    /// Placements made so far, in order.
    pub fn attempts(&self) -> &[Attempt] {
        &self.attempts
    }

    /// Internal simulations run so far (including the no-action run).
    pub fn sims(&self) -> u64 {
        self.sims
    }

    pub fn is_done(&self) -> bool {
        self.finished.is_some()
    }

    pub fn solved(&self) -> bool {
        self.attempts.last().is_some_and(|a| a.solved)
    }

    /// Steps until the run ends; returns the terminal event.
    pub fn run(&mut self) -> AgentEvent {
        loop {
            let e = self.step();
            if e.is_terminal() {
                return e;
            }
        }
    }

    /// Does one unit of work. Once the run is over, returns its terminal event again.
    pub fn step(&mut self) -> AgentEvent {
        if let Some(e) = &self.finished {
            return e.clone();
        }
        if let Some(w) = self.work.pop_front() {
            return match w {
                Work::Act(c, reason) => self.act(c, reason),
                Work::Imagine { tool, x, y } => self.imagine(tool, x, y),
            };
        }
        if self.attempts.len() >= self.cfg.max_attempts {
            return self.finish();
        }
        let n_init =
            if self.model.scores_initial_samples() { self.cfg.n_init_per_tool * self.level.tools.len() } else { 0 };
        if self.init_done < n_init {
            let tool = self.init_done % self.level.tools.len();
            self.init_done += 1;
            return self.prior_sample(tool);
        }
        let imagines = self.model.imagines(&self.cfg);
        // The best remembered action while one clears the threshold: always for a model that
        // imagines no proposals, at the start of a search with `memory_first` for one that does.
        if (!imagines || self.looks_in_memory_first())
            && self.model.remembers()
            && self.best_value().is_some_and(|v| v > self.cfg.threshold)
        {
            let c = self.take_best();
            return self.act(c, if imagines { Reason::Threshold } else { Reason::Best });
        }
        if !imagines {
            // No imagination of proposals and nothing good enough in memory: a fresh proposal.
            let (tool, x, y, source) = self.valid_proposal();
            return self.act(Candidate::new(tool, x, y, 0.0, 0.0, source.into()), Reason::Direct);
        }
        self.proposal()
    }

    /// Does this search, not yet past its first proposal, start in memory ([`MemoryFirst`])?
    fn looks_in_memory_first(&self) -> bool {
        self.since_action == 0
            && match self.cfg.memory_first {
                MemoryFirst::Never => false,
                MemoryFirst::FirstPlacement => self.attempts.is_empty(),
                MemoryFirst::EveryPlacement => true,
            }
    }

    fn finish(&mut self) -> AgentEvent {
        let (attempts, sims) = (self.attempts.len(), self.sims);
        let e =
            if self.solved() { AgentEvent::Solved { attempts, sims } } else { AgentEvent::GaveUp { attempts, sims } };
        self.finished = Some(e.clone());
        e
    }

    fn tool_name(&self, k: usize) -> String {
        self.level.tools[k].name.clone()
    }

    /// A valid placement of tool `k` from the model's sampler; never fails: Agent::new
    /// checked that every tool has valid placements, and the search only widens here.
    fn sample_tool(&mut self, k: usize) -> (f64, f64) {
        let name = &self.level.tools[k].name;
        let tries = self.cfg.max_resample;
        if let Some(p) = self.proposer.sample_valid(&mut self.rng, &self.checker, name, tries) {
            return p;
        }
        let uniform = Proposer::Uniform { width: self.level.dims.x, height: self.level.dims.y };
        loop {
            if let Some(p) = uniform.sample_valid(&mut self.rng, &self.checker, name, tries) {
                return p;
            }
        }
    }

    /// A proposal: from the policy, or (probability epsilon, or before the policy has learnt
    /// anything, or for models without a policy) from the sampler with a uniform tool.
    fn propose(&mut self) -> Proposed {
        let sampler_source = self.sampler_source();
        let learnt = match self.cfg.prior_until_reward {
            Some(v) if self.model.simulates() => self.best_reward > v,
            _ => self.best_reward > 0.0 || self.model.simulates(),
        };
        let use_policy = self.model.updates() && learnt && self.rng.random::<f64>() >= self.cfg.epsilon;
        if use_policy {
            let mut last = None;
            for _ in 0..self.cfg.policy_tries.unwrap_or(self.cfg.max_resample) {
                let (k, x, y) = self.policy.sample(&mut self.rng);
                if self.checker.check(&self.level.tools[k].name, x, y).is_ok() {
                    return Proposed { tool: k, x, y, source: Source::Policy, valid: true };
                }
                last = Some((k, x, y));
            }
            if let (Some(_), Some((k, x, y))) = (self.cfg.policy_tries, last) {
                return Proposed { tool: k, x, y, source: Source::Policy, valid: false };
            }
        }
        let k = prior::index(&mut self.rng, self.level.tools.len());
        let (x, y) = self.sample_tool(k);
        Proposed { tool: k, x, y, source: sampler_source, valid: true }
    }

    /// A proposal that can be placed: a spent policy proposal is replaced by a draw of the
    /// sampler for its tool.
    fn valid_proposal(&mut self) -> (usize, f64, f64, Source) {
        let p = self.propose();
        if p.valid {
            return (p.tool, p.x, p.y, p.source);
        }
        let (x, y) = self.sample_tool(p.tool);
        (p.tool, x, y, self.sampler_source())
    }

    /// What this model's sampler (prior or uniform) proposals are called.
    fn sampler_source(&self) -> Source {
        match self.model.sampler() {
            Sampler::Prior => Source::Prior,
            Sampler::Uniform => Source::Uniform,
        }
    }

    /// Mean reward of `n_sims` noisy simulations of tool `k` at (x, y), and their paths
    /// (with `record_paths`).
    fn score(&mut self, k: usize, x: f64, y: f64) -> (f64, Paths) {
        self.score_n(k, x, y, self.cfg.n_sims)
    }

    /// [`Self::score`] with `n` simulations.
    fn score_n(&mut self, k: usize, x: f64, y: f64, n: usize) -> (f64, Paths) {
        let action = Action::new(self.tool_name(k), x, y);
        let mut total = 0.0;
        let mut paths = Vec::new();
        for _ in 0..n {
            let noise = NoiseRng {
                sd_direction: self.cfg.sd_direction,
                sd_elasticity: self.cfg.sd_elasticity,
                seed: self.rng.next_u64(),
                every_step: self.cfg.noise_every_step,
            };
            self.sims += 1;
            let record = self.cfg.record_paths;
            // The scene (and where the tool lands) this simulation imagines; `None`: the
            // placement overlaps every noisy scene drawn, a simulation worth 0.
            let scene = match &self.scene {
                None => Some(None),
                Some(scene) => {
                    let redraws = if self.cfg.scene_redraw_overlap { SCENE_REDRAWS } else { 0 };
                    let placed = (0..=redraws as u64).find_map(|k| {
                        let (level, d) = scene.apply(&self.level, noise.seed.wrapping_add(k));
                        let moved = Action::new(&action.tool, action.x + d.x, action.y + d.y);
                        let checker = PlacementChecker::new(&level);
                        checker.check(&moved.tool, moved.x, moved.y).is_ok().then_some((level, checker, moved))
                    });
                    // With redraws, a placement no noisy scene admits is imagined in the level's.
                    placed.map(Some).or((redraws > 0).then_some(None))
                }
            };
            let Some(scene) = scene else { continue };
            let (checker, level, act) = match &scene {
                Some((level, checker, moved)) => (checker, level, moved),
                None => (&self.checker, &self.level, &action),
            };
            let measured = reward::measure(checker, level, Some(act), &self.imagined, Some(noise), true, record);
            match measured {
                Ok(m) => {
                    total += reward::reward_with(&m, self.baseline, self.clamp(), self.cfg.reward_norm);
                    paths.extend(m.paths);
                }
                // Callers only score valid placements; an invalid one is worth nothing.
                Err(_) => return (0.0, paths),
            }
        }
        (total / n as f64, paths)
    }

    /// T: proposals of one placement before the fallback (`no-update` reads its own).
    fn max_proposals(&self) -> usize {
        match self.cfg.no_update_max_proposals {
            Some(t) if self.model == Model::NoUpdate => t,
            _ => self.cfg.max_proposals,
        }
    }

    fn clamp(&self) -> reward::Clamp {
        let min_base = match self.cfg.no_update_reward_min_base {
            Some(b) if self.model == Model::NoUpdate => b,
            _ => self.cfg.reward_min_base,
        };
        reward::Clamp { min_base, floor: self.cfg.reward_floor }
    }

    /// A REINFORCE step on an imagined reward (`real`: on a real outcome or a counterfactual).
    fn learn(&mut self, k: usize, x: f64, y: f64, r: f64, real: bool) {
        self.note_reward(r);
        if self.model.updates() {
            let lr = if real {
                self.cfg.learning_rate_real.unwrap_or(self.cfg.learning_rate)
            } else {
                self.cfg.learning_rate
            };
            let rule = StepRule {
                lr,
                max_step: self.cfg.max_step,
                natural: self.cfg.natural_gradient,
                logit_scale: self.cfg.logit_lr_scale,
            };
            self.policy.update(k, x, y, r, &rule);
        }
    }

    /// Every reward the model learns from or acts on passes here.
    fn note_reward(&mut self, r: f64) {
        self.best_reward = self.best_reward.max(r);
    }

    fn prior_sample(&mut self, k: usize) -> AgentEvent {
        let (x, y) = self.sample_tool(k);
        let n = self.cfg.n_sims_init.unwrap_or(self.cfg.n_sims);
        let (reward, paths) = self.score_n(k, x, y, n);
        self.learn(k, x, y, reward, false);
        self.remember(Candidate::new(k, x, y, reward, n as f64, Origin::Initial));
        if self.init_done == self.cfg.n_init_per_tool * self.level.tools.len() {
            self.place_policy();
        }
        AgentEvent::PriorSample { tool: self.tool_name(k), x, y, reward, sims: self.sims, paths }
    }

    /// Moves each tool's Gaussian as `policy_init` says, from the initial samples in memory.
    fn place_policy(&mut self) {
        for k in 0..self.level.tools.len() {
            let mine = self.candidates.iter().filter(|c| c.tool == k && c.origin == Origin::Initial);
            let at = match self.cfg.policy_init {
                PolicyInit::Fixed => return,
                PolicyInit::BestSample => mine
                    .fold(None, |b: Option<&Candidate>, c| match b {
                        Some(b) if b.reward >= c.reward => Some(b),
                        _ => Some(c),
                    })
                    .map(|c| [c.x, c.y]),
                PolicyInit::SampleMean => {
                    let (n, sx, sy) = mine.fold((0.0, 0.0, 0.0), |(n, sx, sy), c| (n + 1.0, sx + c.x, sy + c.y));
                    (n > 0.0).then(|| [sx / n, sy / n])
                }
            };
            if let Some(m) = at {
                self.policy.set_gaussian(k, m, self.cfg.policy_sd);
            }
        }
    }

    fn proposal(&mut self) -> AgentEvent {
        let Proposed { tool: k, x, y, source, valid } = self.propose();
        if !valid {
            // A spent proposal: the policy found no valid point (`policy_tries`).
            self.count_unacted_proposal(None);
            return AgentEvent::Proposal {
                tool: self.tool_name(k),
                x,
                y,
                reward: 0.0,
                source,
                sims: self.sims,
                paths: Vec::new(),
            };
        }
        let (reward, paths) = self.score(k, x, y);
        let c = Candidate::new(k, x, y, reward, self.cfg.n_sims as f64, source.into());
        if reward > self.cfg.threshold {
            self.note_reward(reward);
            let act = match self.cfg.act_on {
                ActOn::Proposal => c,
                ActOn::Best => {
                    self.remember(c);
                    self.take_best()
                }
            };
            self.work.push_back(Work::Act(act, Reason::Threshold));
        } else {
            self.learn(k, x, y, reward, false);
            let last = c.clone();
            self.remember(c);
            self.count_unacted_proposal(Some(last));
        }
        AgentEvent::Proposal { tool: self.tool_name(k), x, y, reward, source, sims: self.sims, paths }
    }

    /// Counts a proposal that was not acted on; after T of them the model acts as `fallback`
    /// says (`last`: the proposal just imagined; a spent one leaves the best in memory).
    fn count_unacted_proposal(&mut self, last: Option<Candidate>) {
        self.since_action += 1;
        if self.since_action >= self.max_proposals() {
            let act = match (self.cfg.fallback, last) {
                (Fallback::Last, Some(c)) => self.take(c),
                _ => self.take_best(),
            };
            self.work.push_back(Work::Act(act, Reason::Best));
        }
    }

    /// Adds a scored action to the memory; an action already there (the same tool at the
    /// same point, imagined again) pools its simulations with the earlier ones.
    fn remember(&mut self, c: Candidate) {
        match self.candidates.iter_mut().find(|o| o.is(c.tool, c.x, c.y)) {
            Some(o) if self.cfg.memory != MemoryRule::Forget => o.pool(c.reward, c.weight),
            _ => self.candidates.push(c),
        }
    }

    /// The index of the best-valued action in memory (first of equals), except the one just
    /// tried with `exclude_last`.
    fn best_index(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, c) in self.candidates.iter().enumerate() {
            if self.cfg.exclude_last && self.tried.last().is_some_and(|&(t, x, y)| c.is(t, x, y)) {
                continue;
            }
            let better = match best {
                None => true,
                Some(b) if self.cfg.ties_to_latest => c.reward >= self.candidates[b].reward,
                Some(b) => c.reward > self.candidates[b].reward,
            };
            if better {
                best = Some(i);
            }
        }
        best
    }

    fn best_value(&self) -> Option<f64> {
        self.best_index().map(|i| self.candidates[i].reward)
    }

    /// The best-valued action in memory (see [`Self::best_index`]); under
    /// `MemoryRule::Forget` it leaves the memory. With nothing to choose from, a fresh proposal.
    fn take_best(&mut self) -> Candidate {
        match self.best_index() {
            Some(i) if self.cfg.memory == MemoryRule::Forget => self.candidates.remove(i),
            Some(i) => self.candidates[i].clone(),
            None => {
                let (k, x, y, source) = self.valid_proposal();
                Candidate::new(k, x, y, 0.0, 0.0, source.into())
            }
        }
    }

    /// `c` to act on, taken out of memory as [`Self::take_best`] takes its choice.
    fn take(&mut self, c: Candidate) -> Candidate {
        if self.cfg.memory == MemoryRule::Forget {
            self.candidates.retain(|o| !o.is(c.tool, c.x, c.y));
        }
        c
    }

    /// The memory's value of an action after a real outcome `r` (see [`MemoryRule`]).
    fn observe(&mut self, c: &Candidate, r: f64) {
        match self.cfg.memory {
            // An action tried in the world is no longer a candidate (the world is deterministic).
            MemoryRule::Forget => self.candidates.retain(|o| !o.is(c.tool, c.x, c.y)),
            MemoryRule::Replace | MemoryRule::Average => {
                let w = self.cfg.real_weight;
                let replace = self.cfg.memory == MemoryRule::Replace;
                match self.candidates.iter_mut().find(|o| o.is(c.tool, c.x, c.y)) {
                    Some(o) if !replace => o.pool(r, w),
                    Some(o) => (o.reward, o.weight) = (r, w),
                    None => self.candidates.push(Candidate::new(c.tool, c.x, c.y, r, w, c.origin)),
                }
            }
        }
    }

    fn act(&mut self, c: Candidate, reason: Reason) -> AgentEvent {
        let tool = self.tool_name(c.tool);
        let action = Action::new(tool.clone(), c.x, c.y);
        let m = reward::measure(&self.checker, &self.level, Some(&action), &self.physics, None, false, false)
            .expect("the agent only acts on checked placements");
        let reward = reward::reward_with(&m, self.baseline, self.clamp(), self.cfg.reward_norm);
        let repeat = self.was_tried(c.tool, c.x, c.y);
        self.attempts.push(Attempt { tool: tool.clone(), x: c.x, y: c.y, solved: m.solved, origin: c.origin });
        self.since_action = 0;
        self.last_real = reward;
        let remembered = if m.solved { reward } else { self.cfg.failure_value.unwrap_or(reward) };
        self.observe(&c, remembered);
        self.tried.push((c.tool, c.x, c.y));
        if !self.model.remembers() {
            // The next placement comes from a fresh batch of proposals.
            self.candidates.clear();
        }
        if m.solved {
            self.work.clear();
        } else {
            if self.cfg.failure_learning_skip_at_or_below.is_none_or(|floor| reward > floor) {
                self.learn(c.tool, c.x, c.y, reward - self.cfg.failure_learning_shift, true);
            }
            if self.model.remembers() && self.attempts.len() < self.cfg.max_attempts {
                // The other tools at the failed spot: imagined, or without imagination
                // remembered at the reward just observed. Under `Forget` a tool already tried
                // here is not imagined again; a memory that keeps tried actions imagines every
                // other tool (pooling repeats).
                let keep = self.cfg.memory != MemoryRule::Forget;
                for k in 0..self.level.tools.len() {
                    if k == c.tool || self.checker.check(&self.level.tools[k].name, c.x, c.y).is_err() {
                        continue;
                    }
                    if self.model.simulates() {
                        if keep || !self.was_tried(k, c.x, c.y) {
                            self.work.push_back(Work::Imagine { tool: k, x: c.x, y: c.y });
                        }
                    } else if !self.candidates.iter().any(|o| o.is(k, c.x, c.y)) {
                        self.learn(k, c.x, c.y, reward, true);
                        let w = self.cfg.real_weight;
                        self.remember(Candidate::new(k, c.x, c.y, reward, w, Origin::Counterfactual));
                    }
                }
            }
        }
        let e = AgentEvent::Action {
            attempt: self.attempts.len(),
            tool,
            x: c.x,
            y: c.y,
            solved: m.solved,
            reward,
            reason,
            origin: c.origin,
            repeat,
            sims: self.sims,
        };
        if m.solved {
            self.finish();
        }
        e
    }

    fn was_tried(&self, k: usize, x: f64, y: f64) -> bool {
        self.tried.iter().any(|&(t, tx, ty)| t == k && tx == x && ty == y)
    }

    fn imagine(&mut self, k: usize, x: f64, y: f64) -> AgentEvent {
        let (reward, paths) = self.score(k, x, y);
        self.learn(k, x, y, reward, true);
        let mut c = Candidate::new(k, x, y, reward, self.cfg.n_sims as f64, Origin::Counterfactual);
        if self.cfg.counterfactual_real_weight > 0.0 {
            c.pool(self.last_real, self.cfg.counterfactual_real_weight);
        }
        match self.candidates.iter_mut().find(|o| o.is(k, x, y)) {
            Some(o) if self.cfg.reimagine_replaces && self.cfg.memory != MemoryRule::Forget => {
                (o.reward, o.weight) = (c.reward, c.weight)
            }
            _ => self.remember(c),
        }
        AgentEvent::Simulated { tool: self.tool_name(k), x, y, reward, sims: self.sims, paths }
    }
}
