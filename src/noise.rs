//! Collision noise for the model's imagined simulations, as in the authors' noisy engine:
//! when two shapes start touching, the contact normal is rotated by N(0, sd_dir) radians (for
//! that first contact step), and the pair's restitution gets a truncated N(0, sd_e) added for
//! as long as the contact lasts (never below zero).
//!
//! Scene noise ([`SceneNoise`]) is the rest of the authors' noisy world: touching objects
//! shifted together, movable ones jittered where they rest, and gravity scaled, once per
//! imagined run.
//!
//! Normal deviates are drawn with libm's log/sqrt/cos from a seeded ChaCha8 stream, never
//! with std math: std's transcendental functions differ between native and wasm builds, and
//! the model must make the same decisions on both.

use crate::geom::{self, Shape, Vec2};
use crate::level::Level;
use crate::world::object_shapes;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// The noise parameters and the seed of one noisy simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseRng {
    /// Standard deviation of the contact-normal rotation (radians).
    pub sd_direction: f64,
    /// Standard deviation of the restitution perturbation.
    pub sd_elasticity: f64,
    pub seed: u64,
    /// Perturb every step of a contact (a fresh rotation and restitution offset each step,
    /// as the authors' engine does in its pre-solve callback), not only its first step.
    #[serde(default)]
    pub every_step: bool,
}

/// A standard normal deviate (Box-Muller on libm), deterministic across targets.
pub fn std_normal<R: Rng>(rng: &mut R) -> f64 {
    // u1 in (0, 1] so that the log is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * std::f64::consts::PI * u2)
}

/// N(0, sd) truncated below at `lower` (rejection; `lower` is never far in the tail here).
pub fn truncated_normal<R: Rng>(rng: &mut R, sd: f64, lower: f64) -> f64 {
    for _ in 0..64 {
        let x = sd * std_normal(rng);
        if x >= lower {
            return x;
        }
    }
    lower.max(0.0)
}

struct State {
    rng: ChaCha8Rng,
    /// Restitution offsets of the contacts seen so far; a manifold's `user_data` is its
    /// index + 1 (0 = not seen yet).
    offsets: Vec<f32>,
}

/// The contact-modification side of the noise (used by the physics world's hook).
pub struct CollisionNoise {
    sd_direction: f64,
    sd_elasticity: f64,
    every_step: bool,
    state: Mutex<State>,
}

impl CollisionNoise {
    pub fn new(n: NoiseRng) -> CollisionNoise {
        CollisionNoise {
            sd_direction: n.sd_direction,
            sd_elasticity: n.sd_elasticity,
            every_step: n.every_step,
            state: Mutex::new(State { rng: ChaCha8Rng::seed_from_u64(n.seed), offsets: Vec::new() }),
        }
    }

    /// Perturbs one contact manifold. `user_data` marks manifolds already perturbed.
    pub fn perturb(&self, normal: &mut [f32; 2], restitution: &mut f32, user_data: &mut u32) {
        let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if self.every_step {
            let de = self.draw(&mut st.rng, normal, *restitution);
            *restitution = (*restitution + de).max(0.0);
            return;
        }
        if *user_data == 0 {
            let de = self.draw(&mut st.rng, normal, *restitution);
            st.offsets.push(de);
            *user_data = st.offsets.len() as u32;
        }
        let de = st.offsets[(*user_data - 1) as usize];
        *restitution = (*restitution + de).max(0.0);
    }

    /// Rotates `normal` by a fresh N(0, sd_direction) angle and returns a fresh restitution
    /// offset (truncated so the restitution stays >= 0).
    fn draw(&self, rng: &mut ChaCha8Rng, normal: &mut [f32; 2], restitution: f32) -> f32 {
        let base = restitution as f64;
        let de = if self.sd_elasticity > 0.0 { truncated_normal(rng, self.sd_elasticity, -base) } else { 0.0 };
        if self.sd_direction > 0.0 {
            let a = self.sd_direction * std_normal(rng);
            let (s, c) = (libm::sin(a) as f32, libm::cos(a) as f32);
            let [x, y] = *normal;
            *normal = [x * c - y * s, x * s + y * c];
        }
        de as f32
    }
}

/// The scene-noise parameters of the internal model (all 0: the scene as the level has it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneNoiseParams {
    /// sd (px, per axis) of the shift of each group of touching objects.
    pub sd_static: f64,
    /// sd (px, per axis) of the jitter of each movable object.
    pub sd_moving: f64,
    /// sd of the factor (truncated N(1, sd) >= 0) on gravity.
    pub sd_gravity: f64,
    /// sd (px, per axis) of where the placed tool lands relative to the scene.
    pub sd_tool: f64,
}

