//! The physics world: the only module that talks to rapier2d. It builds bodies and colliders
//! from a [`Level`] (plus the placed tool), steps them, and reports body poses. Everything a
//! goal or a renderer needs is answered in the crate's own f64 geometry.

use crate::geom::{self, Shape, Vec2};
use crate::level::{Level, Object, ObjectShape, Tool, PLACED};
use crate::noise::{CollisionNoise, NoiseRng};
use rapier2d::prelude::*;
use serde::{Deserialize, Serialize};

/// Every numerical choice that makes rapier behave like the original engine (chipmunk-js
/// 6.1.2 stepped by the authors' `runGW`), in one place. Serialisable: `vtools --physics FILE`
/// takes any subset of these fields as JSON.
///
/// How the defaults were chosen: the original's update order and timing are reproduced
/// exactly (`chipmunk_step_order`, 11 steps per tick, no sleeping); its contact model is
/// reproduced inside rapier's solver by the contact hook (`chipmunk_contacts`); the remaining
/// numbers were swept against the outcomes of all 6,547 recorded human placements and against
/// frame-by-frame reference trajectories (see the README's physics section).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Physics step (s). The original engine's basic time step `bts`.
    pub dt: f64,
    /// Physics steps per 0.1 s tick of level time. The original runs 11, not 10: its outer
    /// step does floor(0.1 / 0.01) = 10 sub-steps plus a "remainder" step of `bts % t` = 0.01.
    pub steps_per_tick: u32,
    /// Level time per tick (s); goals are checked once per tick.
    pub tick_s: f64,
    /// Level-time horizon (s): runGW stops at t >= 20.
    pub horizon_s: f64,
    /// rapier's `length_unit`: pixels per "metre" for its internal tolerances.
    pub length_unit: f32,
    /// rapier's `num_solver_iterations` (solver substeps). 1: the original integrates once
    /// per step; substeps would apply gravity in fractions and fall a different distance.
    pub solver_iterations: usize,
    /// rapier's `num_internal_pgs_iterations`: the original's 10 impulse iterations.
    pub pgs_iterations: usize,
    /// rapier's `num_internal_stabilization_iterations`. 0: a single pass solves normal and
    /// friction impulses together, as the original does, and positions move with its result.
    pub stabilization_iterations: usize,
    /// Contact softness (Hz, damping ratio), dynamic and static contacts alike. Stiff and
    /// heavily damped: velocity constraints rigid (cfm ~ 1) and a small position correction
    /// per step (frequency 48.5 Hz, damping 100: 1.5 % of the penetration per step).
    pub contact_frequency: f32,
    pub contact_damping: f32,
    pub warmstart_coefficient: f32,
    /// Contacts are generated this far apart (in `length_unit`s); with `chipmunk_contacts`
    /// only overlapping ones are solved.
    pub normalized_prediction_distance: f32,
    pub normalized_max_corrective_velocity: f32,
    /// Reuse a pair's contacts while it moved less than `normalized_contact_recycle_distance`
    /// (in `length_unit`s) since its last full update. A recycled contact skips the hook, so
    /// it keeps the slop it got and no new bounce: fine for resting contacts.
    pub contact_recycling: bool,
    pub normalized_contact_recycle_distance: f32,
    /// Solid polygons are shrunk by this many px. Boxes that touch exactly side by side
    /// otherwise get spurious deep contacts in rapier and stacks blow apart at once.
    pub polygon_inset: f64,
    /// rapier's `max_ccd_substeps`. rapier sweeps every fast body against fixed geometry and
    /// stops it at the time of impact; the original has no CCD (fast bodies sink into what
    /// they hit), so 0 turns it off.
    pub ccd_substeps: usize,
    /// Solve contacts the original's way inside rapier's solver, through the contact hook:
    /// only overlapping shapes are in contact; the first `contact_slop` px of overlap are not
    /// pushed out; the bounce (restitution x approach speed, on every contact at every step)
    /// is a separation-velocity target inside the iterations, so friction sees it and
    /// positions move with it in the same step, and rapier's own end-of-step bounce is off.
    pub chipmunk_contacts: bool,
    /// Overlap (px) the original tolerates before pushing shapes apart (its collision slop).
    pub contact_slop: f32,
    /// Start every body with one step of gravity taken off its velocity. The original
    /// engine moves bodies with the previous step's velocity (positions, then collisions,
    /// then velocities); rapier integrates velocities first. Shifting the initial velocity by
    /// one step makes rapier's positions follow the original's update order exactly.
    pub chipmunk_step_order: bool,
    /// End a run early once every dynamic body has moved slower than this (px/s, at its
    /// farthest point) for `rest_ticks` consecutive ticks: a world at rest stays at rest, so
    /// the outcome is decided. 0 disables. (The original never sleeps, and rapier's sleeping
    /// changes how a resting body reacts when woken; this exit leaves the dynamics alone.)
    /// Checked against full runs: identical outcomes on all 6,547 human placements.
    pub rest_speed: f64,
    pub rest_ticks: u32,
    /// Two solid shapes "touch" (SpecificTouch) when closer than this (px).
    pub touch_distance: f64,
    /// Let bodies at rest fall asleep (rapier's default thresholds). The original never
    /// sleeps, so the game keeps this off; a cheaper mental simulator may turn it on.
    #[serde(default)]
    pub sleeping: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            dt: 0.01,
            steps_per_tick: 11,
            tick_s: 0.1,
            horizon_s: 20.0,
            length_unit: 100.0,
            solver_iterations: 1,
            pgs_iterations: 10,
            stabilization_iterations: 0,
            contact_frequency: 48.5,
            contact_damping: 100.0,
            warmstart_coefficient: 1.0,
            normalized_prediction_distance: 0.002,
            normalized_max_corrective_velocity: 3.0,
            contact_recycling: false,
            normalized_contact_recycle_distance: 0.05,
            polygon_inset: 0.01,
            ccd_substeps: 0,
            chipmunk_contacts: true,
            contact_slop: 0.1,
            chipmunk_step_order: true,
            rest_speed: 0.05,
            rest_ticks: 30,
            touch_distance: 0.1,
            sleeping: false,
        }
    }
}

