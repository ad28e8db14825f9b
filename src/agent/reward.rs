//! The model's reward: 1 - d_min(action) / d_min(no action), where d_min is the minimum over
//! a run of the distance between the goal region and any goal (red) object.
//!
//! - In-goal conditions: the distance to the goal object's region (Goal polygon or Container
//!   interior), or to its solid shapes if it has no region.
//! - SpecificTouch: the distance to the touched object's solid shapes.
//! - The goal objects are `target_objects()`; for AnyInGoal every dynamic body that the
//!   condition counts. FridgeMagnet's goal object is the placed tool itself, which does not
//!   exist without an action: there the normaliser is the tool's own distance at placement.
//!
//! Runs use the game's stepping loop (`simulate::start` + `tick_with`); noisy runs stop as
//! soon as d_min is 0, since the minimum cannot fall further.

use crate::geom::{self, Shape};
use crate::level::{GoalCondition, Level};
use crate::noise::NoiseRng;
use crate::placement::{PlacementChecker, PlacementError};
use crate::simulate::{self, Action, TickResult};
use crate::world::{PhysicsConfig, World};

/// What one run measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunMeasure {
    pub d_min: f64,
    /// The distance at the start (before any step).
    pub d_start: f64,
    pub solved: bool,
}

/// Which bodies of one world the distance is measured between.
struct Probe {
    goal: usize,
    touch: bool,
    targets: Vec<usize>,
}

impl Probe {
    /// `None` when the goal or every goal object is missing (no placed tool).
    fn new(level: &Level, world: &World) -> Option<Probe> {
        let goal = world.index_of(level.goal.goal())?;
        let targets: Vec<usize> = match &level.goal {
            GoalCondition::AnyInGoal { exclusions, .. } => world
                .dynamic_bodies()
                .iter()
                .copied()
                .filter(|&i| i != goal && !exclusions.iter().any(|e| e == world.name(i)))
                .collect(),
            g => g.target_objects().iter().filter_map(|n| world.index_of(n)).collect(),
        };
        if targets.is_empty() {
            return None;
        }
        Some(Probe { goal, touch: matches!(level.goal, GoalCondition::SpecificTouch { .. }), targets })
    }

    fn distance(&self, world: &World) -> f64 {
        let region: Vec<Shape> = match (self.touch, world.region(self.goal)) {
            (false, Some(r)) => vec![Shape::Polygon(r)],
            _ => world.shapes(self.goal),
        };
        let mut best = f64::INFINITY;
        for &t in &self.targets {
            for s in world.shapes(t) {
                for r in &region {
                    best = best.min(geom::distance(&s, r).max(0.0));
                }
            }
        }
        best
    }
}

/// The distance from the goal region to the nearest goal object in `world`, or `None` when
/// none of the named objects exists (no placed tool).
pub fn goal_distance(level: &Level, world: &World) -> Option<f64> {
    Probe::new(level, world).map(|p| p.distance(world))
}

/// Simulates `action` (or none) and tracks d_min after every physics step. With
/// `stop_at_zero`, the run ends as soon as d_min reaches 0 (the reward is then known).
pub fn measure(
    checker: &PlacementChecker,
    level: &Level,
    action: Option<&Action>,
    physics: &PhysicsConfig,
    noise: Option<NoiseRng>,
    stop_at_zero: bool,
) -> Result<RunMeasure, PlacementError> {
    let mut sim = simulate::start(checker, level, action, physics, noise)?;
    let probe = Probe::new(level, sim.world());
    let d_start = probe.as_ref().map_or(f64::INFINITY, |p| p.distance(sim.world()));
    let mut d_min = d_start;
    loop {
        let r = sim.tick_with(|w| {
            if let Some(p) = &probe {
                d_min = d_min.min(p.distance(w));
            }
        });
        if r != TickResult::Running || (stop_at_zero && d_min <= 0.0) {
            break;
        }
    }
    Ok(RunMeasure { d_min, d_start, solved: sim.outcome().status.is_solved() })
}

/// How rewards are clamped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clamp {
    /// Smallest normaliser (px), so a no-action run that grazes the goal cannot divide by 0.
    pub min_base: f64,
    /// Rewards below this are raised to it: an action that drives the goal object far away
    /// is no worse, for learning, than this.
    pub floor: f64,
}

/// The reward of one run given the no-action d_min (`None`: use the run's own start).
pub fn reward(m: &RunMeasure, baseline: Option<f64>, clamp: Clamp) -> f64 {
    if m.solved || m.d_min <= 0.0 {
        return 1.0;
    }
    let base = baseline.unwrap_or(m.d_start);
    if !base.is_finite() || !m.d_min.is_finite() {
        return 0.0;
    }
    (1.0 - m.d_min / base.max(clamp.min_base)).clamp(clamp.floor.min(1.0), 1.0)
}