impl SceneNoiseParams {
    pub fn is_zero(&self) -> bool {
        self.sd_static == 0.0 && self.sd_moving == 0.0 && self.sd_gravity == 0.0 && self.sd_tool == 0.0
    }
}

/// The scene walls never move (the authors' engine leaves its four walls out of the groups).
const WALLS: [&str; 4] = ["_LeftWall", "_BottomWall", "_RightWall", "_TopWall"];
/// Shapes this close (px) touch: a movable object keeps its contacts within it.
const TOUCH: f64 = 0.5;
/// Objects this close (px) move together under static noise: a gap this narrow is a
/// support the scene relies on (Unsupport's lever rests 2 px above its left support; moved
/// apart, the lever was thrown off its stack, solving the level, in 24 of 60 noisy scenes
/// with a tool that touches nothing).
const GROUP_GAP: f64 = 3.0;
/// Attempts at jittering the movable objects before they all stay where they were.
const MOVING_TRIES: usize = 500;
/// Keeps the scene noise's stream apart from the collision noise drawn from the same seed.
const SCENE_SALT: u64 = 0x5ce9_e0f5_ca1e_d0d1;

/// Scene noise for one level, its groups of touching objects found once.
///
/// Static noise shifts every group of touching (or nearly touching) objects, walls and goal
/// regions apart, by one N(0, sd) per axis, never into a scene wall it touches; movable
/// objects in a group go with it. Moving noise then jitters the movable objects by N(0, sd)
/// per axis, each keeping exactly the contacts it had (see `jitter_moving`).
#[derive(Clone, Debug)]
pub struct SceneNoise {
    params: SceneNoiseParams,
    groups: Vec<Vec<usize>>,
    /// Per group: does it touch the left, bottom, right, top scene wall?
    walls: Vec<[bool; 4]>,
    moving: Vec<usize>,
}

fn touch(a: &[Shape], b: &[Shape]) -> bool {
    near(a, b, TOUCH)
}

fn near(a: &[Shape], b: &[Shape], gap: f64) -> bool {
    a.iter().any(|s| b.iter().any(|t| geom::distance(s, t) <= gap))
}

/// The objects (indices) that shape set `i` touches among `shapes`, `i` itself left out.
fn contacts(shapes: &[Vec<Shape>], i: usize, own: &[Shape]) -> Vec<usize> {
    (0..shapes.len()).filter(|&j| j != i && touch(own, &shapes[j])).collect()
}

impl SceneNoise {
    pub fn new(level: &Level, params: SceneNoiseParams) -> SceneNoise {
        let shapes: Vec<Vec<Shape>> = level.objects.iter().map(object_shapes).collect();
        let n = shapes.len();
        // Goal regions have no body: they neither move nor join groups (a floor region
        // lifted into the scene would count a ball lying still as a success).
        let wall = |i: usize| {
            WALLS.contains(&level.objects[i].name.as_str())
                || matches!(level.objects[i].shape, crate::level::ObjectShape::Goal { .. })
        };
        // Connected components of the touch graph (union by relabelling; levels are small).
        let mut label: Vec<usize> = (0..n).collect();
        for i in 0..n {
            for j in i + 1..n {
                if !wall(i) && !wall(j) && near(&shapes[i], &shapes[j], GROUP_GAP) && label[i] != label[j] {
                    let (from, to) = (label[j], label[i]);
                    label.iter_mut().filter(|l| **l == from).for_each(|l| *l = to);
                }
            }
        }
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for i in (0..n).filter(|&i| !wall(i)) {
            match groups.iter_mut().find(|g| label[g[0]] == label[i]) {
                Some(g) => g.push(i),
                None => groups.push(vec![i]),
            }
        }
        let walls = groups
            .iter()
            .map(|g| {
                WALLS.map(|w| {
                    level.object_index(w).is_some_and(|j| g.iter().any(|&i| near(&shapes[i], &shapes[j], GROUP_GAP)))
                })
            })
            .collect();
        let moving = (0..n).filter(|&i| !level.objects[i].is_static()).collect();
        SceneNoise { params, groups, walls, moving }
    }