/// A physics setting that cannot be simulated, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsConfigError {
    #[error("physics config: {0}")]
    Json(String),
    #[error("physics config: {field} = {value} is out of range ({range})")]
    Range { field: &'static str, value: String, range: &'static str },
}

impl PhysicsConfig {
    /// Reads any subset of the fields (JSON; the rest keep their defaults) and checks them.
    pub fn from_json(text: &str) -> Result<PhysicsConfig, PhysicsConfigError> {
        // The error names the field (`dt: invalid type: string ...`), not only a column.
        let de = &mut serde_json::Deserializer::from_str(text);
        let cfg: PhysicsConfig =
            serde_path_to_error::deserialize(de).map_err(|e| PhysicsConfigError::Json(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Every setting finite and within a range the stepping loop can run: a run then ends after
    /// at most `horizon_s / tick_s` ticks (at most 100,000) of `steps_per_tick` steps each.
    pub fn validate(&self) -> Result<(), PhysicsConfigError> {
        fn real(field: &'static str, v: f64, lo: f64, hi: f64, range: &'static str) -> Result<(), PhysicsConfigError> {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(PhysicsConfigError::Range { field, value: v.to_string(), range })
            }
        }
        fn count(field: &'static str, v: u64, lo: u64, hi: u64, range: &'static str) -> Result<(), PhysicsConfigError> {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(PhysicsConfigError::Range { field, value: v.to_string(), range })
            }
        }
        let f = |v: f32| f64::from(v);
        real("dt", self.dt, 1e-6, 1.0, "1e-6 to 1 s")?;
        count("steps_per_tick", self.steps_per_tick.into(), 1, 1000, "1 to 1000")?;
        real("tick_s", self.tick_s, 1e-3, 10.0, "1e-3 to 10 s")?;
        real("horizon_s", self.horizon_s, 0.0, 3600.0, "0 to 3600 s")?;
        if self.horizon_s / self.tick_s > 100_000.0 {
            return Err(PhysicsConfigError::Range {
                field: "horizon_s",
                value: self.horizon_s.to_string(),
                range: "at most 100,000 ticks of tick_s",
            });
        }
        real("length_unit", f(self.length_unit), 1e-3, 1e6, "1e-3 to 1e6")?;
        count("solver_iterations", self.solver_iterations as u64, 1, 100, "1 to 100")?;
        count("pgs_iterations", self.pgs_iterations as u64, 1, 1000, "1 to 1000")?;
        count("stabilization_iterations", self.stabilization_iterations as u64, 0, 1000, "0 to 1000")?;
        real("contact_frequency", f(self.contact_frequency), 1e-3, 1e6, "1e-3 to 1e6 Hz")?;
        real("contact_damping", f(self.contact_damping), 0.0, 1e6, "0 to 1e6")?;
        real("warmstart_coefficient", f(self.warmstart_coefficient), 0.0, 1.0, "0 to 1")?;
        real("normalized_prediction_distance", f(self.normalized_prediction_distance), 0.0, 100.0, "0 to 100")?;
        real("normalized_max_corrective_velocity", f(self.normalized_max_corrective_velocity), 0.0, 1e6, "0 to 1e6")?;
        real(
            "normalized_contact_recycle_distance",
            f(self.normalized_contact_recycle_distance),
            0.0,
            100.0,
            "0 to 100",
        )?;
        real("polygon_inset", self.polygon_inset, 0.0, 1.0, "0 to 1 px")?;
        count("ccd_substeps", self.ccd_substeps as u64, 0, 100, "0 to 100")?;
        real("contact_slop", f(self.contact_slop), 0.0, 100.0, "0 to 100 px")?;
        real("rest_speed", self.rest_speed, 0.0, 1e6, "0 to 1e6 px/s")?;
        count("rest_ticks", self.rest_ticks.into(), 0, 100_000, "0 to 100,000")?;
        real("touch_distance", self.touch_distance, 0.0, 100.0, "0 to 100 px")?;
        Ok(())
    }
}

/// A tool placed in the scene: its polygons translated to the placement point.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedTool {
    pub polys: Vec<Vec<Vec2>>,
}

