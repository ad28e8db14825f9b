//! The one stepping loop, shared by the game, the CLI, the model and the tests: a level, an
//! optional tool placement and a [`PhysicsConfig`] in, an [`Outcome`] out.
//!
//! Like the authors' `runGW(world + tool, maxtime = 20, step = 0.1)`: each 0.1 s tick runs
//! `steps_per_tick` physics steps, the goal is checked once per tick, and the run ends when
//! the goal holds or level time reaches the horizon.

use crate::goal::GoalTracker;
use crate::level::Level;
use crate::noise::NoiseRng;
use crate::placement::{PlacementChecker, PlacementError};
use crate::world::{PhysicsConfig, PlacedTool, Pose2, World};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Place `tool` with its origin at (`x`, `y`) (world px, y up).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Action {
    pub tool: String,
    pub x: f64,
    pub y: f64,
}

impl Action {
    pub fn new(tool: impl Into<String>, x: f64, y: f64) -> Action {
        Action { tool: tool.into(), x, y }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    Solved,
    NotSolved,
    /// The placement was refused; nothing was simulated.
    Invalid {
        reason: String,
    },
}

impl Status {
    pub fn is_solved(&self) -> bool {
        matches!(self, Status::Solved)
    }
    pub fn is_invalid(&self) -> bool {
        matches!(self, Status::Invalid { .. })
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    #[serde(flatten)]
    pub status: Status,
    /// Level time at the end (s): when the goal was reached, or the horizon. Written rounded
    /// to 1e-9 s (the level time is a sum of 0.1 s ticks, 7.1000000000000005 is tick 71).
    #[serde(serialize_with = "serialize_level_time")]
    pub time_s: f64,
    /// Physics steps actually computed (fewer than the horizon when everything came to rest).
    pub steps: u32,
}

fn serialize_level_time<S: serde::Serializer>(t: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(if t.is_finite() { libm::round(t * 1e9) / 1e9 } else { *t })
}

/// Poses of the dynamic bodies, recorded every `every` physics steps (frame 0 = at load).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub every: u32,
    pub names: Vec<String>,
    /// `frames[k][i]` = pose of body `names[i]` after `k * every` steps.
    pub frames: Vec<Vec<Pose2>>,
}

impl Trajectory {
    /// A digest of every recorded number (bit patterns), for determinism tests.
    pub fn digest(&self) -> String {
        let mut h = Sha256::new();
        h.update(self.every.to_le_bytes());
        for n in &self.names {
            h.update(n.as_bytes());
            h.update([0]);
        }
        for f in &self.frames {
            for p in f {
                h.update(p.x.to_bits().to_le_bytes());
                h.update(p.y.to_bits().to_le_bytes());
                h.update(p.angle.to_bits().to_le_bytes());
            }
        }
        h.finalize().iter().take(16).map(|b| format!("{b:02x}")).collect()
    }
}

/// What one tick did.
#[derive(Clone, Debug, PartialEq)]
pub enum TickResult {
    Running,
    Finished(Status),
}

/// A simulation in progress, one tick at a time (the game draws between ticks).
pub struct Simulation {
    world: World,
    goal: GoalTracker,
    cfg: PhysicsConfig,
    /// Level time, accumulated as in the original (see `goal`).
    time: f64,
    /// runGW's own clock for the horizon, accumulated separately as there.
    clock: f64,
    /// The level time of the last tick before the horizon.
    last_time: f64,
    ticks: u32,
    steps: u32,
    finished: Option<Status>,
    /// Every body at rest: the remaining ticks need no physics.
    frozen: bool,
    /// Consecutive ticks at rest (see `PhysicsConfig::rest_speed`).
    rest_ticks: u32,
}

impl Simulation {
    /// Starts a run; `placed` is a checked placement (see [`PlacementChecker`]).
    pub fn new(level: &Level, placed: Option<&PlacedTool>, cfg: &PhysicsConfig, noise: Option<NoiseRng>) -> Simulation {
        let world = World::new(level, placed, cfg, noise);
        let goal = GoalTracker::new(level, &world, cfg.touch_distance);
        let mut last_time = 0.0;
        while last_time < cfg.horizon_s {
            last_time += cfg.tick_s;
        }
        Simulation {
            world,
            goal,
            cfg: cfg.clone(),
            time: 0.0,
            clock: 0.0,
            last_time,
            ticks: 0,
            steps: 0,
            finished: None,
            frozen: false,
            rest_ticks: 0,
        }
    }

    /// Advances one tick unless the run is over.
    pub fn tick(&mut self) -> TickResult {
        self.tick_with(|_| {})
    }

