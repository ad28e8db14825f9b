//! The game as a player sees it: one level, at most one placed tool, advanced one 0.1 s tick
//! at a time by the caller (the page's animation loop), with a description of everything a
//! renderer needs. The same [`PlacementChecker`] and [`Simulation`] as the CLI and the model,
//! so what the page shows is what `vtools run` computes.
//!
//! Render convention: every object has a pose (x, y, angle) and shapes relative to it; static
//! objects have pose (0, 0, 0), so their shapes are in world coordinates. Dynamic bodies
//! (the placed tool last) are numbered in the order of [`Game::frame`].

use crate::catalog::{self, CatalogError};
use crate::geom::{Shape, Vec2};
use crate::level::{GoalCondition, Level, LevelError, ObjectShape};
use crate::placement::{PlacementChecker, PlacementError};
use crate::simulate::{self, Action, Outcome, Simulation, Status};
use crate::world::{PhysicsConfig, World};
use serde::Serialize;

/// Why a game could not be made or driven.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GameError {
    #[error(transparent)]
    Catalog(#[from] CatalogError),
    #[error(transparent)]
    Level(#[from] LevelError),
    #[error("a tool is already placed in this level; reset it before placing another")]
    AlreadyPlaced,
}

/// A shape relative to its object's pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ShapeDesc {
    Polygon { points: Vec<[f64; 2]> },
    Circle { center: [f64; 2], radius: f64 },
}

/// One level object (or the placed tool) as drawn.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectDesc {
    pub name: String,
    /// `poly`, `ball`, `compound`, `container`, `goal` or `tool` (the placed tool).
    pub kind: &'static str,
    /// Fill of the solid shapes (container walls included); `None` draws nothing.
    pub color: Option<String>,
    /// Fill of the goal region (a Goal, or a container's interior), when it has one.
    pub region_color: Option<String>,
    pub dynamic: bool,
    /// Index into [`Game::frame`] for dynamic objects.
    pub body: Option<usize>,
    /// Named by the goal condition as an object to bring to the goal (or to touch it).
    pub target: bool,
    /// The pose at rest: (x, y, angle).
    pub pose: [f64; 3],
    pub shapes: Vec<ShapeDesc>,
    /// The goal region relative to the pose (Goal objects and containers).
    pub region: Option<Vec<[f64; 2]>>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlockDesc {
    pub name: String,
    pub color: String,
    pub points: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ToolDesc {
    pub name: String,
    /// Convex polygons relative to the placement point.
    pub polys: Vec<Vec<[f64; 2]>>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoalDesc {
    /// `SpecificInGoal`, `ManyInGoal`, `AnyInGoal` or `SpecificTouch`.
    pub kind: &'static str,
    pub goal: String,
    pub objects: Vec<String>,
    pub duration: f64,
}

/// Everything the page draws, in world coordinates (px, y up, origin bottom-left).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneDesc {
    pub id: String,
    pub width: f64,
    pub height: f64,
    pub background: String,
    /// In drawing order (file order, the placed tool last).
    pub objects: Vec<ObjectDesc>,
    pub blocks: Vec<BlockDesc>,
    pub tools: Vec<ToolDesc>,
    pub goal: GoalDesc,
    pub success_text: String,
    /// Number of dynamic bodies: [`Game::frame`] has 3 numbers per body.
    pub bodies: usize,
}

/// The answer of the placement check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckResult {
    pub valid: bool,
    /// The checker's message when refused.
    pub reason: Option<String>,
    /// What the tool would overlap: `object`, `goal region`, `container interior`,
    /// `forbidden region`; or `outside` / `unknown tool` / `not finite`.
    pub what: Option<String>,
}

impl CheckResult {
    fn from(r: Result<(), PlacementError>) -> CheckResult {
        match r {
            Ok(()) => CheckResult { valid: true, reason: None, what: None },
            Err(e) => {
                let what = match &e {
                    PlacementError::Overlap { what, .. } => what.to_string(),
                    PlacementError::OutOfBounds { .. } => "outside".into(),
                    PlacementError::UnknownTool { .. } => "unknown tool".into(),
                    PlacementError::NotFinite { .. } => "not finite".into(),
                };
                CheckResult { valid: false, reason: Some(e.to_string()), what: Some(what) }
            }
        }
    }
}