impl PlacedTool {
    pub fn new(tool: &Tool, at: Vec2) -> PlacedTool {
        PlacedTool { polys: tool.polys.iter().map(|p| p.iter().map(|&v| v + at).collect()).collect() }
    }
}

/// One level object (or the placed tool) in the world.
struct Body {
    name: String,
    handle: Option<RigidBodyHandle>,
    /// Solid shapes relative to the body position (world coordinates when static).
    shapes: Vec<Shape>,
    /// Goal region (Goal / Container interior) relative to the body position.
    region: Option<Vec<Vec2>>,
    /// Body position of a static object (for static containers: the centroid of its region).
    static_pos: Vec2,
    /// Cumulative (unwrapped) angle.
    angle: f64,
    /// Farthest distance of the body's shapes from its position.
    extent: f64,
}

/// The pose of a body, as the original engine reports it: x, y of the body position (ball
/// centre; centroid of a polygon, compound or placed tool; for a container the centroid of
/// the region its points enclose) and the cumulative angle (radians, counter-clockwise).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub angle: f64,
}

/// A contact point of the last step (see [`World::contacts`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactPoint {
    pub a: String,
    pub b: String,
    pub x: f64,
    pub y: f64,
    pub nx: f64,
    pub ny: f64,
    pub dist: f64,
    pub impulse: f64,
    pub tangent_impulse: f64,
}

struct Hooks {
    noise: Option<CollisionNoise>,
    /// Some((slop, push-out rate in 1/s)) when contacts are solved the original's way.
    chipmunk: Option<(f32, f32)>,
}

impl Hooks {
    fn active(&self) -> bool {
        self.noise.is_some() || self.chipmunk.is_some()
    }
}

