//! The policy: a Gaussian mixture over (tool, x, y): softmax tool weights and one
//! axis-aligned 2-D Gaussian per tool, learnt by REINFORCE (Williams 1992):
//! theta += lr * r * grad log pi(a), with the analytic gradient of [`Policy::grad_log_prob`].
//!
//! Parameters per tool k: the logit w_k, the mean m_k and the log standard deviation s_k,
//! positions measured in units of `scale` px (the starting sd), so that every parameter
//! starts on the same footing and one learning rate serves them all. Vanilla REINFORCE on a
//! Gaussian takes mean steps proportional to 1/sd^2 and log-sd steps proportional to the
//! squared z-score, so one far-off sample could throw the policy across the scene: a mean
//! never moves past the action that pulled it, log-sd steps are capped (`max_step`), sds are
//! kept within bounds and means within the scene.
//!
//! Only libm transcendental functions are used, so native and wasm builds agree bit for bit.

use crate::noise::std_normal;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Parameters per tool in the flat vector: w, m_x, m_y, s_x, s_y.
pub const PER_TOOL: usize = 5;

const LN_2PI: f64 = 1.8378770664093453;

/// How the Gaussians' parameters are represented, which sets the geometry of a REINFORCE step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyParam {
    /// Means in units of the starting sd and log-sds, with the safeguards of [`Policy::update`].
    #[default]
    Scaled,
    /// Means and sds in px, plain gradient steps (as an autodiff optimiser would take on a
    /// `loc` and a `scale` tensor): a step moves a mean by lr r (a - m) / sd^2 px, so with
    /// sds of tens of px the Gaussians barely move on imagined rewards while the tool logits
    /// (unitless) learn at the full rate. Only the bounds on sds and means apply.
    Raw,
}

/// Which optimiser takes the REINFORCE steps of a `raw` policy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyOptimizer {
    /// Plain gradient steps, lr r grad: the step scales with the reward and 1/sd^2.
    #[default]
    Sgd,
    /// Adam (Kingma & Ba 2015; beta 0.9 / 0.999, eps 1e-8, as autodiff libraries default):
    /// each parameter moves by about lr per step in the direction its recent gradients agree
    /// on, whatever the reward's size, so a Gaussian travels towards samples that imagine
    /// even a little progress. Every update steps, a zero reward included (the moments decay).
    Adam,
}

/// Adam's running moments over `theta`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamState {
    pub m: Vec<f64>,
    pub v: Vec<f64>,
    pub t: i32,
}

const ADAM_BETA1: f64 = 0.9;
const ADAM_BETA2: f64 = 0.999;
const ADAM_EPS: f64 = 1e-8;

/// How a REINFORCE step is taken (see [`Policy::update`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRule {
    /// Learning rate.
    pub lr: f64,
    /// Largest change of a log-sd in one step.
    pub max_step: f64,
    /// Precondition the Gaussian part by the inverse Fisher information.
    pub natural: bool,
    /// The tool logits' learning rate, as a multiple of `lr` (1: the same).
    pub logit_scale: f64,
}

/// One tool's component of the policy, as plain data (positions in px).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ToolGaussian {
    pub tool: String,
    /// Mixture weight (the weights of all tools sum to 1).
    pub weight: f64,
    pub mean: [f64; 2],
    pub sd: [f64; 2],
}

/// The whole mixture (see [`Policy::state`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyState {
    pub tools: Vec<ToolGaussian>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Policy {
    /// `PER_TOOL` parameters per tool, tool-major.
    pub theta: Vec<f64>,
    /// Length unit of means and sds (px).
    pub scale: f64,
    /// Bounds on the sds (px) and on the means (the scene, px).
    pub sd_min: f64,
    pub sd_max: f64,
    pub width: f64,
    pub height: f64,
    #[serde(default)]
    pub param: PolicyParam,
    /// With a value, `raw` steps are Adam's (see [`PolicyOptimizer`]).
    #[serde(default)]
    pub adam: Option<AdamState>,
}

impl Policy {
    /// Uniform tool weights, every tool's Gaussian at `mean` (px) with sd `sd` (px).
    pub fn new(tools: usize, mean: [f64; 2], sd: f64, bounds: (f64, f64), scene: (f64, f64)) -> Policy {
        Policy::with_param(PolicyParam::Scaled, tools, mean, sd, bounds, scene)
    }

    /// [`Policy::new`] in the given parameterisation.
    pub fn with_param(
        param: PolicyParam,
        tools: usize,
        mean: [f64; 2],
        sd: f64,
        bounds: (f64, f64),
        scene: (f64, f64),
    ) -> Policy {
        let mut theta = Vec::with_capacity(tools * PER_TOOL);
        let scale = match param {
            PolicyParam::Scaled => sd,
            PolicyParam::Raw => 1.0,
        };
        for _ in 0..tools {
            match param {
                PolicyParam::Scaled => theta.extend_from_slice(&[0.0, mean[0] / scale, mean[1] / scale, 0.0, 0.0]),
                PolicyParam::Raw => theta.extend_from_slice(&[0.0, mean[0], mean[1], sd, sd]),
            }
        }
        Policy { theta, scale, sd_min: bounds.0, sd_max: bounds.1, width: scene.0, height: scene.1, param, adam: None }
    }