    /// Jitters every movable object of `out` at once, as the authors' engine does: each
    /// attempt moves every object; one whose contacts changed goes back to where it started,
    /// the others stay moved (and move on from there in the next attempt); the first attempt
    /// in which all keep their contacts ends it. After 500 failed attempts every object goes
    /// back, so a level with many resting movable objects (a stack) is rarely jittered.
    fn jitter_moving(&self, out: &mut Level, rng: &mut ChaCha8Rng) {
        let sd = self.params.sd_moving;
        let shapes: Vec<Vec<Shape>> = out.objects.iter().map(object_shapes).collect();
        let before: Vec<Vec<usize>> = self.moving.iter().map(|&i| contacts(&shapes, i, &shapes[i])).collect();
        let mut now = shapes.clone();
        let mut shift = vec![Vec2::ZERO; self.moving.len()];
        let mut done = false;
        for _ in 0..MOVING_TRIES {
            for (k, &i) in self.moving.iter().enumerate() {
                let (dx, dy) = (sd * std_normal(rng), sd * std_normal(rng));
                // A downward jitter into a support ends pushed back out: only its x stays.
                let d = if before[k].is_empty() || dy > 0.0 { Vec2::new(dx, dy) } else { Vec2::new(dx, 0.0) };
                shift[k] = shift[k] + d;
                now[i] = shapes[i].iter().map(|s| s.translated(shift[k])).collect();
            }
            let mut all_kept = true;
            for (k, &i) in self.moving.iter().enumerate() {
                if contacts(&now, i, &now[i]) != before[k] {
                    all_kept = false;
                    shift[k] = Vec2::ZERO;
                    now[i] = shapes[i].clone();
                }
            }
            if all_kept {
                done = true;
                break;
            }
        }
        if done {
            for (k, &i) in self.moving.iter().enumerate() {
                out.objects[i].translate(shift[k]);
            }
        }
    }

    /// `level` with this noise drawn from `seed` (the same seed, the same scene), and the
    /// offset of the placed tool.
    pub fn apply(&self, level: &Level, seed: u64) -> (Level, Vec2) {
        let p = &self.params;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ SCENE_SALT);
        let mut out = level.clone();
        let mut tool = Vec2::ZERO;
        if p.sd_tool > 0.0 {
            tool = Vec2::new(p.sd_tool * std_normal(&mut rng), p.sd_tool * std_normal(&mut rng));
        }
        if p.sd_gravity > 0.0 {
            out.gravity *= 1.0 + truncated_normal(&mut rng, p.sd_gravity, -1.0);
        }
        if p.sd_static > 0.0 {
            for (g, walls) in self.groups.iter().zip(&self.walls) {
                let mut d = Vec2::new(p.sd_static * std_normal(&mut rng), p.sd_static * std_normal(&mut rng));
                // Not into a scene wall the group rests against: the authors' engine settles a
                // movable object out of such an overlap before the run (rapier would throw it).
                if walls[0] {
                    d.x = d.x.max(0.0);
                }
                if walls[1] {
                    d.y = d.y.max(0.0);
                }
                if walls[2] {
                    d.x = d.x.min(0.0);
                }
                if walls[3] {
                    d.y = d.y.min(0.0);
                }
                for &i in g {
                    out.objects[i].translate(d);
                }
            }
        }
        if p.sd_moving > 0.0 {
            self.jitter_moving(&mut out, &mut rng);
        }
        (out, tool)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_deviates_are_standard() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let xs: Vec<f64> = (0..20000).map(|_| std_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }

