//! Where placements are proposed before anything is learnt.
//!
//! The object-based prior (paper): pick a movable (blue or red) object uniformly, x uniform
//! over its x-extent widened by a margin on the left and one on the right, y either from
//! N(object centre y, sd) truncated to the scene or uniform above or below the object
//! ([`PriorY`]), so tools land above or below the objects that can be moved.
//! Placements that collide are resampled. The uniform sampler (the `no-prior` and `guessing`
//! models) draws x and y uniformly over the scene instead.
//!
//! All draws come from the caller's ChaCha8 stream through integer-exact or libm-based
//! arithmetic, so native and wasm builds propose the same placements.

use super::AgentError;
use crate::geom::{self, Vec2};
use crate::level::Level;
use crate::noise::std_normal;
use crate::placement::PlacementChecker;
use crate::world::{PhysicsConfig, World};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A uniform index in 0..n (n > 0), the same on 32- and 64-bit targets.
pub fn index(rng: &mut ChaCha8Rng, n: usize) -> usize {
    ((rng.random::<f64>() * n as f64) as usize).min(n - 1)
}

/// Uniform in [lo, hi).
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// A movable object's extent at rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Extent {
    pub name: String,
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
    /// Body position (the ball centre / area centroid).
    pub x_centre: f64,
    pub y_centre: f64,
    /// Its solid shapes (world coordinates, at rest).
    pub shapes: Vec<geom::Shape>,
}

/// How the prior chooses the object a sample is drawn near.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectWeight {
    /// Every movable object alike.
    #[default]
    Uniform,
    /// In proportion to its width (x-extent): a long plank draws more samples than a ball.
    Width,
    /// In proportion to its area.
    Area,
}

/// How the prior places y relative to the chosen object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorY {
    /// N(object centre y, `prior_y_sd`) truncated to the scene.
    Gaussian,
    /// Above or below the object with equal probability, uniform between the object and the
    /// scene's top (or bottom).
    AboveBelow,
    /// Above or below the object with equal probability, at a half-normal distance
    /// |N(0, `prior_y_sd`)| from its top (or bottom) edge, truncated to the scene: tools land
    /// close to the objects, in narrow gaps under them as often as in the open space above.
    Edge,
    /// `gaussian` or `above_below`, with equal probability per draw.
    Mixed,
    /// N(object centre y, `prior_y_sd`), not truncated; a tool that would collide with the
    /// object is moved just under it, and one reaching out of the scene is moved back in,
    /// `prior_clearance` px clear of the object, the floor or the ceiling (heights counted
    /// as the tool's half-height either side of its point). The tails land flush on the floor
    /// and under the ceiling: the whole-number heights of the authors' prior samples.
    Below,
}

/// With `PriorY::Below`, which drawn points go just under their object.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorUnder {
    /// Every point whose tool would overlap the object.
    #[default]
    Overlap,
    /// Only a point whose tool's bounding box holds the object's centre (in x, widened by
    /// [`Prior::under_reach`]); a tool that merely overlaps the object stays where it was drawn
    /// (and is resampled when invalid). Thin tools and wide, thin objects then rarely end up
    /// underneath.
    Centre,
    /// Only an overlapping point below the object's centre; one above it stays (and is
    /// resampled): half the draws that would overlap go under.
    BelowCentre,
    /// Only an overlapping point below the object's bottom edge (only the tool's upper part
    /// overlaps); the rest stay (and are resampled): a thin tool across an object's middle
    /// is not moved under it.
    BelowBottom,
}