/// Where a game is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// At rest, waiting for a placement.
    Idle,
    Running,
    Solved,
    /// The run ended (horizon, or everything at rest) without the goal.
    Failed,
}

/// What a tick did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TickStatus {
    pub phase: Phase,
    /// Level time of the run (s).
    pub time: f64,
    pub ticks: u32,
}

/// One level being played.
pub struct Game {
    level: Level,
    checker: PlacementChecker,
    cfg: PhysicsConfig,
    sim: Simulation,
    placed: Option<Action>,
    /// Poses after every physics step of the last tick: steps_per_tick x bodies x 3.
    steps: Vec<f32>,
}

fn pt(v: Vec2) -> [f64; 2] {
    [v.x, v.y]
}

fn shape_desc(s: &Shape, origin: Vec2) -> ShapeDesc {
    match s {
        Shape::Polygon(p) => ShapeDesc::Polygon { points: p.iter().map(|&v| pt(v - origin)).collect() },
        Shape::Circle { center, radius } => ShapeDesc::Circle { center: pt(*center - origin), radius: *radius },
    }
}

fn push_poses(world: &World, out: &mut Vec<f32>) {
    for &i in world.dynamic_bodies() {
        let p = world.pose(i);
        out.extend_from_slice(&[p.x as f32, p.y as f32, p.angle as f32]);
    }
}

impl Game {
    /// A built-in level by id (see `vtools levels`).
    pub fn from_id(id: &str, cfg: &PhysicsConfig) -> Result<Game, GameError> {
        Ok(Game::new(catalog::load(id)?, cfg))
    }

    /// A level file's text; `file` names it in error messages.
    pub fn from_json(file: &str, json: &str, cfg: &PhysicsConfig) -> Result<Game, GameError> {
        Ok(Game::new(Level::from_json(file, json)?, cfg))
    }

    pub fn new(level: Level, cfg: &PhysicsConfig) -> Game {
        let checker = PlacementChecker::new(&level);
        let sim = Simulation::new(&level, None, cfg, None);
        Game { level, checker, cfg: cfg.clone(), sim, placed: None, steps: Vec::new() }
    }

    pub fn level(&self) -> &Level {
        &self.level
    }

    pub fn placed(&self) -> Option<&Action> {
        self.placed.as_ref()
    }

    /// The placement check the simulation uses.
    pub fn check(&self, tool: &str, x: f64, y: f64) -> CheckResult {
        CheckResult::from(self.checker.check(tool, x, y).map(|_| ()))
    }

    /// Places a tool and starts the run. A refused placement is an ordinary answer (nothing
    /// changes); placing twice without [`Self::reset`] is an error.
    pub fn place(&mut self, tool: &str, x: f64, y: f64) -> Result<CheckResult, GameError> {
        if self.placed.is_some() {
            return Err(GameError::AlreadyPlaced);
        }
        let action = Action::new(tool, x, y);
        match simulate::start(&self.checker, &self.level, Some(&action), &self.cfg, None) {
            Ok(sim) => {
                self.sim = sim;
                self.placed = Some(action);
                self.steps.clear();
                Ok(CheckResult::from(Ok(())))
            }
            Err(e) => Ok(CheckResult::from(Err(e))),
        }
    }

    /// Back to the level at rest, no tool placed.
    pub fn reset(&mut self) {
        self.sim = Simulation::new(&self.level, None, &self.cfg, None);
        self.placed = None;
        self.steps.clear();
    }

    pub fn phase(&self) -> Phase {
        if self.placed.is_none() {
            return Phase::Idle;
        }
        match self.sim.outcome().status {
            _ if !self.sim.is_finished() => Phase::Running,
            Status::Solved => Phase::Solved,
            _ => Phase::Failed,
        }
    }

    fn status(&self) -> TickStatus {
        TickStatus { phase: self.phase(), time: self.sim.time(), ticks: self.sim.ticks() }
    }

