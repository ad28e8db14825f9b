//! Collision noise for the model's imagined simulations, as in the authors' noisy engine:
//! when two shapes start touching, the contact normal is rotated by N(0, sd_dir) radians (for
//! that first contact step), and the pair's restitution gets a truncated N(0, sd_e) added for
//! as long as the contact lasts (never below zero).
//!
//! Normal deviates are drawn with libm's log/sqrt/cos from a seeded ChaCha8 stream, never
//! with std math: std's transcendental functions differ between native and wasm builds, and
//! the model must make the same decisions on both.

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
}