impl PhysicsHooks for Hooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (b1, b2) = (context.rigid_body1, context.rigid_body2);
        let bodies = context.bodies;
        let Some(m) = context.rigid_mut() else { return };
        if let Some(noise) = &self.noise {
            let mut n = [m.normal.x, m.normal.y];
            noise.perturb(&mut n, m.restitution, m.user_data);
            *m.normal = Vector::new(n[0], n[1]);
        }
        let Some((slop, erp_inv_dt)) = self.chipmunk else { return };
        let vel = |h: Option<RigidBodyHandle>, p: Vector| {
            h.and_then(|h| bodies.get(h)).map(|rb| rb.velocity_at_point(p)).unwrap_or(Vector::ZERO)
        };
        let normal = *m.normal;
        let e = *m.restitution;
        m.solver_contacts.retain(|c| c.dist <= 0.0);
        for c in m.solver_contacts.iter_mut() {
            // The solver pushes apart at `-dist x erp_inv_dt`: a separation target of
            // (overlap beyond the slop) x erp plus the bounce.
            let approach = -(vel(b2, c.anchor2) - vel(b1, c.anchor1)).dot(normal);
            let bounce = e * approach.max(0.0);
            set_dist(c, normal, (c.dist + slop).min(0.0) - bounce / erp_inv_dt);
        }
        // The bounce is in the iterations now; rapier's end-of-step bounce would double it.
        *m.restitution = 0.0;
    }
}

/// Changes a solver contact's separation without moving its lever arms: rapier bakes a new
/// `dist` into the first anchor, which would move the contact point along the normal (and so
/// the torque friction exerts); both anchors are set symmetrically about the midpoint instead.
fn set_dist(c: &mut SolverContact, normal: Vector, dist: f32) {
    let mid = (c.anchor1 + c.anchor2) * 0.5;
    c.anchor1 = mid - normal * (dist * 0.5);
    c.anchor2 = mid + normal * (dist * 0.5);
    c.dist = dist;
}

pub struct World {
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    rigid_bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    hooks: Hooks,
    bodies: Vec<Body>,
    dynamic: Vec<usize>,
}

fn v32(v: Vec2) -> Vector {
    Vector::new(v.x as f32, v.y as f32)
}

impl World {
    /// Builds the world of `level` with `placed` added as the dynamic compound "PLACED".
    /// `noise` perturbs every collision (the model's noisy simulation); `None` is the game.
    pub fn new(level: &Level, placed: Option<&PlacedTool>, cfg: &PhysicsConfig, noise: Option<NoiseRng>) -> World {
        let softness = SpringCoefficients::new(cfg.contact_frequency, cfg.contact_damping);
        let mut params = IntegrationParameters::default();
        params.dt = cfg.dt as f32;
        params.length_unit = cfg.length_unit;
        params.num_solver_iterations = cfg.solver_iterations;
        params.num_internal_pgs_iterations = cfg.pgs_iterations;
        params.num_internal_stabilization_iterations = cfg.stabilization_iterations;
        params.contact_softness = softness;
        params.static_contact_softness = softness;
        params.warmstart_coefficient = cfg.warmstart_coefficient;
        params.normalized_prediction_distance = cfg.normalized_prediction_distance;
        params.normalized_max_corrective_velocity = cfg.normalized_max_corrective_velocity;
        params.contact_recycling = cfg.contact_recycling;
        params.normalized_contact_recycle_distance = cfg.normalized_contact_recycle_distance;
        params.max_ccd_substeps = cfg.ccd_substeps;

        let mut w = World {
            gravity: Vector::new(0.0, -(level.gravity as f32)),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::new(),
            narrow_phase: NarrowPhase::new(),
            rigid_bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            hooks: Hooks {
                noise: noise.map(CollisionNoise::new),
                chipmunk: cfg.chipmunk_contacts.then(|| (cfg.contact_slop, softness.erp_inv_dt(cfg.dt as f32))),
            },
            bodies: Vec::new(),
            dynamic: Vec::new(),
        };
        let g = if cfg.chipmunk_step_order { Vec2::new(0.0, -level.gravity * cfg.dt) } else { Vec2::ZERO };
        for o in &level.objects {
            w.add_object(o, cfg, g);
        }
        if let Some(p) = placed {
            let d = &level.defaults;
            let tool = Object {
                name: PLACED.to_string(),
                shape: ObjectShape::Compound { polys: p.polys.clone() },
                color: Some("blue".into()),
                density: 1.0,
                friction: d.friction,
                elasticity: d.elasticity,
                velocity: Vec2::ZERO,
            };
            w.add_object(&tool, cfg, g);
        }
        w
    }

