//! The model's reward: 1 - d_min(action) / d_min(no action), where d_min is the minimum over
//! a run of the distance between the goal and the goal (red) objects.
//!
//! The distance is the one of the authors' environment (pyGameWorld's
//! `distanceToGoalContainer`): a POINT distance from each goal object's body position (ball
//! centre, polygon or compound centroid, as `World::pose` reports it), not a shape-to-shape
//! distance:
//!
//! - Container goal: 0 when the point is inside the region the container's points enclose,
//!   otherwise the distance from the point to the segment from the container's first point
//!   to its last point: its opening ("the distance to the top of the container"). A ball
//!   resting against the outside of a wall is therefore as far from the goal as it is from
//!   the opening, not a few px (shape distances made such near misses score almost 1 and
//!   trapped the policy there).
//! - Goal polygon: the distance from the point to the polygon, 0 inside.
//! - SpecificTouch: the authors use a crude proxy (the difference of the two objects'
//!   distances from the origin); here it is the distance between the two objects' solid
//!   shapes instead, which is 0 exactly when they touch.
//! - The goal objects are `target_objects()`; for AnyInGoal every dynamic body that the
//!   condition counts. FridgeMagnet's goal object is the placed tool itself, which does not
//!   exist without an action: there the normaliser is the tool's own distance at placement.
//!
//! As in the authors' model, which reads the goal objects' positions off the path their
//! engine returns every 0.1 s, the distance is taken at the start and after every 0.1 s tick
//! (not after every physics step). Noisy runs stop as soon as d_min is 0, since the minimum
//! cannot fall further.

use crate::geom::{self, Vec2};
use crate::level::{GoalCondition, Level, ObjectShape};
use crate::noise::NoiseRng;
use crate::placement::{PlacementChecker, PlacementError};
use crate::simulate::{self, Action, TickResult};
use crate::world::{PhysicsConfig, World};

/// What one run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RunMeasure {
    pub d_min: f64,
    /// The distance at the start (before any step).
    pub d_start: f64,
    /// Per goal object (in [`Probe`] target order, region goals only): the minimum over the
    /// run and the distance at the start.
    pub d_min_each: Vec<f64>,
    pub d_start_each: Vec<f64>,
    pub solved: bool,
    /// With `record`: the positions of each goal object (in [`Probe`] target order) at the
    /// start and after every tick until the run ended; empty otherwise.
    pub paths: Vec<Vec<[f64; 2]>>,
}

/// How the distance to the goal is measured.
#[derive(Clone, Debug, PartialEq)]
enum GoalShape {
    /// The container's region (its points, closed), whose first and last points are the
    /// ends of its opening. `None`: the container moves, read its region off the world.
    Container(Option<Vec<Vec2>>),
    /// A Goal polygon (static) or any other region-bearing object.
    Region(Option<Vec<Vec2>>),
    /// SpecificTouch: the solid shapes of the two objects.
    Touch,
}

/// Which bodies of one world the distance is measured between.
struct Probe {
    goal: usize,
    shape: GoalShape,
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
        // A static goal's region never moves: read it once.
        let fixed = (!world.is_dynamic(goal)).then(|| world.region(goal)).flatten();
        let is_container =
            level.object(level.goal.goal()).is_some_and(|o| matches!(o.shape, ObjectShape::Container { .. }));
        let shape = match &level.goal {
            GoalCondition::SpecificTouch { .. } => GoalShape::Touch,
            _ if world.region(goal).is_none() => GoalShape::Touch,
            _ if is_container => GoalShape::Container(fixed),
            _ => GoalShape::Region(fixed),
        };
        Some(Probe { goal, shape, targets })
    }

    fn distance(&self, world: &World) -> f64 {
        self.distances(world, None)
    }

    /// The distance of the nearest goal object; with `each`, every goal object's distance is
    /// written there too (region goals; a touch goal writes nothing).
    fn distances(&self, world: &World, mut each: Option<&mut Vec<f64>>) -> f64 {
        let live;
        let region = match &self.shape {
            GoalShape::Touch => return self.shape_distance(world),
            GoalShape::Container(Some(r)) | GoalShape::Region(Some(r)) => r,
            GoalShape::Container(None) | GoalShape::Region(None) => match world.region(self.goal) {
                Some(r) => {
                    live = r;
                    &live
                }
                None => return self.shape_distance(world),
            },
        };
        let container = matches!(self.shape, GoalShape::Container(_));
        let mut best = f64::INFINITY;
        if let Some(e) = each.as_deref_mut() {
            e.clear();
        }
        for &t in &self.targets {
            let p = world.pose(t);
            let d = point_goal_distance(region, Vec2::new(p.x, p.y), container);
            best = best.min(d);
            if let Some(e) = each.as_deref_mut() {
                e.push(d);
            }
        }
        best
    }

    /// The distance between the solid shapes of the goal object and of the goal objects.
    fn shape_distance(&self, world: &World) -> f64 {
        let goal_shapes = world.shapes(self.goal);
        let mut best = f64::INFINITY;
        for &t in &self.targets {
            for s in world.shapes(t) {
                for g in &goal_shapes {
                    best = best.min(geom::distance(&s, g).max(0.0));
                }
            }
        }
        best
    }

    fn positions<'a>(&'a self, world: &'a World) -> impl Iterator<Item = [f64; 2]> + 'a {
        self.targets.iter().map(|&t| {
            let p = world.pose(t);
            [p.x, p.y]
        })
    }
}

