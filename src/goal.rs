//! Goal conditions, evaluated the way the original engine evaluates them: its sensor
//! "begin"/"separate" events per pair of shapes after every physics step, a timer that holds
//! the level time of entry, and a win check once per 0.1 s tick.
//!
//! - SpecificInGoal: any overlap of one of the object's shapes with the region (re)starts the
//!   timer; a shape leaving resets it only if the object's centre is outside the region.
//! - ManyInGoal: the first listed object to enter starts the timer; any shape of an inside
//!   object leaving takes that object out; the timer resets when none is left.
//! - AnyInGoal: per object, like SpecificInGoal; the earliest entry counts.
//! - SpecificTouch: solid contact starts the timer, separation resets it.
//!
//! Level time is accumulated in f64 exactly as the original (`time += 0.1` per tick), so a
//! "held for 2 s" condition fires on the same tick as there, rounding included.

use crate::geom::{self, Shape};
use crate::level::{GoalCondition, Level};
use crate::world::World;

enum Kind {
    Specific { obj: usize, tin: f64 },
    Many { objs: Vec<usize>, inside: Vec<usize>, tin: f64 },
    Any { ins: Vec<(usize, f64)> },
    Touch { a: usize, tin: f64 },
}

/// One tracked shape pair: whether it overlapped after the last step.
struct Pair {
    obj: usize,
    shape: usize,
    other_shape: usize,
    was: bool,
}

pub struct GoalTracker {
    kind: Kind,
    /// The region object (In-goal conditions) or the touched object (SpecificTouch).
    target: usize,
    duration: f64,
    touch_distance: f64,
    pairs: Vec<Pair>,
    /// False when the condition names an object that is not in the world (e.g. PLACED
    /// without a placement): it can never hold.
    live: bool,
}

impl GoalTracker {
    pub fn new(level: &Level, world: &World, touch_distance: f64) -> GoalTracker {
        let idx = |n: &str| world.index_of(n);
        let g = &level.goal;
        let target = idx(g.goal());
        let mut live = target.is_some();
        let target = target.unwrap_or(0);
        let kind = match g {
            GoalCondition::SpecificInGoal { obj, .. } => match idx(obj) {
                Some(o) => Kind::Specific { obj: o, tin: 0.0 },
                None => {
                    live = false;
                    Kind::Specific { obj: 0, tin: 0.0 }
                }
            },
            GoalCondition::ManyInGoal { objlist, .. } => {
                Kind::Many { objs: objlist.iter().filter_map(|n| idx(n)).collect(), inside: vec![], tin: 0.0 }
            }
            GoalCondition::AnyInGoal { exclusions, .. } => {
                let _ = exclusions;
                Kind::Any { ins: vec![] }
            }
            GoalCondition::SpecificTouch { obj, .. } => match idx(obj) {
                Some(o) => Kind::Touch { a: o, tin: 0.0 },
                None => {
                    live = false;
                    Kind::Touch { a: 0, tin: 0.0 }
                }
            },
        };
        let objects: Vec<usize> = match (&kind, g) {
            (Kind::Specific { obj, .. }, _) => vec![*obj],
            (Kind::Many { objs, .. }, _) => objs.clone(),
            (Kind::Any { .. }, GoalCondition::AnyInGoal { exclusions, .. }) => world
                .dynamic_bodies()
                .iter()
                .copied()
                .filter(|&i| i != target && !exclusions.iter().any(|e| e == world.name(i)))
                .collect(),
            (Kind::Touch { a, .. }, _) => vec![*a],
            _ => vec![],
        };
        let mut pairs = Vec::new();
        if live {
            // Two static shapes never generate events in the original engine.
            let other_shapes = match kind {
                Kind::Touch { .. } => world.shapes(target).len(),
                _ => 1,
            };
            for o in objects {
                if !world.is_dynamic(o) && !world.is_dynamic(target) {
                    continue;
                }
                for shape in 0..world.shapes(o).len() {
                    for other_shape in 0..other_shapes {
                        pairs.push(Pair { obj: o, shape, other_shape, was: false });
                    }
                }
            }
        }
        GoalTracker { kind, target, duration: g.duration(), touch_distance, pairs, live }
    }