    /// Takes `raw` steps with `optimizer` from now on (Adam starts with zero moments).
    pub fn set_optimizer(&mut self, optimizer: PolicyOptimizer) {
        self.adam = match optimizer {
            PolicyOptimizer::Sgd => None,
            PolicyOptimizer::Adam => {
                Some(AdamState { m: vec![0.0; self.theta.len()], v: vec![0.0; self.theta.len()], t: 0 })
            }
        };
    }

    /// The sd (in `scale` units) that parameter `s` of `theta` stands for.
    fn sd_of(&self, s: f64) -> f64 {
        match self.param {
            PolicyParam::Scaled => libm::exp(s),
            PolicyParam::Raw => s,
        }
    }

    /// The mixture as plain data; `names` are the tools' names in policy order.
    pub fn state(&self, names: &[String]) -> PolicyState {
        let w = self.weights();
        let tools = (0..self.tools())
            .map(|k| ToolGaussian {
                tool: names.get(k).cloned().unwrap_or_default(),
                weight: w[k],
                mean: self.mean(k),
                sd: self.sd(k),
            })
            .collect();
        PolicyState { tools }
    }

    pub fn tools(&self) -> usize {
        self.theta.len() / PER_TOOL
    }

    /// Tool probabilities (softmax of the logits).
    pub fn weights(&self) -> Vec<f64> {
        softmax(&self.logits())
    }

    fn logits(&self) -> Vec<f64> {
        (0..self.tools()).map(|k| self.theta[k * PER_TOOL]).collect()
    }

    /// Puts tool `k`'s Gaussian at `mean` (px, kept in the scene) with sd `sd` (px, kept
    /// within the bounds); its weight is unchanged.
    pub fn set_gaussian(&mut self, k: usize, mean: [f64; 2], sd: f64) {
        let sd = sd.clamp(self.sd_min, self.sd_max);
        let (mx, my) = (mean[0].clamp(0.0, self.width), mean[1].clamp(0.0, self.height));
        let t = &mut self.theta[k * PER_TOOL..(k + 1) * PER_TOOL];
        match self.param {
            PolicyParam::Scaled => t[1..].copy_from_slice(&[
                mx / self.scale,
                my / self.scale,
                libm::log(sd / self.scale),
                libm::log(sd / self.scale),
            ]),
            PolicyParam::Raw => t[1..].copy_from_slice(&[mx, my, sd, sd]),
        }
    }

    /// Mean of tool `k` (px).
    pub fn mean(&self, k: usize) -> [f64; 2] {
        let t = &self.theta[k * PER_TOOL..];
        [t[1] * self.scale, t[2] * self.scale]
    }

    /// Standard deviations of tool `k` (px).
    pub fn sd(&self, k: usize) -> [f64; 2] {
        let t = &self.theta[k * PER_TOOL..];
        [self.sd_of(t[3]) * self.scale, self.sd_of(t[4]) * self.scale]
    }