    /// Advances one tick, calling `on_step` after every physics step (also for the steps a
    /// world at rest skips, whose poses are unchanged).
    pub fn tick_with(&mut self, mut on_step: impl FnMut(&World)) -> TickResult {
        if let Some(s) = &self.finished {
            return TickResult::Finished(s.clone());
        }
        self.time += self.cfg.tick_s;
        for _ in 0..self.cfg.steps_per_tick {
            if !self.frozen {
                self.world.step();
                self.steps += 1;
                self.goal.after_step(&self.world, self.time);
            }
            on_step(&self.world);
        }
        if !self.frozen {
            if self.cfg.rest_speed > 0.0 {
                let at_rest = self.world.max_point_speed() < self.cfg.rest_speed;
                self.rest_ticks = if at_rest { self.rest_ticks + 1 } else { 0 };
            }
            self.frozen = self.cfg.rest_speed > 0.0 && self.rest_ticks >= self.cfg.rest_ticks;
        }
        self.clock += self.cfg.tick_s;
        self.ticks += 1;
        if self.goal.is_won(self.time) {
            self.finished = Some(Status::Solved);
        } else if self.clock >= self.cfg.horizon_s
            || (self.frozen && !self.goal.is_running())
            || !self.goal.can_still_win(self.time, self.cfg.tick_s, self.last_time)
        {
            // The horizon, or at rest with the goal not holding, or too late to hold the goal
            // for its duration before the horizon: the outcome cannot change any more.
            self.finished = Some(Status::NotSolved);
        }
        match &self.finished {
            Some(s) => TickResult::Finished(s.clone()),
            None => TickResult::Running,
        }
    }

    pub fn is_finished(&self) -> bool {
        self.finished.is_some()
    }

    /// Runs to the end.
    pub fn run(&mut self) -> Outcome {
        while self.tick() == TickResult::Running {}
        self.outcome()
    }

    /// The outcome so far (final once [`Self::is_finished`]).
    pub fn outcome(&self) -> Outcome {
        let status = self.finished.clone().unwrap_or(Status::NotSolved);
        // A run that ended early at rest reports the horizon, as the original would.
        let time_s = if status == Status::NotSolved { self.cfg.horizon_s } else { self.ticks as f64 * self.cfg.tick_s };
        Outcome { status, time_s, steps: self.steps }
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn ticks(&self) -> u32 {
        self.ticks
    }

    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Level time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Poses of the dynamic bodies, in creation order.
    pub fn poses(&self) -> Vec<Pose2> {
        self.world.dynamic_bodies().iter().map(|&i| self.world.pose(i)).collect()
    }
}

/// Simulates one placement (or none) to the end.
pub fn simulate(level: &Level, action: Option<&Action>, cfg: &PhysicsConfig) -> Outcome {
    simulate_checked(&PlacementChecker::new(level), level, action, cfg, None)
}

/// [`simulate`] with a prebuilt placement checker and optional collision noise.
pub fn simulate_checked(
    checker: &PlacementChecker,
    level: &Level,
    action: Option<&Action>,
    cfg: &PhysicsConfig,
    noise: Option<NoiseRng>,
) -> Outcome {
    match start(checker, level, action, cfg, noise) {
        Ok(mut sim) => sim.run(),
        Err(e) => invalid(e),
    }
}

/// Checks the placement and starts a run.
pub fn start(
    checker: &PlacementChecker,
    level: &Level,
    action: Option<&Action>,
    cfg: &PhysicsConfig,
    noise: Option<NoiseRng>,
) -> Result<Simulation, PlacementError> {
    let placed = match action {
        Some(a) => Some(checker.check(&a.tool, a.x, a.y)?),
        None => None,
    };
    Ok(Simulation::new(level, placed.as_ref(), cfg, noise))
}

pub fn invalid(e: PlacementError) -> Outcome {
    Outcome { status: Status::Invalid { reason: e.to_string() }, time_s: 0.0, steps: 0 }
}

/// Simulates and records the dynamic bodies every `every` steps until the run ends.
pub fn simulate_recorded(
    level: &Level,
    action: Option<&Action>,
    cfg: &PhysicsConfig,
    every: u32,
) -> (Outcome, Trajectory) {
    let every = every.max(1);
    let checker = PlacementChecker::new(level);
    let mut sim = match start(&checker, level, action, cfg, None) {
        Ok(s) => s,
        Err(e) => return (invalid(e), Trajectory { every, names: vec![], frames: vec![] }),
    };
    let names = sim.world.dynamic_bodies().iter().map(|&i| sim.world.name(i).to_string()).collect();
    let mut frames = vec![sim.poses()];
    let mut since = 0;
    loop {
        let r = sim.tick_with(|w| {
            since += 1;
            if since == every {
                since = 0;
                frames.push(w.dynamic_bodies().iter().map(|&i| w.pose(i)).collect());
            }
        });
        if r != TickResult::Running {
            break;
        }
    }
    (sim.outcome(), Trajectory { every, names, frames })
}