    fn add_object(&mut self, o: &Object, cfg: &PhysicsConfig, gravity_step: Vec2) {
        // Solid pieces in world coordinates, the body position, and the mass properties in
        // the original engine's conventions.
        let (pieces, region, pos, mass) = object_geometry(o);
        let index = self.bodies.len();
        let is_static = o.is_static();
        let hooks = if self.hooks.active() { ActiveHooks::MODIFY_SOLVER_CONTACTS } else { ActiveHooks::empty() };
        let solid = |s: &Shape, pos: Vec2| -> Option<ColliderBuilder> {
            let b = match s {
                Shape::Circle { center, radius } => {
                    ColliderBuilder::ball(*radius as f32).translation(v32(*center - pos))
                }
                Shape::Polygon(p) => {
                    let pts: Vec<Vector> =
                        geom::ccw(&geom::inset(p, cfg.polygon_inset)).iter().map(|&v| v32(v - pos)).collect();
                    ColliderBuilder::convex_polyline(pts)?
                }
            };
            Some(
                b.friction(o.friction as f32)
                    .restitution(o.elasticity as f32)
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .restitution_combine_rule(CoefficientCombineRule::Multiply)
                    .density(0.0)
                    .active_hooks(hooks)
                    .user_data(index as u128),
            )
        };
        if is_static {
            for s in &pieces {
                if let Some(c) = solid(s, Vec2::ZERO) {
                    self.colliders.insert(c);
                }
            }
            self.bodies.push(Body {
                name: o.name.clone(),
                handle: None,
                shapes: pieces,
                region,
                static_pos: pos,
                angle: 0.0,
                extent: 0.0,
            });
            return;
        }
        let rb = RigidBodyBuilder::dynamic()
            .translation(v32(pos))
            .linvel(v32(o.velocity - gravity_step))
            .additional_mass_properties(MassProperties::new(Vector::ZERO, mass.mass as f32, mass.moment as f32))
            .can_sleep(cfg.sleeping)
            .build();
        let handle = self.rigid_bodies.insert(rb);
        for s in &pieces {
            if let Some(c) = solid(s, pos) {
                self.colliders.insert_with_parent(c, handle, &mut self.rigid_bodies);
            }
        }
        self.dynamic.push(index);
        let shapes: Vec<Shape> = pieces.iter().map(|s| s.translated(-pos)).collect();
        let extent = shapes
            .iter()
            .map(|s| match s {
                Shape::Polygon(p) => p.iter().map(|v| v.length()).fold(0.0, f64::max),
                Shape::Circle { center, radius } => center.length() + radius,
            })
            .fold(0.0, f64::max);
        self.bodies.push(Body {
            name: o.name.clone(),
            handle: Some(handle),
            extent,
            shapes,
            region: region.map(|r| r.iter().map(|&v| v - pos).collect()),
            static_pos: pos,
            angle: 0.0,
        });
    }