    /// Advances the run by one tick (0.1 s of level time); nothing happens before a placement
    /// or after the end.
    pub fn tick(&mut self) -> TickStatus {
        if self.phase() == Phase::Running {
            let steps = &mut self.steps;
            steps.clear();
            self.sim.tick_with(|w| push_poses(w, steps));
        }
        self.status()
    }

    /// Runs to the end and returns the outcome (e.g. when the player resets mid-run, the
    /// placement's outcome is still recorded). Before a placement: the no-tool outcome.
    pub fn finish(&mut self) -> Outcome {
        if self.placed.is_none() {
            return Simulation::new(&self.level, None, &self.cfg, None).run();
        }
        while self.phase() == Phase::Running {
            self.sim.tick();
        }
        self.sim.outcome()
    }

    /// x, y, angle of every dynamic body now (the placed tool last).
    pub fn frame(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.sim.world().dynamic_bodies().len() * 3);
        push_poses(self.sim.world(), &mut out);
        out
    }

    /// The poses after each physics step of the last tick (for drawing between ticks):
    /// `steps_per_tick` frames of [`Self::frame`]'s layout, or nothing before the first tick.
    pub fn step_frames(&self) -> &[f32] {
        &self.steps
    }

    pub fn steps_per_tick(&self) -> u32 {
        self.cfg.steps_per_tick
    }

    pub fn tick_seconds(&self) -> f64 {
        self.cfg.tick_s
    }

    /// The scene as drawn now: the level's objects, blocks and tools, and the placed tool.
    pub fn scene(&self) -> SceneDesc {
        let lv = &self.level;
        let world = self.sim.world();
        let targets = lv.goal.target_objects();
        let dynamic = world.dynamic_bodies();
        let mut objects = Vec::with_capacity(world.len());
        for i in 0..world.len() {
            let name = world.name(i).to_string();
            let body = dynamic.iter().position(|&d| d == i);
            let pose = world.pose(i);
            // Body-local shapes: the world shapes at the current pose, moved back to the origin
            // and unrotated (static objects keep world coordinates).
            let (origin, angle) = match body {
                Some(_) => (Vec2::new(pose.x, pose.y), pose.angle),
                None => (Vec2::ZERO, 0.0),
            };
            let local = |s: &Shape| shape_desc(&s.translated(-origin).transformed(Vec2::ZERO, -angle), Vec2::ZERO);
            let shapes = world.shapes(i).iter().map(local).collect();
            let region = world.region(i).map(|r| match local(&Shape::Polygon(r)) {
                ShapeDesc::Polygon { points } => points,
                ShapeDesc::Circle { .. } => vec![],
            });
            // Colours as the level names them; an object without one takes the level's default,
            // except that moving objects default to blue (black means fixed to players).
            let default = if body.is_some() { "blue".to_string() } else { lv.defaults.color.clone() };
            let (kind, color, region_color) = match lv.object(&name) {
                None => ("tool", Some("blue".to_string()), None),
                Some(o) => {
                    let fill = o.color.clone();
                    match &o.shape {
                        ObjectShape::Poly { .. } => ("poly", fill.or(Some(default)), None),
                        ObjectShape::Ball { .. } => ("ball", fill.or(Some(default)), None),
                        ObjectShape::Compound { .. } => ("compound", fill.or(Some(default)), None),
                        ObjectShape::Goal { .. } => ("goal", None, fill),
                        ObjectShape::Container { inner_color, outer_color, .. } => {
                            // The authors' viewer draws the walls in the outer colour.
                            ("container", outer_color.clone().or(fill).or(Some(default)), inner_color.clone())
                        }
                    }
                }
            };
            objects.push(ObjectDesc {
                target: targets.contains(&name),
                name,
                kind,
                color,
                region_color,
                dynamic: body.is_some(),
                body,
                pose: match body {
                    Some(_) => [pose.x, pose.y, pose.angle],
                    None => [0.0, 0.0, 0.0],
                },
                shapes,
                region,
            });
        }
        let goal = &lv.goal;
        SceneDesc {
            id: lv.id.clone(),
            width: lv.dims.x,
            height: lv.dims.y,
            background: lv.defaults.bk_color.clone(),
            objects,
            blocks: lv
                .blocks
                .iter()
                .map(|b| BlockDesc {
                    name: b.name.clone(),
                    color: b.color.clone().unwrap_or_else(|| "grey".into()),
                    points: b.vertices.iter().map(|&v| pt(v)).collect(),
                })
                .collect(),
            tools: lv
                .tools
                .iter()
                .map(|t| ToolDesc {
                    name: t.name.clone(),
                    polys: t.polys.iter().map(|p| p.iter().map(|&v| pt(v)).collect()).collect(),
                })
                .collect(),
            goal: GoalDesc {
                kind: match goal {
                    GoalCondition::SpecificInGoal { .. } => "SpecificInGoal",
                    GoalCondition::ManyInGoal { .. } => "ManyInGoal",
                    GoalCondition::AnyInGoal { .. } => "AnyInGoal",
                    GoalCondition::SpecificTouch { .. } => "SpecificTouch",
                },
                goal: goal.goal().to_string(),
                objects: goal.target_objects(),
                duration: goal.duration(),
            },
            success_text: lv.success_text.clone(),
            bodies: dynamic.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn game(id: &str) -> Game {
        Game::from_id(id, &PhysicsConfig::default()).unwrap()
    }

    /// Moves every shape of `o` by the pose in `frame` (as the page draws it).
    fn drawn(o: &ObjectDesc, frame: &[f32]) -> Vec<ShapeDesc> {
        let (x, y, a) = match o.body {
            Some(b) => (frame[3 * b] as f64, frame[3 * b + 1] as f64, frame[3 * b + 2] as f64),
            None => (0.0, 0.0, 0.0),
        };
        let (s, c) = (a.sin(), a.cos());
        let t = |p: &[f64; 2]| [p[0] * c - p[1] * s + x, p[0] * s + p[1] * c + y];
        o.shapes
            .iter()
            .map(|sh| match sh {
                ShapeDesc::Polygon { points } => ShapeDesc::Polygon { points: points.iter().map(t).collect() },
                ShapeDesc::Circle { center, radius } => ShapeDesc::Circle { center: t(center), radius: *radius },
            })
            .collect()
    }

    fn close(a: &[ShapeDesc], b: &[ShapeDesc], tol: f64) -> bool {
        let near = |p: &[f64; 2], q: &[f64; 2]| (p[0] - q[0]).abs() < tol && (p[1] - q[1]).abs() < tol;
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| match (x, y) {
                (ShapeDesc::Polygon { points: p }, ShapeDesc::Polygon { points: q }) => {
                    p.len() == q.len() && p.iter().zip(q).all(|(u, v)| near(u, v))
                }
                (ShapeDesc::Circle { center: c, radius: r }, ShapeDesc::Circle { center: d, radius: s }) => {
                    near(c, d) && (r - s).abs() < tol
                }
                _ => false,
            })
    }

    #[test]
    fn the_game_reaches_the_same_outcome_as_simulate() {
        let cfg = PhysicsConfig::default();
        for (id, tool, x, y) in
            [("Basic", "obj1", 90.0, 400.0), ("Basic", "obj3", 500.0, 500.0), ("Catapult", "obj2", 100.0, 500.0)]
        {
            let lv = catalog::load(id).unwrap();
            let expected = simulate::simulate(&lv, Some(&Action::new(tool, x, y)), &cfg);
            let mut g = game(id);
            assert!(g.place(tool, x, y).unwrap().valid, "{id} {tool} {x} {y}");
            let mut last = g.tick();
            while last.phase == Phase::Running {
                assert_eq!(g.step_frames().len(), 11 * g.scene().bodies * 3);
                last = g.tick();
            }
            assert_eq!(last.phase == Phase::Solved, expected.status.is_solved(), "{id} {tool} {x} {y}");
            assert_eq!(g.finish(), expected);
        }
    }

    #[test]
    fn drawn_shapes_follow_the_world_while_it_moves() {
        // A tool dropped onto Basic's ball tumbles: the page's transform of the local shapes
        // must land on the world's own shapes at every tick.
        let mut g = game("Basic");
        assert!(g.place("obj1", 90.0, 400.0).unwrap().valid);
        let scene = g.scene();
        assert_eq!(scene.objects.last().map(|o| (o.kind, o.body)), Some(("tool", Some(scene.bodies - 1))));
        let mut rotated = false;
        for _ in 0..40 {
            g.tick();
            let frame = g.frame();
            for (i, o) in scene.objects.iter().enumerate() {
                let world: Vec<ShapeDesc> = g.sim.world().shapes(i).iter().map(|s| shape_desc(s, Vec2::ZERO)).collect();
                assert!(close(&drawn(o, &frame), &world, 0.05), "{} at tick {}", o.name, g.sim.ticks());
                rotated |= o.body.is_some_and(|b| frame[3 * b + 2].abs() > 0.1);
            }
        }
        assert!(rotated, "the test should exercise rotation");
    }

    #[test]
    fn the_intro_level_needs_its_obvious_placement() {
        // The instructions say: put a tool on the ramp and it slides into the ball.
        let mut g = game("Intro");
        assert_eq!(g.finish().status, Status::NotSolved, "the ball must not reach the goal by itself");
        for tool in ["obj1", "obj2", "obj3"] {
            g.reset();
            assert!(g.place(tool, 60.0, 540.0).unwrap().valid);
            assert_eq!(g.finish().status, Status::Solved, "{tool} dropped on the ramp");
        }
        g.reset();
        assert!(g.place("obj3", 450.0, 300.0).unwrap().valid);
        assert_eq!(g.finish().status, Status::NotSolved, "a tool that misses the ball does nothing");
    }

    #[test]
    fn reset_restores_the_level_and_refusals_change_nothing() {
        let mut g = game("Basic");
        let rest = g.frame();
        let refused = g.place("obj1", 150.0, 100.0).unwrap(); // inside the table
        assert!(!refused.valid);
        assert_eq!(refused.what.as_deref(), Some("object"));
        assert_eq!(g.phase(), Phase::Idle);
        assert_eq!(g.check("obj1", 150.0, 100.0), refused);
        assert_eq!(g.check("obj9", 300.0, 500.0).what.as_deref(), Some("unknown tool"));
        assert_eq!(g.check("obj1", f64::NAN, 500.0).what.as_deref(), Some("not finite"));
        assert!(g.place("obj1", 90.0, 400.0).unwrap().valid);
        assert_eq!(g.place("obj1", 90.0, 500.0), Err(GameError::AlreadyPlaced));
        for _ in 0..5 {
            g.tick();
        }
        assert_ne!(g.frame()[..rest.len()], rest[..]);
        g.reset();
        assert_eq!(g.phase(), Phase::Idle);
        assert_eq!(g.frame(), rest);
        assert_eq!(g.scene().bodies * 3, rest.len());
        assert_eq!(g.tick().phase, Phase::Idle);
    }

    #[test]
    fn scene_describes_colours_regions_and_tools() {
        let s = game("Basic").scene();
        let ball = s.objects.iter().find(|o| o.name == "Ball").unwrap();
        assert_eq!((ball.kind, ball.color.as_deref(), ball.dynamic, ball.target), ("ball", Some("red"), true, true));
        let goal = s.objects.iter().find(|o| o.name == "Goal").unwrap();
        assert_eq!(
            (goal.kind, goal.color.as_deref(), goal.region_color.as_deref()),
            ("container", Some("black"), Some("green"))
        );
        assert!(goal.region.is_some() && !goal.dynamic);
        assert_eq!(s.tools.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), ["obj1", "obj2", "obj3"]);
        let blocks = game("Chaining").scene().blocks;
        assert!(!blocks.is_empty() && blocks.iter().all(|b| b.color == "grey" && b.points.len() >= 3));
        assert!(Game::from_json("bad.json", "{", &PhysicsConfig::default()).is_err());
        // Falling_v2's goal container moves and names no colour: drawn as movable.
        let s = game("Falling_v2").scene();
        let goal = s.objects.iter().find(|o| o.name == "Goal").unwrap();
        assert_eq!((goal.dynamic, goal.color.as_deref()), (true, Some("blue")));
    }
}