/// The object-based prior of one level.
#[derive(Clone, Debug)]
pub struct Prior {
    pub objects: Vec<Extent>,
    pub width: f64,
    pub height: f64,
    /// Widening of the x-extent on the left; `x_margin_right` on the right.
    pub x_margin: f64,
    pub x_margin_right: f64,
    pub y: PriorY,
    pub y_sd: f64,
    /// A colliding point drawn above (below) an object slides up (down) in steps of this
    /// many px until it is valid or leaves the scene, before it is resampled (0: resampled
    /// at once). Tools then settle just clear of what they hit: in a pit under a bridge,
    /// under a blocker, on a floor.
    pub slide_step: f64,
    /// With `clearance` > 0 a drawn point is moved so the tool lies wholly on its side of
    /// the object (below its bottom or above its top) and inside the scene, `clearance` px
    /// clear of both: samples that would overlap their object land flush against it, in a
    /// pit under a bridge, under a blocker, on the floor. 0 leaves points as drawn.
    pub clearance: f64,
    /// Each tool's bounding box (lo, hi) relative to its placement point, by name.
    pub tools: Vec<(String, (Vec2, Vec2))>,
    /// Each tool's shapes relative to its placement point, in the order of `tools`.
    pub tool_shapes: Vec<Vec<geom::Shape>>,
    /// Points drawn near one chosen object before another object is chosen (1: a new object
    /// for every draw). With more, every object whose surroundings admit the tool gets its
    /// share of valid samples, however small the valid part of its surroundings: a ball
    /// beside a forbidden region is proposed as often as one in the open.
    pub object_tries: usize,
    /// With `x_tail_sd` > 0, a draw that falls in a margin beyond the object's x-extent is
    /// replaced by the edge minus (plus) |N(0, x_tail_sd)|: a Gaussian tail instead of a flat
    /// margin.
    pub x_tail_sd: f64,
    /// Cumulative selection weights of the objects (last = 1).
    pub object_cdf: Vec<f64>,
    /// With `PriorY::Below`: a point drawn above the scene is rejected (resampled) instead of
    /// being moved under the ceiling; a point inside the scene whose tool reaches out of it is
    /// still moved back in.
    pub reject_above: bool,
    /// With `PriorY::Below`: which points go under their object (see [`PriorUnder`]).
    pub under: PriorUnder,
    /// With `PriorUnder::Centre`: how far from the object's centre, in half-widths of the tool's
    /// bounding box, the tool's middle may be (1: the box holds the centre).
    pub under_reach: f64,
    /// With `PriorY::Below`: a tool reaching above the scene's top stays where it was drawn (and
    /// is resampled) instead of being moved back under the ceiling.
    pub reject_top: bool,
}

impl Prior {
    /// The movable objects of `level` as they are before anything moves.
    pub fn new(
        level: &Level,
        physics: &PhysicsConfig,
        x_margin: f64,
        y: PriorY,
        y_sd: f64,
    ) -> Result<Prior, AgentError> {
        let world = World::new(level, None, physics, None);
        let mut objects = Vec::new();
        for &i in world.dynamic_bodies() {
            let shapes = world.shapes(i);
            if shapes.is_empty() {
                continue;
            }
            let corners: Vec<Vec2> = shapes.iter().flat_map(|s| <[Vec2; 2]>::from(s.aabb())).collect();
            let (lo, hi) = geom::points_aabb(&corners);
            let pose = world.pose(i);
            objects.push(Extent {
                name: world.name(i).to_string(),
                x_min: lo.x,
                x_max: hi.x,
                y_min: lo.y,
                y_max: hi.y,
                x_centre: pose.x,
                y_centre: pose.y,
                shapes,
            });
        }
        if objects.is_empty() {
            return Err(AgentError::NoMovableObject { level: level.id.clone() });
        }
        let tools = level.tools.iter().map(|t| (t.name.clone(), geom::points_aabb(t.polys.iter().flatten()))).collect();
        let tool_shapes =
            level.tools.iter().map(|t| t.polys.iter().map(|p| geom::Shape::Polygon(p.clone())).collect()).collect();
        Ok(Prior {
            objects,
            width: level.dims.x,
            height: level.dims.y,
            x_margin,
            x_margin_right: x_margin,
            y,
            y_sd,
            slide_step: 0.0,
            clearance: 0.0,
            tools,
            tool_shapes,
            x_tail_sd: 0.0,
            object_tries: 1,
            reject_above: false,
            object_cdf: Vec::new(),
            under: PriorUnder::Overlap,
            under_reach: 1.0,
            reject_top: false,
        })
    }

    /// The same prior choosing objects with the given weights (see [`ObjectWeight`]).
    pub fn with_object_weight(mut self, weight: ObjectWeight) -> Prior {
        let w: Vec<f64> = match weight {
            // Uniform draws keep `index`, bit for bit.
            ObjectWeight::Uniform => {
                self.object_cdf.clear();
                return self;
            }
            ObjectWeight::Width => self.objects.iter().map(|o| (o.x_max - o.x_min).max(1e-9)).collect(),
            ObjectWeight::Area => {
                self.objects.iter().map(|o| o.shapes.iter().map(geom::Shape::area).sum::<f64>().max(1e-9)).collect()
            }
        };
        let total: f64 = w.iter().sum();
        let mut acc = 0.0;
        self.object_cdf = w
            .iter()
            .map(|v| {
                acc += v / total;
                acc
            })
            .collect();
        self
    }

    /// An object index drawn with the selection weights.
    pub fn pick_object(&self, rng: &mut ChaCha8Rng) -> usize {
        if self.object_cdf.is_empty() {
            return index(rng, self.objects.len());
        }
        let u = rng.random::<f64>();
        self.object_cdf.iter().position(|&c| u < c).unwrap_or(self.objects.len() - 1)
    }

    /// The same prior with points above the scene rejected (see [`Prior::reject_above`]).
    pub fn with_reject_above(mut self, reject: bool) -> Prior {
        self.reject_above = reject;
        self
    }

