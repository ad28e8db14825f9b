//! Where a tool may be placed: the placement point strictly inside the scene, and no piece of
//! the tool overlapping (or touching) any shape of the level at rest: objects, walls, goal
//! regions, container interiors and forbidden (grey) blocks. The same check serves the game,
//! the CLI and the model. It never steps the physics.

use crate::geom::{self, Shape, Vec2};
use crate::level::Level;
use crate::world::{static_scene_shapes, PlacedTool};
use serde::Serialize;

/// Why a placement is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlacementError {
    #[error("unknown tool '{tool}' (this level has {available})")]
    UnknownTool { tool: String, available: String },
    #[error("placement coordinate ({x}, {y}) is not a finite number")]
    NotFinite { x: f64, y: f64 },
    #[error("placement point ({x}, {y}) is outside the scene (0 < x < {width}, 0 < y < {height})")]
    OutOfBounds { x: f64, y: f64, width: f64, height: f64 },
    #[error("tool {tool} at ({x}, {y}) overlaps {what} '{name}'")]
    Overlap { tool: String, x: f64, y: f64, what: &'static str, name: String },
}

struct Obstacle {
    name: String,
    what: &'static str,
    shape: Shape,
    lo: Vec2,
    hi: Vec2,
}

/// The placement check of one level, with its obstacles precomputed.
pub struct PlacementChecker {
    dims: Vec2,
    tools: Vec<(String, Vec<Vec<Vec2>>)>,
    obstacles: Vec<Obstacle>,
}

impl PlacementChecker {
    pub fn new(level: &Level) -> PlacementChecker {
        let mut obstacles = Vec::new();
        for (name, shape) in static_scene_shapes(level) {
            let o = level.object(&name).expect("scene shapes come from level objects");
            let what = match (&o.shape, &shape) {
                (crate::level::ObjectShape::Goal { .. }, _) => "goal region",
                (crate::level::ObjectShape::Container { points, .. }, Shape::Polygon(p)) if p == points => {
                    "container interior"
                }
                _ => "object",
            };
            let (lo, hi) = shape.aabb();
            obstacles.push(Obstacle { name, what, shape, lo, hi });
        }
        for b in &level.blocks {
            let shape = Shape::Polygon(b.vertices.clone());
            let (lo, hi) = shape.aabb();
            obstacles.push(Obstacle { name: b.name.clone(), what: "forbidden region", shape, lo, hi });
        }
        PlacementChecker {
            dims: level.dims,
            tools: level.tools.iter().map(|t| (t.name.clone(), t.polys.clone())).collect(),
            obstacles,
        }
    }

    pub fn tool_names(&self) -> Vec<&str> {
        self.tools.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// Checks a placement; on success returns the tool in world coordinates.
    pub fn check(&self, tool: &str, x: f64, y: f64) -> Result<PlacedTool, PlacementError> {
        let Some((_, polys)) = self.tools.iter().find(|(n, _)| n == tool) else {
            return Err(PlacementError::UnknownTool {
                tool: tool.to_string(),
                available: self.tool_names().join(", "),
            });
        };
        if !x.is_finite() || !y.is_finite() {
            return Err(PlacementError::NotFinite { x, y });
        }
        if !(x > 0.0 && x < self.dims.x && y > 0.0 && y < self.dims.y) {
            return Err(PlacementError::OutOfBounds { x, y, width: self.dims.x, height: self.dims.y });
        }
        let at = Vec2::new(x, y);
        let placed = PlacedTool { polys: polys.iter().map(|p| p.iter().map(|&v| v + at).collect()).collect() };
        for piece in &placed.polys {
            let s = Shape::Polygon(piece.clone());
            let (lo, hi) = s.aabb();
            for o in &self.obstacles {
                if lo.x > o.hi.x || o.lo.x > hi.x || lo.y > o.hi.y || o.lo.y > hi.y {
                    continue;
                }
                if geom::overlaps(&s, &o.shape) {
                    return Err(PlacementError::Overlap {
                        tool: tool.to_string(),
                        x,
                        y,
                        what: o.what,
                        name: o.name.clone(),
                    });
                }
            }
        }
        Ok(placed)
    }
}

/// One-off check (builds the checker each time; keep a [`PlacementChecker`] for many).
pub fn check(level: &Level, tool: &str, x: f64, y: f64) -> Result<PlacedTool, PlacementError> {
    PlacementChecker::new(level).check(tool, x, y)
}