    /// Draws (tool, x, y); validity is the caller's business.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> (usize, f64, f64) {
        let w = self.weights();
        let u = rng.random::<f64>();
        let mut k = w.len() - 1;
        let mut acc = 0.0;
        for (i, p) in w.iter().enumerate() {
            acc += p;
            if u < acc {
                k = i;
                break;
            }
        }
        let (m, s) = (self.mean(k), self.sd(k));
        let x = m[0] + s[0] * std_normal(rng);
        let y = m[1] + s[1] * std_normal(rng);
        (k, x, y)
    }

    /// log pi(tool, x, y) under parameters `theta` (a density over px).
    pub fn log_prob_with(&self, theta: &[f64], tool: usize, x: f64, y: f64) -> f64 {
        let logits: Vec<f64> = (0..self.tools()).map(|k| theta[k * PER_TOOL]).collect();
        let t = &theta[tool * PER_TOOL..(tool + 1) * PER_TOOL];
        let mut lp = t[0] - log_sum_exp(&logits);
        for (d, v) in [x, y].into_iter().enumerate() {
            let sd = self.sd_of(t[3 + d]);
            let z = (v / self.scale - t[1 + d]) / sd;
            lp += -0.5 * LN_2PI - libm::log(sd) - libm::log(self.scale) - 0.5 * z * z;
        }
        lp
    }

    pub fn log_prob(&self, tool: usize, x: f64, y: f64) -> f64 {
        self.log_prob_with(&self.theta, tool, x, y)
    }

    /// The analytic gradient of log pi(tool, x, y) with respect to `theta`:
    /// d/dw_j = [j = k] - p_j; d/dm_kd = z_d / sd_kd; d/ds_kd = z_d^2 - 1 for a log-sd
    /// (units of `scale`), (z_d^2 - 1) / sd_kd for a raw sd.
    pub fn grad_log_prob(&self, tool: usize, x: f64, y: f64) -> Vec<f64> {
        let mut g = vec![0.0; self.theta.len()];
        for (j, p) in self.weights().into_iter().enumerate() {
            g[j * PER_TOOL] = if j == tool { 1.0 - p } else { -p };
        }
        let t = &self.theta[tool * PER_TOOL..(tool + 1) * PER_TOOL];
        for (d, v) in [x, y].into_iter().enumerate() {
            let sd = self.sd_of(t[3 + d]);
            let z = (v / self.scale - t[1 + d]) / sd;
            g[tool * PER_TOOL + 1 + d] = z / sd;
            g[tool * PER_TOOL + 3 + d] = match self.param {
                PolicyParam::Scaled => z * z - 1.0,
                PolicyParam::Raw => (z * z - 1.0) / sd,
            };
        }
        g
    }

    /// One REINFORCE step for action (tool, x, y) with reward `r`: theta += lr r grad.
    /// Safeguards, applied to the step afterwards: a mean never moves past the action
    /// itself, a log-sd changes by at most `max_step` per update, and sds and means stay
    /// within bounds.
    ///
    /// With `natural`, the Gaussian part of the gradient is preconditioned by the inverse
    /// Fisher information (sd^2 for a mean, 1/2 for a log-sd; natural policy gradient,
    /// Kakade 2001), which makes the step independent of the current sd: a reward of 1 with
    /// lr 0.5 moves the mean half-way to the action.
    pub fn update(&mut self, tool: usize, x: f64, y: f64, r: f64, rule: &StepRule) {
        let StepRule { lr, max_step, natural, logit_scale } = *rule;
        let lr_of = |i: usize| if i.is_multiple_of(PER_TOOL) { lr * logit_scale } else { lr };
        if lr == 0.0 {
            return;
        }
        if self.param == PolicyParam::Raw && self.adam.is_some() {
            let g = self.grad_log_prob(tool, x, y);
            if let Some(adam) = self.adam.as_mut() {
                adam.t += 1;
                let c1 = 1.0 - libm::pow(ADAM_BETA1, f64::from(adam.t));
                let c2 = 1.0 - libm::pow(ADAM_BETA2, f64::from(adam.t));
                for (i, gi) in g.into_iter().map(|gi| r * gi).enumerate() {
                    adam.m[i] = ADAM_BETA1 * adam.m[i] + (1.0 - ADAM_BETA1) * gi;
                    adam.v[i] = ADAM_BETA2 * adam.v[i] + (1.0 - ADAM_BETA2) * gi * gi;
                    self.theta[i] += lr_of(i) * (adam.m[i] / c1) / (libm::sqrt(adam.v[i] / c2) + ADAM_EPS);
                }
                self.clamp();
                return;
            }
        }
        if r == 0.0 {
            return;
        }
        let g = self.grad_log_prob(tool, x, y);
        let mut step: Vec<f64> = g.iter().enumerate().map(|(i, gi)| lr_of(i) * r * gi).collect();
        let base = tool * PER_TOOL;
        if self.param == PolicyParam::Raw {
            for (t, s) in self.theta.iter_mut().zip(step) {
                *t += s;
            }
            self.clamp();
            return;
        }
        if natural {
            for d in 0..2 {
                let sd = libm::exp(self.theta[base + 3 + d]);
                step[base + 1 + d] *= sd * sd;
                step[base + 3 + d] *= 0.5;
            }
        }
        for (d, v) in [x, y].into_iter().enumerate() {
            let gap = (v / self.scale - self.theta[base + 1 + d]).abs();
            step[base + 1 + d] = step[base + 1 + d].clamp(-gap, gap);
            if max_step > 0.0 {
                step[base + 3 + d] = step[base + 3 + d].clamp(-max_step, max_step);
            }
        }
        for (t, s) in self.theta.iter_mut().zip(step) {
            *t += s;
        }
        self.clamp();
    }

    /// Keeps sds within their bounds and means within the scene.
    fn clamp(&mut self) {
        let (lo, hi) = match self.param {
            PolicyParam::Scaled => (libm::log(self.sd_min / self.scale), libm::log(self.sd_max / self.scale)),
            PolicyParam::Raw => (self.sd_min, self.sd_max),
        };
        let (w, h) = (self.width / self.scale, self.height / self.scale);
        for k in 0..self.tools() {
            let t = &mut self.theta[k * PER_TOOL..(k + 1) * PER_TOOL];
            t[1] = t[1].clamp(0.0, w);
            t[2] = t[2].clamp(0.0, h);
            t[3] = t[3].clamp(lo, hi);
            t[4] = t[4].clamp(lo, hi);
        }
    }
}

fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    m + libm::log(v.iter().map(|x| libm::exp(x - m)).sum::<f64>())
}

fn softmax(v: &[f64]) -> Vec<f64> {
    let l = log_sum_exp(v);
    v.iter().map(|x| libm::exp(x - l)).collect()
}