    /// Processes the begin/separate events of one physics step; `time` is the level time of
    /// the current tick.
    pub fn after_step(&mut self, world: &World, time: f64) {
        if !self.live {
            return;
        }
        let region = world.region(self.target);
        let target_shapes = if matches!(self.kind, Kind::Touch { .. }) { world.shapes(self.target) } else { vec![] };
        let mut cache: Option<(usize, Vec<Shape>)> = None;
        for p in 0..self.pairs.len() {
            let obj = self.pairs[p].obj;
            if cache.as_ref().map(|c| c.0) != Some(obj) {
                cache = Some((obj, world.shapes(obj)));
            }
            let shapes = &cache.as_ref().map(|c| &c.1).expect("cached above");
            let s = &shapes[self.pairs[p].shape];
            let now = match (&self.kind, &region) {
                (Kind::Touch { .. }, _) => {
                    geom::distance(s, &target_shapes[self.pairs[p].other_shape]) <= self.touch_distance
                }
                (_, Some(r)) => geom::overlaps(s, &Shape::Polygon(r.clone())),
                (_, None) => false,
            };
            let was = self.pairs[p].was;
            self.pairs[p].was = now;
            if now == was {
                continue;
            }
            let centre_inside = || {
                let pose = world.pose(obj);
                region.as_ref().is_some_and(|r| geom::polygon_contains(r, geom::Vec2::new(pose.x, pose.y)))
            };
            match &mut self.kind {
                Kind::Specific { tin, .. } => {
                    if now {
                        *tin = time;
                    } else if !centre_inside() {
                        *tin = 0.0;
                    }
                }
                Kind::Many { inside, tin, .. } => {
                    if now {
                        if !inside.contains(&obj) {
                            inside.push(obj);
                            if inside.len() == 1 {
                                *tin = time;
                            }
                        }
                    } else if let Some(k) = inside.iter().position(|&o| o == obj) {
                        inside.remove(k);
                        if inside.is_empty() {
                            *tin = 0.0;
                        }
                    }
                }
                Kind::Any { ins } => {
                    if now {
                        if !ins.iter().any(|(o, _)| *o == obj) {
                            ins.push((obj, time));
                        }
                    } else if !centre_inside() {
                        ins.retain(|(o, _)| *o != obj);
                    }
                }
                Kind::Touch { tin, .. } => *tin = if now { time } else { 0.0 },
            }
        }
    }

    /// The time of entry, if the condition's timer is running.
    fn entry_time(&self) -> Option<f64> {
        let t = match &self.kind {
            Kind::Specific { tin, .. } | Kind::Many { tin, .. } | Kind::Touch { tin, .. } => *tin,
            Kind::Any { ins } => ins.iter().map(|&(_, t)| t).fold(0.0, |m, t| if m == 0.0 || t < m { t } else { m }),
        };
        (t != 0.0).then_some(t)
    }

    /// Has the condition held long enough at level time `time`?
    pub fn is_won(&self, time: f64) -> bool {
        self.entry_time().is_some_and(|tin| (self.duration - (time - tin)).max(0.0) == 0.0)
    }

    /// Can the condition still be won by level time `last` (the final tick)? It cannot once
    /// too little time is left to hold for the duration: an entry from the next tick on, or the
    /// current one if the timer runs, would need more ticks than remain.
    pub fn can_still_win(&self, now: f64, tick: f64, last: f64) -> bool {
        if !self.live {
            return false;
        }
        let earliest = self.entry_time().unwrap_or(now + tick);
        (self.duration - (last - earliest)).max(0.0) == 0.0
    }

    /// Is the timer running (the condition holds now)?
    pub fn is_running(&self) -> bool {
        self.entry_time().is_some()
    }
}