    /// One physics step of `dt`.
    pub fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.rigid_bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &self.hooks,
            &(),
        );
        // Unwrap angles: rapier reports them in (-pi, pi], the original cumulatively.
        for &i in &self.dynamic {
            let b = &mut self.bodies[i];
            let Some(h) = b.handle else { continue };
            let a = self.rigid_bodies[h].rotation().angle() as f64;
            let two_pi = 2.0 * std::f64::consts::PI;
            let prev = b.angle;
            let mut d = (a - prev) % two_pi;
            if d > std::f64::consts::PI {
                d -= two_pi;
            } else if d < -std::f64::consts::PI {
                d += two_pi;
            }
            b.angle = prev + d;
        }
    }

    /// Every contact point the solver used in the last step, for diagnosing the physics:
    /// the two bodies, the point, the normal (from the first to the second), the separation and
    /// the normal and tangent impulses it received.
    pub fn contacts(&self) -> Vec<ContactPoint> {
        let mut out = Vec::new();
        for pair in self.narrow_phase.contact_pairs() {
            let name = |h: ColliderHandle| {
                self.colliders.get(h).map(|c| self.bodies[c.user_data as usize].name.clone()).unwrap_or_default()
            };
            for m in pair.manifolds() {
                for c in &m.data.solver_contacts {
                    let cid = c.contact_indices()[0] as usize;
                    let Some(p) = m.points.get(cid) else { continue };
                    out.push(ContactPoint {
                        a: name(pair.collider1),
                        b: name(pair.collider2),
                        x: c.anchor2.x as f64,
                        y: c.anchor2.y as f64,
                        nx: m.data.normal.x as f64,
                        ny: m.data.normal.y as f64,
                        dist: p.dist as f64,
                        impulse: p.data.impulse as f64,
                        tangent_impulse: p.data.tangent_impulse.x as f64,
                    });
                }
            }
        }
        out
    }

    /// The fastest speed of any point of any dynamic body (px/s).
    pub fn max_point_speed(&self) -> f64 {
        self.dynamic
            .iter()
            .filter_map(|&i| {
                let b = &self.bodies[i];
                let rb = &self.rigid_bodies[b.handle?];
                Some(rb.linvel().length() as f64 + (rb.angvel() as f64).abs() * b.extent)
            })
            .fold(0.0, f64::max)
    }

    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    pub fn name(&self, i: usize) -> &str {
        &self.bodies[i].name
    }

    pub fn is_dynamic(&self, i: usize) -> bool {
        self.bodies[i].handle.is_some()
    }

    /// Indices of the dynamic bodies, in creation order.
    pub fn dynamic_bodies(&self) -> &[usize] {
        &self.dynamic
    }

    pub fn pose(&self, i: usize) -> Pose2 {
        let b = &self.bodies[i];
        match b.handle {
            Some(h) => {
                let t = self.rigid_bodies[h].translation();
                Pose2 { x: t.x as f64, y: t.y as f64, angle: b.angle }
            }
            None => Pose2 { x: b.static_pos.x, y: b.static_pos.y, angle: 0.0 },
        }
    }

    /// The linear and angular velocity of a dynamic body.
    pub fn velocity(&self, i: usize) -> (Vec2, f64) {
        match self.bodies[i].handle {
            Some(h) => {
                let rb = &self.rigid_bodies[h];
                let v = rb.linvel();
                (Vec2::new(v.x as f64, v.y as f64), rb.angvel() as f64)
            }
            None => (Vec2::ZERO, 0.0),
        }
    }

    fn to_world(&self, i: usize) -> impl Fn(&Shape) -> Shape + '_ {
        let b = &self.bodies[i];
        let (pos, rot) = match b.handle {
            Some(h) => {
                let p = self.rigid_bodies[h].position();
                (Vec2::new(p.translation.x as f64, p.translation.y as f64), p.rotation.angle() as f64)
            }
            None => (Vec2::ZERO, 0.0),
        };
        move |s: &Shape| if b.handle.is_some() { s.transformed(pos, rot) } else { s.clone() }
    }

    /// The solid shapes of body `i`, in world coordinates now.
    pub fn shapes(&self, i: usize) -> Vec<Shape> {
        let f = self.to_world(i);
        self.bodies[i].shapes.iter().map(f).collect()
    }

    /// The goal region of body `i` (a Goal, or a Container's interior) in world coordinates.
    pub fn region(&self, i: usize) -> Option<Vec<Vec2>> {
        let region = self.bodies[i].region.as_ref()?;
        match self.to_world(i)(&Shape::Polygon(region.clone())) {
            Shape::Polygon(p) => Some(p),
            Shape::Circle { .. } => None,
        }
    }
}