    #[test]
    fn truncation_respects_lower_bound() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!((0..5000).all(|_| truncated_normal(&mut rng, 0.5, -0.25) >= -0.25));
    }

    #[test]
    fn restitution_offset_is_drawn_once_per_contact() {
        let noise = CollisionNoise::new(NoiseRng { sd_direction: 0.1, sd_elasticity: 0.1, seed: 3, every_step: false });
        let (mut n, mut e, mut tag) = ([0.0f32, 1.0], 0.25f32, 0u32);
        noise.perturb(&mut n, &mut e, &mut tag);
        assert_eq!(tag, 1);
        assert!(n[0] != 0.0, "the normal is rotated on the first contact");
        let first = e;
        let (mut n2, mut e2) = ([0.0f32, 1.0], 0.25f32);
        noise.perturb(&mut n2, &mut e2, &mut tag);
        assert_eq!(n2, [0.0, 1.0], "later steps keep the engine's normal");
        assert_eq!(e2, first, "the same restitution offset while the contact lasts");
    }

    #[test]
    fn every_step_noise_draws_afresh_at_each_step_of_a_contact() {
        let noise = CollisionNoise::new(NoiseRng { sd_direction: 0.1, sd_elasticity: 0.1, seed: 3, every_step: true });
        let mut tag = 0u32;
        let steps: Vec<([f32; 2], f32)> = (0..4)
            .map(|_| {
                let (mut n, mut e) = ([0.0f32, 1.0], 0.25f32);
                noise.perturb(&mut n, &mut e, &mut tag);
                assert!(e >= 0.0);
                assert!((n[0] * n[0] + n[1] * n[1] - 1.0).abs() < 1e-5, "a rotation keeps the normal's length");
                (n, e)
            })
            .collect();
        assert_eq!(tag, 0, "nothing to remember between steps");
        assert!(steps.windows(2).all(|w| w[0].0 != w[1].0 && w[0].1 != w[1].1), "{steps:?}");
    }

    fn ball_and_table(level: &Level) -> (Vec2, Vec2) {
        let ball = match &level.object("Ball").unwrap().shape {
            crate::level::ObjectShape::Ball { position, .. } => *position,
            other => panic!("Ball: {other:?}"),
        };
        (ball, first_vertex(level, "Table"))
    }

    #[test]
    fn static_scene_noise_moves_touching_objects_together_and_no_wall() {
        let level = crate::catalog::load("Basic").unwrap();
        let params = SceneNoiseParams { sd_static: 5.0, ..SceneNoiseParams::default() };
        let noise = SceneNoise::new(&level, params);
        let (b0, t0) = ball_and_table(&level);
        let a = noise.apply(&level, 9).0;
        assert_eq!(a, noise.apply(&level, 9).0, "the same seed, the same scene");
        assert_ne!(a, noise.apply(&level, 10).0);
        let (b, t) = ball_and_table(&a);
        assert!((b - b0).length() > 0.0);
        assert!(((b - t) - (b0 - t0)).length() < 1e-9, "the ball resting on the table moves with it");
        assert_eq!(a.object("_BottomWall"), level.object("_BottomWall"));
        assert_eq!(a.gravity, level.gravity);
    }

    #[test]
    fn moving_scene_noise_keeps_a_resting_ball_on_its_table() {
        let level = crate::catalog::load("Basic").unwrap();
        let params = SceneNoiseParams { sd_moving: 5.0, ..SceneNoiseParams::default() };
        let noise = SceneNoise::new(&level, params);
        let (b0, t0) = ball_and_table(&level);
        let moved = (0..20u64)
            .filter(|&seed| {
                let (b, t) = ball_and_table(&noise.apply(&level, seed).0);
                assert_eq!(t, t0, "static objects stay with moving noise only");
                assert!((b.y - b0.y).abs() <= TOUCH, "seed {seed}: the ball leaves the table ({} -> {})", b0.y, b.y);
                b.x != b0.x
            })
            .count();
        assert!(moved >= 15, "the ball slides along the table in most scenes ({moved} of 20)");
    }

    #[test]
    fn gravity_noise_scales_gravity_and_zero_noise_changes_nothing() {
        let level = crate::catalog::load("Basic").unwrap();
        assert_eq!(SceneNoise::new(&level, SceneNoiseParams::default()).apply(&level, 4).0, level);
        let noise = SceneNoise::new(&level, SceneNoiseParams { sd_gravity: 0.1, ..SceneNoiseParams::default() });
        let g: Vec<f64> = (0..200u64).map(|s| noise.apply(&level, s).0.gravity / level.gravity).collect();
        let mean = g.iter().sum::<f64>() / g.len() as f64;
        assert!(g.iter().all(|&f| f >= 0.0) && (mean - 1.0).abs() < 0.03, "mean factor {mean}");
        assert!(g.iter().any(|&f| (f - 1.0).abs() > 0.05));
    }

    fn first_vertex(level: &Level, name: &str) -> Vec2 {
        match &level.object(name).unwrap().shape {
            crate::level::ObjectShape::Poly { vertices } | crate::level::ObjectShape::Goal { vertices } => vertices[0],
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn static_noise_leaves_goal_regions_and_keeps_nearly_touching_objects_together() {
        let params = SceneNoiseParams { sd_static: 5.0, ..SceneNoiseParams::default() };
        let falling = crate::catalog::load("Falling_A").unwrap();
        let unsupport = crate::catalog::load("Unsupport").unwrap();
        let (nf, nu) = (SceneNoise::new(&falling, params), SceneNoise::new(&unsupport, params));
        let gap0 = first_vertex(&unsupport, "Lever") - first_vertex(&unsupport, "TopSupport");
        for seed in 0..10u64 {
            assert_eq!(nf.apply(&falling, seed).0.object("Floor"), falling.object("Floor"));
            let u = nu.apply(&unsupport, seed).0;
            let gap = first_vertex(&u, "Lever") - first_vertex(&u, "TopSupport");
            assert!((gap - gap0).length() < 1e-9, "seed {seed}: the lever 2 px above its support moved apart");
        }
        // Moved apart, the support would throw the lever off its stack with no tool at all.
        let cfg = crate::PhysicsConfig::default();
        for seed in 0..12u64 {
            let o = crate::simulate(&nu.apply(&unsupport, seed).0, None, &cfg);
            assert!(!o.status.is_solved(), "seed {seed}: Unsupport solves itself in a noisy scene");
        }
    }
}