    /// The same prior with tools reaching above the scene resampled (see [`Prior::reject_top`]).
    pub fn with_reject_top(mut self, reject: bool) -> Prior {
        self.reject_top = reject;
        self
    }

    /// The same prior with another rule for which points go under their object.
    pub fn with_under(mut self, under: PriorUnder, reach: f64) -> Prior {
        self.under = under;
        self.under_reach = reach;
        self
    }

    /// The same prior drawing up to `tries` points near each chosen object (see
    /// [`Prior::object_tries`]).
    pub fn with_object_tries(mut self, tries: usize) -> Prior {
        self.object_tries = tries.max(1);
        self
    }

    /// The same prior with Gaussian tails beyond the object's x-extent (see [`Prior::x_tail_sd`]).
    pub fn with_x_tail(mut self, sd: f64) -> Prior {
        self.x_tail_sd = sd;
        self
    }

    /// The same prior with a clearance (see [`Prior::clearance`]).
    pub fn with_clearance(mut self, clearance: f64) -> Prior {
        self.clearance = clearance;
        self
    }

    /// The same prior with another widening on the objects' right.
    pub fn with_right_margin(mut self, margin: f64) -> Prior {
        self.x_margin_right = margin;
        self
    }

    /// The same prior with sliding (see [`Prior::slide_step`]).
    pub fn with_slide(mut self, step: f64) -> Prior {
        self.slide_step = step;
        self
    }

    /// One candidate point (not yet checked for validity).
    pub fn sample_point(&self, rng: &mut ChaCha8Rng) -> (f64, f64) {
        let (x, y, _) = self.sample_point_side(rng);
        (x, y)
    }

    /// One candidate point and the side of its object it was drawn on: 1 above, -1 below,
    /// 0 neither (`gaussian`).
    pub fn sample_point_side(&self, rng: &mut ChaCha8Rng) -> (f64, f64, f64) {
        let (x, y, side, _) = self.sample_point_object(rng);
        (x, y, side)
    }

    /// [`Self::sample_point_side`] and the index of the object drawn.
    fn sample_point_object(&self, rng: &mut ChaCha8Rng) -> (f64, f64, f64, usize) {
        let oi = self.pick_object(rng);
        let (x, y, side) = self.sample_point_near(rng, oi);
        (x, y, side, oi)
    }

    /// A candidate point near object `oi` and the side it was drawn on (see
    /// [`Self::sample_point_side`]).
    fn sample_point_near(&self, rng: &mut ChaCha8Rng, oi: usize) -> (f64, f64, f64) {
        let o = &self.objects[oi];
        let mut x = uniform(rng, o.x_min - self.x_margin, o.x_max + self.x_margin_right);
        if self.x_tail_sd > 0.0 && (x < o.x_min || x > o.x_max) {
            let d = libm::fabs(self.x_tail_sd * std_normal(rng));
            x = if x < o.x_min { o.x_min - d } else { o.x_max + d };
        }
        let x = x.clamp(0.0, self.width);
        let mode = match self.y {
            PriorY::Mixed if rng.random::<f64>() < 0.5 => PriorY::Gaussian,
            PriorY::Mixed => PriorY::AboveBelow,
            m => m,
        };
        let (y, side) = match mode {
            // Not truncated: `clear` moves the tails into the scene.
            PriorY::Below => (o.y_centre + self.y_sd * std_normal(rng), 0.0),
            // Truncated to the scene by rejection; the scene is 3 sd tall, so this rarely loops.
            PriorY::Gaussian => {
                let y = self.within_height(rng, |r| o.y_centre + self.y_sd * std_normal(r));
                (y.unwrap_or_else(|| uniform(rng, 0.0, self.height)), 0.0)
            }
            // `Mixed` was resolved to one of the two rules above.
            PriorY::AboveBelow | PriorY::Edge | PriorY::Mixed => {
                let (below, above) = (o.y_min.clamp(0.0, self.height), o.y_max.clamp(0.0, self.height));
                let up = (rng.random::<f64>() < 0.5 && above < self.height) || below <= 0.0;
                let edge = match mode {
                    PriorY::Edge => self.within_height(rng, |r| {
                        let d = libm::fabs(self.y_sd * std_normal(r));
                        if up {
                            above + d
                        } else {
                            below - d
                        }
                    }),
                    _ => None,
                };
                let y =
                    edge.unwrap_or_else(
                        || if up { uniform(rng, above, self.height) } else { uniform(rng, 0.0, below) },
                    );
                (y, if up { 1.0 } else { -1.0 })
            }
        };
        (x, y, side)
    }