/// The authors' point distance to a goal region: 0 inside; outside, to the opening (the
/// segment from the first to the last point) of a container, or to the nearest edge of a
/// Goal polygon.
pub fn point_goal_distance(region: &[Vec2], p: Vec2, container: bool) -> f64 {
    if region.is_empty() || geom::point_in_polygon(region, p) {
        return 0.0;
    }
    let n = region.len();
    if container {
        return geom::segment_distance(region[0], region[n - 1], p);
    }
    (0..n).map(|i| geom::segment_distance(region[i], region[(i + 1) % n], p)).fold(f64::INFINITY, f64::min)
}

/// The distance from the goal to the nearest goal object in `world`, or `None` when none of
/// the named objects exists (no placed tool).
pub fn goal_distance(level: &Level, world: &World) -> Option<f64> {
    Probe::new(level, world).map(|p| p.distance(world))
}

/// Simulates `action` (or none) and tracks d_min at the start and after every tick. With
/// `stop_at_zero`, the run ends as soon as d_min reaches 0 (the reward is then known). With
/// `record`, the goal objects' positions are kept at the same instants.
pub fn measure(
    checker: &PlacementChecker,
    level: &Level,
    action: Option<&Action>,
    physics: &PhysicsConfig,
    noise: Option<NoiseRng>,
    stop_at_zero: bool,
    record: bool,
) -> Result<RunMeasure, PlacementError> {
    let mut sim = simulate::start(checker, level, action, physics, noise)?;
    let probe = Probe::new(level, sim.world());
    let mut d_start_each = Vec::new();
    let d_start = probe.as_ref().map_or(f64::INFINITY, |p| p.distances(sim.world(), Some(&mut d_start_each)));
    let mut d_min_each = d_start_each.clone();
    let mut now = Vec::new();
    let mut paths: Vec<Vec<[f64; 2]>> = Vec::new();
    if let (true, Some(p)) = (record, &probe) {
        paths = p.positions(sim.world()).map(|x| vec![x]).collect();
    }
    let mut d_min = d_start;
    loop {
        if stop_at_zero && d_min <= 0.0 {
            break;
        }
        let r = sim.tick();
        if let Some(p) = &probe {
            d_min = d_min.min(p.distances(sim.world(), Some(&mut now)));
            for (m, d) in d_min_each.iter_mut().zip(&now) {
                *m = m.min(*d);
            }
            if record {
                for (path, x) in paths.iter_mut().zip(p.positions(sim.world())) {
                    path.push(x);
                }
            }
        }
        if r != TickResult::Running {
            break;
        }
    }
    Ok(RunMeasure { d_min, d_start, d_min_each, d_start_each, solved: sim.outcome().status.is_solved(), paths })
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

/// What d_min is divided by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Norm {
    /// d_min of the run without a tool: doing nothing is worth 0.
    #[default]
    NoAction,
    /// The distance at the start: doing nothing is worth what the scene does by itself (a
    /// ball that rolls near the goal unaided makes most actions look good).
    Start,
    /// Per goal object, 1 - its d_min / its distance at the start; the best object counts.
    StartEach,
}

/// The reward of one run given the no-action d_min (`None`: use the run's own start).
pub fn reward(m: &RunMeasure, baseline: Option<f64>, clamp: Clamp) -> f64 {
    reward_with(m, baseline, clamp, Norm::NoAction)
}

/// [`reward`] with the normaliser `norm` (`baseline` is only read for `Norm::NoAction`).
pub fn reward_with(m: &RunMeasure, baseline: Option<f64>, clamp: Clamp, norm: Norm) -> f64 {
    if m.solved || m.d_min <= 0.0 {
        return 1.0;
    }
    let floor = clamp.floor.min(1.0);
    if norm == Norm::StartEach && !m.d_min_each.is_empty() {
        let best = m
            .d_min_each
            .iter()
            .zip(&m.d_start_each)
            .map(|(d, s)| if s.is_finite() && d.is_finite() { 1.0 - d / s.max(clamp.min_base) } else { 0.0 })
            .fold(f64::NEG_INFINITY, f64::max);
        return best.clamp(floor, 1.0);
    }
    let base = match norm {
        Norm::NoAction => baseline.unwrap_or(m.d_start),
        Norm::Start | Norm::StartEach => m.d_start,
    };
    if !base.is_finite() || !m.d_min.is_finite() {
        return 0.0;
    }
    (1.0 - m.d_min / base.max(clamp.min_base)).clamp(floor, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn container_distance_is_to_the_opening() {
        // Basic's container: walls down from (330, 100) and up to (375, 100), open at the top.
        let c = [v(330.0, 100.0), v(330.0, 5.0), v(375.0, 5.0), v(375.0, 100.0)];
        assert_eq!(point_goal_distance(&c, v(350.0, 50.0), true), 0.0, "inside");
        assert_eq!(point_goal_distance(&c, v(350.0, 130.0), true), 30.0, "above the opening");
        // A ball resting against the outer left wall, 15 px from the floor: far from the
        // opening, although its shape is a few px from the region.
        let beside = point_goal_distance(&c, v(314.0, 15.0), true);
        assert!((beside - (16.0f64 * 16.0 + 85.0 * 85.0).sqrt()).abs() < 1e-9, "{beside}");
        // A Goal polygon counts its nearest edge.
        let floor = [v(0.0, 0.0), v(0.0, 7.0), v(600.0, 7.0), v(600.0, 0.0)];
        assert_eq!(point_goal_distance(&floor, v(100.0, 22.0), false), 15.0);
        assert_eq!(point_goal_distance(&floor, v(100.0, 3.0), false), 0.0);
    }
}