/// Solid pieces (world coordinates), goal region, body position and mass of an object, with
/// the original engine's conventions (see `PhysicsConfig`'s notes).
fn object_geometry(o: &Object) -> (Vec<Shape>, Option<Vec<Vec2>>, Vec2, geom::MassProps) {
    let d = o.density;
    match &o.shape {
        ObjectShape::Ball { position, radius } => {
            let m = d * std::f64::consts::PI * radius * radius;
            (
                vec![Shape::Circle { center: *position, radius: *radius }],
                None,
                *position,
                geom::MassProps { mass: m, moment: m * radius * radius / 2.0 },
            )
        }
        ObjectShape::Poly { vertices } => {
            let c = geom::centroid(vertices);
            let m = d * geom::area(vertices);
            let local: Vec<Vec2> = vertices.iter().map(|&v| v - c).collect();
            (
                vec![Shape::Polygon(vertices.clone())],
                None,
                c,
                geom::MassProps { mass: m, moment: geom::moment_for_poly(m, &local) },
            )
        }
        ObjectShape::Compound { polys } => {
            let total: f64 = polys.iter().map(|p| geom::area(p)).sum();
            let mut c = Vec2::ZERO;
            for p in polys {
                c = c + geom::centroid(p) * geom::area(p);
            }
            let c = c * (1.0 / total);
            let moment = polys
                .iter()
                .map(|p| {
                    let local: Vec<Vec2> = p.iter().map(|&v| v - c).collect();
                    geom::moment_for_poly(d * geom::area(p), &local)
                })
                .sum();
            (
                polys.iter().map(|p| Shape::Polygon(p.clone())).collect(),
                None,
                c,
                geom::MassProps { mass: d * total, moment },
            )
        }
        ObjectShape::Goal { vertices } => {
            (vec![], Some(vertices.clone()), geom::centroid(vertices), geom::MassProps { mass: 0.0, moment: 0.0 })
        }
        ObjectShape::Container { points, width, .. } => {
            // The original's container mass: a disc of radius r plus a 2r-wide strip per
            // segment, its moment that of thin rods, its centre of mass the centroid of the
            // enclosed polygon (not of the walls).
            let r = width / 2.0;
            let c = geom::centroid(points);
            let mut area = std::f64::consts::PI * r * r;
            let mut moment = 0.0;
            for s in points.windows(2) {
                let seg_area = 2.0 * r * (s[1] - s[0]).length();
                area += seg_area;
                moment += geom::moment_for_segment(seg_area * d, s[0] - c, s[1] - c);
            }
            let walls = geom::container_walls(points, *width).into_iter().map(Shape::Polygon).collect();
            (walls, Some(points.clone()), c, geom::MassProps { mass: d * area, moment })
        }
    }
}

/// All shapes of a level at rest that a placed tool may not overlap: solid pieces, goal
/// regions and container interiors (blocks are added by the caller).
pub fn static_scene_shapes(level: &Level) -> Vec<(String, Shape)> {
    let mut out = Vec::new();
    for o in &level.objects {
        for s in object_shapes(o) {
            out.push((o.name.clone(), s));
        }
    }
    out
}

/// The shapes of one object at rest: its solid pieces, then its region (goal or container
/// interior) if it has one.
pub fn object_shapes(o: &Object) -> Vec<Shape> {
    let (mut pieces, region, _, _) = object_geometry(o);
    if let Some(r) = region {
        pieces.push(Shape::Polygon(r));
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn falling_ball_follows_gravity() {
        let level = crate::catalog::load("Basic").unwrap();
        let cfg = PhysicsConfig::default();
        let mut w = World::new(&level, None, &cfg, None);
        let ball = w.index_of("Ball").unwrap();
        let y0 = w.pose(ball).y;
        for _ in 0..10 {
            w.step();
        }
        // The ball rests on the table: it must not fall through or fly off.
        assert!((w.pose(ball).y - y0).abs() < 1.0);
    }
}