    /// Moves (x, y) so that `tool` clears object `oi` on `side` (0: the side of its centre
    /// the point is on) and stays inside the scene, by `clearance` px.
    fn clear(&self, tool: &str, oi: usize, side: f64, x: f64, y: f64) -> (f64, f64) {
        let Some(ti) = self.tools.iter().position(|(n, _)| n == tool) else { return (x, y) };
        let (lo, hi) = self.tools[ti].1;
        let (c, o) = (self.clearance, &self.objects[oi]);
        if self.y == PriorY::Below {
            // A tool that would collide with its object goes just under it; then into the
            // scene. Heights are the tool's half-height either side of its point (the authors'
            // whole-number heights under objects and on floors fit that, not the tool's box);
            // x is left as drawn (a tool through a side wall is resampled).
            let half = (hi.y - lo.y) / 2.0;
            let overlaps = || {
                let at = Vec2::new(x, y);
                self.tool_shapes[ti].iter().any(|t| o.shapes.iter().any(|s| geom::overlaps(&t.translated(at), s)))
            };
            let hits = match self.under {
                PriorUnder::Overlap => overlaps(),
                PriorUnder::BelowCentre => y < o.y_centre && overlaps(),
                PriorUnder::BelowBottom => y < o.y_min && overlaps(),
                PriorUnder::Centre => {
                    let reach = self.under_reach * (hi.x - lo.x) / 2.0;
                    let mid = x + (lo.x + hi.x) / 2.0;
                    libm::fabs(o.x_centre - mid) <= reach && (y + lo.y..=y + hi.y).contains(&o.y_centre)
                }
            };
            let y = if hits { o.y_min - c - half } else { y };
            let (bottom, top) = (c + half, self.height - c - half);
            let top = if self.reject_top { f64::INFINITY } else { top };
            return (x, if bottom <= top { y.clamp(bottom, top) } else { y });
        }
        let below = if side == 0.0 { y < o.y_centre } else { side < 0.0 };
        let y = if below { y.min(o.y_min - c - hi.y) } else { y.max(o.y_max + c - lo.y) };
        let clamp = |v: f64, lo: f64, hi: f64| if lo <= hi { v.clamp(lo, hi) } else { v };
        (clamp(x, c - lo.x, self.width - c - hi.x), clamp(y, c - lo.y, self.height - c - hi.y))
    }

    /// The first of at most 64 draws that falls strictly inside the scene's height.
    fn within_height(&self, rng: &mut ChaCha8Rng, mut draw: impl FnMut(&mut ChaCha8Rng) -> f64) -> Option<f64> {
        (0..64).map(|_| draw(rng)).find(|&v| v > 0.0 && v < self.height)
    }

    /// One point, slid away from its object while it collides (with `slide_step`), if that
    /// makes it a valid placement of `tool`.
    fn place(&self, rng: &mut ChaCha8Rng, checker: &PlacementChecker, tool: &str, oi: usize) -> Option<(f64, f64)> {
        let (x, y, side) = self.sample_point_near(rng, oi);
        if self.reject_above && self.y == PriorY::Below && y > self.height {
            return None;
        }
        let moved = self.clearance > 0.0 || self.y == PriorY::Below;
        let (x, mut y) = if moved { self.clear(tool, oi, side, x, y) } else { (x, y) };
        let step = if self.slide_step > 0.0 { side * self.slide_step } else { 0.0 };
        loop {
            if checker.check(tool, x, y).is_ok() {
                return Some((x, y));
            }
            y += step;
            if step == 0.0 || !(y > 0.0 && y < self.height) {
                return None;
            }
        }
    }

    /// Is `x` within the prior's reach of some movable object?
    pub fn near_object(&self, x: f64) -> bool {
        self.objects.iter().any(|o| x >= o.x_min - self.x_margin && x <= o.x_max + self.x_margin_right)
    }
}

/// How proposals are drawn before the policy has anything to say.
#[derive(Clone, Debug)]
pub enum Proposer {
    Prior(Prior),
    /// Uniform over the scene (width, height).
    Uniform {
        width: f64,
        height: f64,
    },
}

impl Proposer {
    pub fn sample_point(&self, rng: &mut ChaCha8Rng) -> (f64, f64) {
        match self {
            Proposer::Prior(p) => p.sample_point(rng),
            Proposer::Uniform { width, height } => (uniform(rng, 0.0, *width), uniform(rng, 0.0, *height)),
        }
    }

    /// A valid placement of `tool`: points are drawn until one passes the placement check,
    /// at most `tries` times.
    pub fn sample_valid(
        &self,
        rng: &mut ChaCha8Rng,
        checker: &PlacementChecker,
        tool: &str,
        tries: usize,
    ) -> Option<(f64, f64)> {
        (0..tries).find_map(|_| match self {
            Proposer::Prior(p) => {
                let oi = p.pick_object(rng);
                (0..p.object_tries).find_map(|_| p.place(rng, checker, tool, oi))
            }
            Proposer::Uniform { .. } => {
                let (x, y) = self.sample_point(rng);
                checker.check(tool, x, y).is_ok().then_some((x, y))
            }
        })
    }
}
