//! The SSUP agent: prior, policy gradient, determinism, solving Basic, evaluation shards,
//! and the native side of the native/wasm event fixture.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vtools::agent::eval::{self, EvalSpec, Shard};
use vtools::agent::policy::{Policy, PolicyOptimizer, PolicyParam, StepRule, PER_TOOL};
use vtools::agent::prior::{Prior, PriorUnder, PriorY, Proposer};
use vtools::agent::{ActOn, Agent, AgentConfig, AgentEvent, MemoryFirst, MemoryRule, Model, Origin, Reason, Source};
use vtools::{catalog, PhysicsConfig, PlacementChecker};

#[path = "common/agent_fixtures.rs"]
mod agent_fixtures;

/// A cheap configuration for tests that only need the loop's mechanics.
fn small() -> AgentConfig {
    AgentConfig { n_sims: 2, n_init_per_tool: 1, max_proposals: 3, max_attempts: 4, ..AgentConfig::default() }
}

fn events(level: &str, model: Model, cfg: &AgentConfig, seed: u64) -> Vec<AgentEvent> {
    let mut a = Agent::new(catalog::load(level).unwrap(), model, cfg.clone(), seed).unwrap();
    let mut out = Vec::new();
    loop {
        let e = a.step();
        out.push(e.clone());
        if e.is_terminal() {
            break;
        }
    }
    assert_eq!(a.step(), *out.last().unwrap(), "a finished agent repeats its terminal event");
    out
}

#[test]
fn prior_proposes_valid_placements_near_movable_objects() {
    let physics = PhysicsConfig::default();
    let cfg = AgentConfig::default();
    for y_rule in [PriorY::Gaussian, PriorY::AboveBelow] {
        for id in ["Basic", "Catapult", "Towers_B", "Unsupport", "Shafts_B", "Table_A"] {
            let level = catalog::load(id).unwrap();
            let checker = PlacementChecker::new(&level);
            let prior = Prior::new(&level, &physics, cfg.prior_x_margin, y_rule, cfg.prior_y_sd).unwrap();
            let names: Vec<&str> = prior.objects.iter().map(|o| o.name.as_str()).collect();
            for o in &level.objects {
                assert_eq!(names.contains(&o.name.as_str()), !o.is_static(), "{id}: {} in the prior", o.name);
            }
            let proposer = Proposer::Prior(prior.clone());
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let (mut raw_valid, mut raw) = (0, 0);
            for t in &level.tools {
                let mut xs = Vec::new();
                for _ in 0..100 {
                    let (x, y) = proposer.sample_valid(&mut rng, &checker, &t.name, 1000).expect("a valid placement");
                    assert!(checker.check(&t.name, x, y).is_ok(), "{id}: {} at ({x}, {y}) is invalid", t.name);
                    assert!(prior.near_object(x), "{id}: x = {x} is not within reach of a movable object");
                    assert!(y > 0.0 && y < level.dims.y);
                    if y_rule == PriorY::AboveBelow {
                        let clear = |o: &vtools::agent::prior::Extent| {
                            x >= o.x_min - prior.x_margin
                                && x <= o.x_max + prior.x_margin
                                && (y >= o.y_max || y <= o.y_min)
                        };
                        assert!(prior.objects.iter().any(clear), "{id}: ({x}, {y}) is not above or below an object");
                    }
                    xs.push(x);
                }
                let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
                assert!(hi - lo > 20.0, "{id}: samples of {} do not spread ({} px)", t.name, hi - lo);
                // The raw point distribution does propose colliding placements: resampling is real.
                for _ in 0..200 {
                    let (x, y) = prior.sample_point(&mut rng);
                    raw += 1;
                    raw_valid += checker.check(&t.name, x, y).is_ok() as usize;
                }
            }
            assert!(raw_valid < raw, "{id}: every raw prior point was valid");
        }
    }
}

/// `grad_log_prob` against central differences of `log_prob_with` at three actions.
fn assert_gradient_matches_finite_differences(p: &Policy) {
    let theta = p.theta.clone();
    for &(tool, x, y) in &[(0usize, 130.0, 350.0), (1, 260.0, 180.0), (2, 455.0, 90.0)] {
        let g = p.grad_log_prob(tool, x, y);
        for i in 0..theta.len() {
            let h = 1e-5;
            let (mut up, mut down) = (theta.clone(), theta.clone());
            up[i] += h;
            down[i] -= h;
            let num = (p.log_prob_with(&up, tool, x, y) - p.log_prob_with(&down, tool, x, y)) / (2.0 * h);
            assert!((g[i] - num).abs() <= 1e-6 * (1.0 + num.abs()), "param {i}, tool {tool}: {} vs {num}", g[i]);
        }
    }
}

/// One plain update at (tool 1, 240, 210) with reward 0.8 is exactly theta += lr r grad.
fn assert_step_is_the_gradient(p: &mut Policy, lr: f64) {
    let g = p.grad_log_prob(1, 240.0, 210.0);
    let before = p.theta.clone();
    p.update(1, 240.0, 210.0, 0.8, &StepRule { lr, max_step: 0.5, natural: false, logit_scale: 1.0 });
    for i in 0..before.len() {
        assert!((p.theta[i] - (before[i] + lr * 0.8 * g[i])).abs() < 1e-12, "param {i}");
    }
}

#[test]
fn policy_gradient_matches_finite_differences() {
    let mut p = Policy::new(3, [300.0, 300.0], 50.0, (5.0, 300.0), (600.0, 600.0));
    // Unequal parameters, so that every term of the gradient matters.
    let theta = [0.3, 2.0, 7.5, 0.2, -0.4, -0.5, 5.0, 4.0, -0.1, 0.3, 0.1, 9.0, 1.5, 0.6, -0.8];
    p.theta.copy_from_slice(&theta);
    assert_gradient_matches_finite_differences(&p);
    // The update is that gradient: theta += lr r grad (no safeguard active for a near action).
    assert_step_is_the_gradient(&mut p, 0.01);
    // A rewarded action raises its own probability.
    let lp = p.log_prob(1, 240.0, 210.0);
    p.update(1, 240.0, 210.0, 1.0, &StepRule { lr: 0.2, max_step: 0.5, natural: true, logit_scale: 1.0 });
    assert!(p.log_prob(1, 240.0, 210.0) > lp);
}

/// The `raw` parameterisation (means and sds in px, plain steps): its gradient is the
/// analytic one, a step is exactly lr r grad, and on an imagined reward a px-scale mean
/// barely moves while the tool weights learn at the full rate.
#[test]
fn raw_policy_gradient_matches_finite_differences_and_moves_means_slowly() {
    let mut p = Policy::with_param(PolicyParam::Raw, 3, [300.0, 300.0], 50.0, (5.0, 300.0), (600.0, 600.0));
    assert_eq!((p.mean(0), p.sd(2)), ([300.0, 300.0], [50.0, 50.0]));
    let theta = [0.3, 280.0, 330.0, 40.0, 60.0, -0.5, 250.0, 200.0, 80.0, 30.0, 0.1, 410.0, 90.0, 55.0, 45.0];
    p.theta.copy_from_slice(&theta);
    assert_gradient_matches_finite_differences(&p);
    let before = p.theta.clone();
    assert_step_is_the_gradient(&mut p, 0.1);
    assert!((p.mean(1)[0] - 250.0).abs() < 0.01, "mean moved {} px", p.mean(1)[0] - 250.0);
    assert!(p.weights()[1] > 0.0 && (p.theta[5] - before[5]).abs() > 0.05, "the tool's logit learns");
}

/// Adam's first step moves every parameter with a gradient by the learning rate, towards the
/// action for a reward and away for a penalty, whatever the reward's size (the logits by
/// `logit_scale` times it), up to eps; a zero reward on fresh moments moves nothing.
#[test]
fn adam_steps_by_the_learning_rate_whatever_the_reward() {
    let fresh = || {
        let mut p = Policy::with_param(PolicyParam::Raw, 3, [300.0, 300.0], 50.0, (5.0, 300.0), (600.0, 600.0));
        p.set_optimizer(PolicyOptimizer::Adam);
        p
    };
    let rule = StepRule { lr: 10.0, max_step: 0.5, natural: false, logit_scale: 0.1 };
    let mut small = fresh();
    let mut large = fresh();
    small.update(1, 240.0, 410.0, 0.05, &rule);
    large.update(1, 240.0, 410.0, 1.0, &rule);
    for (a, b) in small.theta.iter().zip(&large.theta) {
        assert!((a - b).abs() < 1e-3, "{a} against {b}");
    }
    let m = small.mean(1);
    assert!((m[0] - 290.0).abs() < 1e-3 && (m[1] - 310.0).abs() < 1e-3, "mean {m:?}");
    // The far-off action widens the Gaussian by the same step; the other tools' Gaussians stay.
    assert!((small.sd(1)[0] - 60.0).abs() < 1e-3, "sd {:?}", small.sd(1));
    assert_eq!(small.mean(0), [300.0, 300.0]);
    assert!((small.theta[PER_TOOL] - 1.0).abs() < 1e-3, "logit {}", small.theta[PER_TOOL]);
    let mut away = fresh();
    away.update(1, 240.0, 410.0, -2.0, &rule);
    assert!((away.mean(1)[0] - 310.0).abs() < 1e-3);
    let mut zero = fresh();
    zero.update(1, 240.0, 410.0, 0.0, &rule);
    assert_eq!(zero.theta, fresh().theta);
    // Adam needs the raw parameterisation.
    let bad = AgentConfig {
        policy_optimizer: PolicyOptimizer::Adam,
        policy_param: PolicyParam::Scaled,
        ..AgentConfig::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("policy_optimizer"));
}

/// With `policy_tries`, a policy proposal whose draws all overlap the scene is spent: it
/// counts towards T with nothing imagined, and after T of them the model acts on the best
/// initial sample. Without it, the same policy's proposals fall back to the prior.
#[test]
fn spent_policy_proposals_count_towards_t() {
    let level = catalog::load("Falling_B").unwrap();
    let checker = PlacementChecker::new(&level);
    // A policy stuck inside the grey region under the container: every draw is refused.
    let stuck = AgentConfig {
        policy_mean: [300.0, 100.0],
        policy_sd: 5.0,
        epsilon: 0.0,
        threshold: 2.0,
        n_sims: 1,
        n_init_per_tool: 1,
        max_attempts: 1,
        ..AgentConfig::default()
    };
    let spent = AgentConfig { policy_tries: Some(1), ..stuck.clone() };
    let ev = events("Falling_B", Model::Ssup, &spent, 3);
    let sims_init = match &ev[2] {
        AgentEvent::PriorSample { sims, .. } => *sims,
        e => panic!("expected the third initial sample, got {e:?}"),
    };
    let proposals: Vec<_> = ev.iter().filter(|e| matches!(e, AgentEvent::Proposal { .. })).collect();
    assert_eq!(proposals.len(), spent.max_proposals);
    for p in &proposals {
        let AgentEvent::Proposal { tool, x, y, reward, source, sims, .. } = p else { unreachable!() };
        assert_eq!((*reward, *source, *sims), (0.0, Source::Policy, sims_init));
        assert!(checker.check(tool, *x, *y).is_err(), "{tool} at ({x}, {y}) should be refused");
    }
    let act = ev.iter().find_map(|e| match e {
        AgentEvent::Action { origin, sims, .. } => Some((*origin, *sims)),
        _ => None,
    });
    assert_eq!(act, Some((Origin::Initial, sims_init)));
    // Without `policy_tries` the proposals come from the prior and are imagined.
    let ev = events("Falling_B", Model::Ssup, &stuck, 3);
    assert!(ev
        .iter()
        .any(|e| matches!(e, AgentEvent::Proposal { source: Source::Prior, sims, .. } if *sims > sims_init)));
    assert!(AgentConfig::from_json(r#"{"policy_tries": 0}"#).is_err());
}

#[test]
fn same_seed_same_events_and_other_seed_other_events() {
    let cfg = small();
    let a = events("Basic", Model::Ssup, &cfg, 5);
    let b = events("Basic", Model::Ssup, &cfg, 5);
    assert_eq!(a, b);
    let c = events("Basic", Model::Ssup, &cfg, 6);
    assert_ne!(a, c);
    // Real attempts are the game's noiseless runs.
    let level = catalog::load("Basic").unwrap();
    for e in a.iter().chain(&c) {
        if let AgentEvent::Action { tool, x, y, solved, .. } = e {
            let o =
                vtools::simulate(&level, Some(&vtools::Action::new(tool.clone(), *x, *y)), &PhysicsConfig::default());
            assert_eq!(o.status.is_solved(), *solved, "{tool} at ({x}, {y})");
        }
    }
    // One JSON object per event, tagged by kind, readable back.
    for e in &a {
        let v: serde_json::Value = serde_json::from_str(&serde_json::to_string(e).unwrap()).unwrap();
        assert!(v["event"].is_string());
        let back: AgentEvent = serde_json::from_value(v).unwrap();
        assert_eq!(std::mem::discriminant(&back), std::mem::discriminant(e));
    }
}

#[test]
fn ssup_solves_basic_within_ten_attempts() {
    let level = catalog::load("Basic").unwrap();
    let mut solved = 0;
    for seed in 0..10 {
        let mut a = Agent::new(level.clone(), Model::Ssup, AgentConfig::default(), seed).unwrap();
        if let AgentEvent::Solved { attempts, .. } = a.run() {
            solved += (attempts <= 10) as usize;
        }
    }
    assert!(solved >= 9, "solved {solved} of 10");
}

#[test]
fn models_behave_as_named() {
    let cfg = small();
    for model in Model::ALL {
        assert_eq!(model.as_str().parse::<Model>().unwrap(), model);
        let ev = events("Launch_A", model, &cfg, 3);
        let count = |f: fn(&AgentEvent) -> bool| ev.iter().filter(|e| f(e)).count();
        let actions = count(|e| matches!(e, AgentEvent::Action { .. }));
        let samples = count(|e| matches!(e, AgentEvent::PriorSample { .. }));
        let imagined = count(|e| matches!(e, AgentEvent::Proposal { .. } | AgentEvent::Simulated { .. }));
        assert!(actions >= 1 && actions <= cfg.max_attempts);
        // no-sim scores its initial samples (its first placement is the best of them) and
        // imagines nothing after; no-update and guessing score none.
        assert_eq!(samples > 0, model.scores_initial_samples(), "{model}: scored initial samples");
        assert_eq!(imagined > 0, model.imagines(&cfg), "{model}: imagined proposals");
        if matches!(model, Model::NoPrior | Model::Guessing) {
            assert!(ev.iter().all(|e| !matches!(e, AgentEvent::Proposal { source: vtools::agent::Source::Prior, .. })));
        }
    }
    assert!("ssup-lite".parse::<Model>().is_err());
    // no-update keeps its starting policy whatever it sees.
    let mut a = Agent::new(catalog::load("Catapult").unwrap(), Model::NoUpdate, small(), 1).unwrap();
    let start = a.policy().clone();
    a.run();
    assert_eq!(*a.policy(), start);
    let mut b = Agent::new(catalog::load("Catapult").unwrap(), Model::Ssup, small(), 1).unwrap();
    b.run();
    assert_ne!(*b.policy(), start, "ssup learns");
}

/// The proposals (tool, x, y, reward) each action followed, and the action.
fn batches(ev: &[AgentEvent]) -> Vec<(Vec<(String, f64, f64, f64)>, (String, f64, f64))> {
    let mut out = Vec::new();
    let mut batch = Vec::new();
    for e in ev {
        match e {
            AgentEvent::Proposal { tool, x, y, reward, .. } => batch.push((tool.clone(), *x, *y, *reward)),
            AgentEvent::Action { tool, x, y, .. } => out.push((std::mem::take(&mut batch), (tool.clone(), *x, *y))),
            _ => {}
        }
    }
    out
}

/// The highest-rewarded proposal of a batch (the first of equals).
fn best_of(batch: &[(String, f64, f64, f64)]) -> &(String, f64, f64, f64) {
    batch.iter().fold(&batch[0], |b, p| if p.3 > b.3 { p } else { b })
}

#[test]
fn no_update_that_imagines_chooses_each_placement_from_a_fresh_scored_batch() {
    let cfg = AgentConfig { no_update_imagines: true, ..small() };
    let ev = events("Towers_A", Model::NoUpdate, &cfg, 5);
    assert!(ev.iter().all(|e| !matches!(e, AgentEvent::PriorSample { .. } | AgentEvent::Simulated { .. })));
    let runs = batches(&ev);
    assert!(!runs.is_empty());
    for (batch, (tool, x, y)) in &runs {
        assert!(
            !batch.is_empty() && batch.len() <= cfg.max_proposals,
            "one batch of at most T proposals per placement"
        );
        let cleared: Vec<_> = batch.iter().filter(|p| p.3 > cfg.threshold).collect();
        // The batch stops at the first proposal that clears the threshold, and the model acts
        // on the best of the batch; nothing from earlier batches is remembered.
        assert!(cleared.len() <= 1 && (cleared.is_empty() || std::ptr::eq(cleared[0], batch.last().unwrap())));
        let chosen = batch.iter().find(|p| (&p.0, p.1, p.2) == (tool, *x, *y)).expect("acts on one of its own batch");
        assert_eq!(chosen.3, best_of(batch).3, "the best of the batch");
    }
    // Off, the same model places fresh prior draws and imagines nothing.
    let off = events("Towers_A", Model::NoUpdate, &AgentConfig { no_update_imagines: false, ..small() }, 5);
    assert!(off.iter().all(|e| !matches!(e, AgentEvent::Proposal { .. })));
}

#[test]
fn no_update_reward_floor_scales_its_imagined_rewards_and_leaves_the_full_model_alone() {
    // Falling_B's no-action distance is about 17 px: with a 100 px floor the same imagined
    // run is worth 1 - d / 100 instead of 1 - d / 17. A threshold nothing clears keeps the
    // batches, and so the draws, the same under both floors.
    let level = || catalog::load("Falling_B").unwrap();
    let base = Agent::new(level(), Model::NoUpdate, small(), 0).unwrap().baseline().unwrap();
    assert!(base < 30.0, "no-action distance {base}");
    let floor = |b| AgentConfig { threshold: 1.0, no_update_reward_min_base: b, ..small() };
    let (own, wide) = (
        batches(&events("Falling_B", Model::NoUpdate, &floor(None), 2)),
        batches(&events("Falling_B", Model::NoUpdate, &floor(Some(100.0)), 2)),
    );
    assert_eq!(own.len(), wide.len());
    let mut compared = 0;
    for ((a, _), (b, _)) in own.iter().zip(&wide) {
        for (p, q) in a.iter().zip(b) {
            assert_eq!((&p.0, p.1, p.2), (&q.0, q.1, q.2), "the same draws");
            if p.3 < 1.0 && p.3 > -1.0 {
                // The same mean distance behind both rewards.
                assert!(((1.0 - p.3) * base - (1.0 - q.3) * 100.0).abs() < 1e-6, "{p:?} {q:?}");
                compared += 1;
            }
        }
    }
    assert!(compared > 0);
    // The full model reads `reward_min_base` only.
    let full = |b| events("Falling_B", Model::Ssup, &AgentConfig { no_update_reward_min_base: b, ..small() }, 2);
    assert_eq!(full(None), full(Some(100.0)));
}

#[test]
fn no_update_takes_its_own_number_of_proposals_and_the_full_model_its_own() {
    // A threshold nothing clears: every placement comes after exactly T proposals.
    let cfg = |t| AgentConfig { threshold: 1.0, max_proposals: 4, no_update_max_proposals: t, ..small() };
    let lens = |t| -> Vec<usize> {
        batches(&events("Catapult", Model::NoUpdate, &cfg(t), 1)).iter().map(|(b, _)| b.len()).collect()
    };
    let (own, shared) = (lens(Some(2)), lens(None));
    assert!(!own.is_empty() && own.iter().all(|&n| n == 2), "{own:?}");
    assert!(!shared.is_empty() && shared.iter().all(|&n| n == 4), "{shared:?}");
    // The full model reads `max_proposals` only.
    let full = |t| events("Catapult", Model::Ssup, &cfg(t), 1);
    assert_eq!(full(Some(2)), full(None));
}

#[test]
fn fallback_last_acts_on_the_last_proposal_and_best_on_the_best() {
    // A threshold no reward clears: every placement is the fallback after T proposals.
    let base = AgentConfig {
        no_update_imagines: true,
        threshold: 1.0,
        max_proposals: 4,
        no_update_max_proposals: None,
        ..small()
    };
    let last = AgentConfig { fallback: vtools::agent::Fallback::Last, ..base.clone() };
    let mut differs = 0;
    for seed in 0..4 {
        for (cfg, want_last) in [(&base, false), (&last, true)] {
            for (batch, (tool, x, y)) in batches(&events("Catapult", Model::NoUpdate, cfg, seed)) {
                assert_eq!(batch.len(), 4);
                let end = batch.last().unwrap();
                let best = best_of(&batch);
                let chosen = batch.iter().find(|p| (&p.0, p.1, p.2) == (&tool, x, y)).expect("one of the batch");
                if want_last {
                    assert_eq!((&end.0, end.1, end.2), (&tool, x, y), "the last proposal");
                    differs += usize::from(best.3 > end.3);
                } else {
                    assert_eq!(chosen.3, best.3, "the best proposal");
                }
            }
        }
    }
    assert!(differs > 0, "some last proposal was not the best, so the two rules were told apart");
}

#[test]
fn config_loads_with_defaults_and_rejects_unknown_fields() {
    let c = AgentConfig::from_json(r#"{"n_sims": 2, "threshold": 0.7}"#).unwrap();
    assert_eq!((c.n_sims, c.threshold), (2, 0.7));
    assert_eq!(c.max_attempts, AgentConfig::default().max_attempts);
    assert!(AgentConfig::from_json(r#"{"n_sim": 2}"#).is_err());
    assert!(AgentConfig::from_json(r#"{"n_sims": 0}"#).is_err());
    assert!(AgentConfig::from_json(r#"{"epsilon": 1.5}"#).is_err());
    let c = AgentConfig::from_json(r#"{"prior_under": "centre", "prior_under_reach": 2}"#).unwrap();
    assert_eq!((c.prior_under, c.prior_under_reach), (PriorUnder::Centre, 2.0));
    let c = AgentConfig::from_json(r#"{"prior_under": "below_bottom", "prior_reject_top": true}"#).unwrap();
    assert_eq!((c.prior_under, c.prior_reject_top), (PriorUnder::BelowBottom, true));
    assert_eq!(
        AgentConfig::from_json(r#"{"prior_under": "below_centre"}"#).unwrap().prior_under,
        PriorUnder::BelowCentre
    );
    assert!(!AgentConfig::default().prior_reject_top);
    let e = AgentConfig::from_json(r#"{"prior_under_reach": -1}"#).unwrap_err().to_string();
    assert!(e.contains("prior_under_reach"), "{e}");
    assert!(AgentConfig::from_json(r#"{"prior_under": "middle"}"#).unwrap_err().to_string().contains("prior_under"));
    let e = AgentConfig::from_json(r#"{"no_update_max_proposals": 0}"#).unwrap_err().to_string();
    assert!(e.contains("no_update_max_proposals must be at least 1"), "{e}");
    assert_eq!(AgentConfig::default().no_update_max_proposals, Some(3));
    let e = AgentConfig::from_json(r#"{"no_update_reward_min_base": 0}"#).unwrap_err().to_string();
    assert!(e.contains("no_update_reward_min_base must be positive"), "{e}");
    assert_eq!(
        AgentConfig::from_json(r#"{"no_update_reward_min_base": null}"#).unwrap().no_update_reward_min_base,
        None
    );
}

#[test]
fn sharded_eval_merges_into_the_unsharded_output() {
    let spec = |shard| EvalSpec {
        // Listed out of catalog order: catalog_order sorts them.
        levels: eval::catalog_order(&["Gap", "Basic"]).iter().map(|id| catalog::load(id).unwrap()).collect(),
        model: Model::Ssup,
        cfg: small(),
        physics: PhysicsConfig::default(),
        runs: 3,
        seed: 9,
        shard,
    };
    let whole = eval::eval(&spec(None), &|| {}).unwrap();
    let csv = whole.csv(small().max_attempts);
    let parts: Vec<(String, String)> = (0..2)
        .map(|i| {
            let r = eval::eval(&spec(Some(Shard { index: i, count: 2 })), &|| {}).unwrap();
            (format!("shard{i}.csv"), r.csv(small().max_attempts))
        })
        .collect();
    assert_ne!(parts[0].1, csv, "a shard holds only part of the runs");
    assert_eq!(eval::merge(&parts).unwrap(), csv);
    assert!(eval::merge(&[parts[0].clone(), parts[0].clone()]).is_err(), "duplicate runs are refused");
    // The authors' schema: k rows with TotalAttempts k if solved at k, else max rows of max.
    let (rows, _) = vtools::data::read_model_rows("m", &csv, false).unwrap();
    assert_eq!(rows[0].trial, "Basic");
    for r in &whole.runs {
        let mine: Vec<_> = rows.iter().filter(|x| x.trial == r.level && x.idx == r.idx as i64).collect();
        let total = if r.solved { r.attempts.len() } else { small().max_attempts };
        assert_eq!(mine.len(), r.attempts.len());
        assert!(mine.iter().enumerate().all(|(i, x)| x.attempt == i as i64 && x.total_attempts == total as i64));
        assert_eq!(r.solved || r.attempts.len() == small().max_attempts, true);
    }
    // `--origins`: the same rows with one more column naming where each placement came from.
    let with = whole.csv_with_origins(small().max_attempts);
    assert!(with.starts_with("Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY,Origin\n"));
    let origins = ["initial", "policy", "prior", "uniform", "counterfactual"];
    for (plain, line) in csv.lines().zip(with.lines()).skip(1) {
        let (head, origin) = line.rsplit_once(',').unwrap();
        assert_eq!(head, plain);
        assert!(origins.contains(&origin), "origin {origin:?}");
    }
    assert_eq!(csv.lines().count(), with.lines().count());
    let (again, _) = vtools::data::read_model_rows("m", &with, false).unwrap();
    assert_eq!(again.len(), rows.len(), "the extra column does not stop the authors' schema from loading");
    assert!("2/2".parse::<Shard>().is_err() && "1/0".parse::<Shard>().is_err() && "x".parse::<Shard>().is_err());
    assert_eq!(eval::run_seed(9, "Basic", 1), eval::run_seed(9, "Basic", 1));
    assert_ne!(eval::run_seed(9, "Basic", 1), eval::run_seed(9, "Gap", 1));
}

/// A fixture holds a header line and one JSON line per event, compared as text (bit-exact
/// floats). Regenerate them after a physics change with
/// `VTOOLS_BLESS=1 cargo test --release --test agent _events_match_fixture`.
fn check_fixture(file: &str, cfg: &AgentConfig) {
    let path = format!("{}/tests/fixtures/{file}", env!("CARGO_MANIFEST_DIR"));
    let header = agent_fixtures::header(cfg);
    let lines: Vec<String> =
        events("Basic", Model::Ssup, cfg, 7).iter().map(|e| serde_json::to_string(e).unwrap()).collect();
    let text = format!("{header}\n{}\n", lines.join("\n"));
    if std::env::var_os("VTOOLS_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap();
    assert!(want.starts_with(&format!("{header}\n")), "{file} was made with another configuration");
    assert_eq!(text, want, "events differ from {file} (physics changed? see the comment above)");
}

#[test]
fn native_events_match_fixture() {
    check_fixture("agent_basic.jsonl", &agent_fixtures::fixture_config());
}

#[test]
fn native_scene_noise_events_match_fixture() {
    check_fixture("agent_basic_scene_noise.jsonl", &agent_fixtures::scene_noise_fixture_config());
}

#[test]
fn reward_normaliser_is_the_point_distance_to_the_container_opening() {
    // Basic without a tool: the ball rests on the table at its start, (100, 215); the
    // container's opening runs from (330, 100) to (375, 100). The authors' distance is from
    // the ball's centre to that segment, not from its shape to the container's region.
    let a = Agent::new(catalog::load("Basic").unwrap(), Model::Ssup, small(), 1).unwrap();
    let want = (230.0f64 * 230.0 + 115.0 * 115.0).sqrt();
    let got = a.baseline().unwrap();
    assert!((got - want).abs() < 0.5, "baseline {got}, expected about {want}");
}

/// Events of a run with paths recorded, and the same run without.
fn recorded_and_plain(level: &str, seed: u64) -> (AgentConfig, Vec<AgentEvent>, Vec<AgentEvent>) {
    let cfg = AgentConfig { record_paths: true, ..small() };
    let with = events(level, Model::Ssup, &cfg, seed);
    let without = events(level, Model::Ssup, &small(), seed);
    (cfg, with, without)
}

#[test]
fn recorded_paths_are_the_imagined_goal_object_positions() {
    use vtools::agent::reward::{point_goal_distance, reward, Clamp, RunMeasure};
    let level = catalog::load("Basic").unwrap();
    let (cfg, with, without) = recorded_and_plain("Basic", 4);
    let base = Agent::new(level.clone(), Model::Ssup, cfg.clone(), 4).unwrap().baseline().unwrap();
    let opening: Vec<vtools::geom::Vec2> = level.object("Goal").unwrap().region().unwrap().to_vec();
    let clamp = Clamp { min_base: cfg.reward_min_base, floor: cfg.reward_floor };
    let mut scored = 0;
    assert_eq!(with.len(), without.len(), "recording does not change the run");
    for (e, plain) in with.iter().zip(&without) {
        let (paths, r) = match e {
            AgentEvent::PriorSample { paths, reward, .. }
            | AgentEvent::Proposal { paths, reward, .. }
            | AgentEvent::Simulated { paths, reward, .. } => (paths, *reward),
            _ => {
                assert_eq!(e, plain);
                continue;
            }
        };
        scored += 1;
        // Without recording: the same event, and no "paths" key in its JSON.
        let plain_json: serde_json::Value = serde_json::to_value(plain).unwrap();
        assert!(plain_json.get("paths").is_none(), "{plain_json}");
        let mut stripped: serde_json::Value = serde_json::to_value(e).unwrap();
        stripped.as_object_mut().unwrap().remove("paths");
        assert_eq!(stripped, plain_json);
        // One path per noisy simulation (Basic has one goal object), starting where the ball
        // starts, one point per 0.1 s tick, at most the 20 s horizon.
        assert_eq!(paths.len(), cfg.n_sims);
        let mut total = 0.0;
        for p in paths {
            assert_eq!(p[0], [100.0, 215.0]);
            assert!(p.len() >= 2 && p.len() <= 201, "{} points", p.len());
            // Steps of a falling ball: well under 100 px per tick.
            assert!(p.windows(2).all(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) < 100.0));
            let d_min = p
                .iter()
                .map(|q| point_goal_distance(&opening, vtools::geom::Vec2::new(q[0], q[1]), true))
                .fold(f64::INFINITY, f64::min);
            let m = RunMeasure {
                d_min,
                d_start: d_min,
                d_min_each: vec![],
                d_start_each: vec![],
                solved: false,
                paths: vec![],
            };
            total += reward(&m, Some(base), clamp);
        }
        // The event's reward is the mean reward of those paths.
        assert!((total / cfg.n_sims as f64 - r).abs() < 1e-9, "reward {r} vs {}", total / cfg.n_sims as f64);
    }
    assert!(scored >= 4);
}

#[test]
fn events_policy_state_and_config_are_plain_json() {
    let level = catalog::load("Catapult").unwrap();
    let cfg = AgentConfig { record_paths: true, ..small() };
    let mut a = Agent::new(level.clone(), Model::Ssup, cfg.clone(), 2).unwrap();
    let start = a.policy_state();
    assert_eq!(start.tools.len(), 3);
    for (t, name) in start.tools.iter().zip(level.tool_names()) {
        assert_eq!(t.tool, name);
        assert!((t.weight - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!((t.mean, t.sd), (cfg.policy_mean, [cfg.policy_sd, cfg.policy_sd]));
    }
    loop {
        let e = a.step();
        let v: serde_json::Value = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
        assert!(v["event"].is_string());
        if let Some(p) = v.get("paths") {
            // Catapult's goal object is one ball: one path of [x, y] pairs per simulation.
            let p = p.as_array().unwrap();
            assert_eq!(p.len(), cfg.n_sims);
            assert!(p.iter().all(|path| path.as_array().unwrap().iter().all(|q| q.as_array().unwrap().len() == 2)));
        }
        // Reads back into the same event (compared as JSON values: serde_json's default float
        // parsing may differ from the printed value in the last bit).
        let back = serde_json::from_value::<AgentEvent>(v.clone()).unwrap();
        assert_eq!(std::mem::discriminant(&back), std::mem::discriminant(&e));
        assert_eq!(serde_json::to_value(&back).unwrap(), v);
        if e.is_terminal() {
            break;
        }
    }
    // The policy state after learning: what the policy says, weights summing to 1.
    let s = a.policy_state();
    let v = serde_json::to_value(&s).unwrap();
    let tools = v["tools"].as_array().unwrap();
    assert_eq!(tools.len(), 3);
    let w: f64 = tools.iter().map(|t| t["weight"].as_f64().unwrap()).sum();
    assert!((w - 1.0).abs() < 1e-12);
    for (k, t) in tools.iter().enumerate() {
        assert_eq!(t["tool"], level.tools[k].name.as_str());
        assert_eq!(t["mean"][0].as_f64().unwrap(), a.policy().mean(k)[0]);
        assert_eq!(t["sd"][1].as_f64().unwrap(), a.policy().sd(k)[1]);
    }
    assert_ne!(s, start, "ssup learnt something on Catapult");
    // The config round-trips through plain JSON, imagination overrides included.
    let mut c = AgentConfig::default();
    c.imagination.rest_speed = Some(3.0);
    c.record_paths = true;
    let text = serde_json::to_string(&c).unwrap();
    assert_eq!(AgentConfig::from_json(&text).unwrap(), c);
    assert!(AgentConfig::from_json(r#"{"imagination": {"rest_sped": 1}}"#).is_err());
    assert!(AgentConfig::from_json(r#"{"imagination": {"horizon_s": 0}}"#).is_err());
}

#[test]
fn real_attempts_use_the_game_physics_whatever_the_imagination() {
    // A crude mental simulator (2 s horizon, eager rest exit, 2 solver iterations) changes
    // what is imagined, never what happens when the model acts.
    let mut cfg = small();
    cfg.imagination.horizon_s = Some(2.0);
    cfg.imagination.rest_speed = Some(20.0);
    cfg.imagination.rest_ticks = Some(1);
    cfg.imagination.pgs_iterations = Some(2);
    let level = catalog::load("Basic").unwrap();
    let crude = events("Basic", Model::Ssup, &cfg, 5);
    assert_ne!(crude, events("Basic", Model::Ssup, &small(), 5), "the imagination matters");
    let mut acted = 0;
    for e in &crude {
        if let AgentEvent::Action { tool, x, y, solved, .. } = e {
            let o =
                vtools::simulate(&level, Some(&vtools::Action::new(tool.clone(), *x, *y)), &PhysicsConfig::default());
            assert_eq!(o.status.is_solved(), *solved, "{tool} at ({x}, {y})");
            acted += 1;
        }
    }
    assert!(acted >= 1);
}

/// The world is deterministic, so placing the same tool at the same point twice can only
/// fail twice: no run repeats an action. Bridge is where the counterfactual imagining of the
/// other tools at a failed point used to bring a tried action back as the best candidate.
/// Under `memory: forget` a tried action leaves the memory, so no run repeats one; the
/// no-update model starts every placement from a fresh batch, so it never repeats either.
#[test]
fn forgetting_memories_never_repeat_an_action() {
    let base = AgentConfig { n_sims: 2, n_init_per_tool: 1, max_proposals: 2, ..AgentConfig::default() };
    let forget = AgentConfig { memory: MemoryRule::Forget, ..base.clone() };
    let mut acted = 0;
    for (model, cfg) in [(Model::Ssup, &forget), (Model::NoPrior, &forget), (Model::NoUpdate, &base)] {
        for seed in 0..6 {
            let ev = events("Bridge", model, cfg, seed);
            let mut seen: Vec<(String, f64, f64)> = Vec::new();
            for e in &ev {
                if let AgentEvent::Action { tool, x, y, attempt, repeat, .. } = e {
                    let key = (tool.clone(), *x, *y);
                    assert!(!seen.contains(&key), "{model} seed {seed}: attempt {attempt} repeats {key:?}");
                    assert!(!repeat, "{model} seed {seed}: attempt {attempt} flagged as a repeat");
                    seen.push(key);
                }
            }
            acted += seen.len();
        }
    }
    assert!(acted > 18 * 3, "the runs made few attempts ({acted}): the test would not see repeats");
}

/// A memory that keeps tried actions (`average`) brings a failed one back once the
/// alternatives score worse, but `exclude_last` never takes the one just tried: repeats
/// happen (on Table_B, which the model rarely solves), never twice in a row, and each is
/// flagged `repeat` with the origin of the action it repeats.
#[test]
fn kept_memories_repeat_actions_but_never_twice_in_a_row() {
    let cfg = AgentConfig {
        n_sims: 2,
        n_init_per_tool: 1,
        max_proposals: 2,
        memory: MemoryRule::Average,
        exclude_last: true,
        act_on: ActOn::Best,
        failure_value: Some(0.0),
        ..AgentConfig::default()
    };
    let mut repeats = 0;
    for model in [Model::Ssup, Model::NoSim] {
        for seed in 0..6 {
            let ev = events("Table_B", model, &cfg, seed);
            let mut seen: Vec<((String, f64, f64), Origin)> = Vec::new();
            for e in &ev {
                if let AgentEvent::Action { tool, x, y, attempt, repeat, origin, .. } = e {
                    let key = (tool.clone(), *x, *y);
                    if let Some((last, _)) = seen.last() {
                        assert_ne!(*last, key, "{model} seed {seed}: attempt {attempt} repeats the one before");
                    }
                    let earlier = seen.iter().find(|(k, _)| *k == key);
                    assert_eq!(*repeat, earlier.is_some(), "{model} seed {seed}: attempt {attempt}");
                    if let Some((_, o)) = earlier {
                        assert_eq!(o, origin, "a repeat keeps the origin of its first try");
                        repeats += 1;
                    }
                    seen.push((key, *origin));
                }
            }
        }
    }
    assert!(repeats >= 6, "{repeats} repeats in 12 runs of Table_B");
}

/// With `act_on: best` the first placement is the best-scored of everything imagined so
/// far, the initial prior samples included, and never below the threshold unless
/// `max_proposals` passed; with `proposal` it is the proposal that crossed the threshold.
#[test]
fn acting_on_the_best_takes_the_best_scored_candidate() {
    for (act_on, level) in [(ActOn::Best, "Falling_A"), (ActOn::Best, "Chaining"), (ActOn::Proposal, "Falling_A")] {
        let cfg = AgentConfig { act_on, max_attempts: 1, ..AgentConfig::default() };
        for seed in 0..4 {
            let ev = events(level, Model::Ssup, &cfg, seed);
            let mut scored: Vec<(String, f64, f64, f64)> = Vec::new();
            for e in &ev {
                match e {
                    AgentEvent::PriorSample { tool, x, y, reward, .. }
                    | AgentEvent::Proposal { tool, x, y, reward, .. } => scored.push((tool.clone(), *x, *y, *reward)),
                    AgentEvent::Action { tool, x, y, reason, origin, .. } => {
                        let best = scored.iter().map(|c| c.3).fold(f64::MIN, f64::max);
                        let chosen = scored.iter().find(|c| c.0 == *tool && c.1 == *x && c.2 == *y).unwrap();
                        if act_on == ActOn::Best {
                            assert_eq!(chosen.3, best, "{level} seed {seed}: acted on {chosen:?}, best {best}");
                        } else if *reason == Reason::Threshold {
                            assert_eq!(chosen, scored.last().unwrap(), "{level} seed {seed}");
                            assert_ne!(*origin, Origin::Initial);
                        }
                        if *reason == Reason::Threshold {
                            assert!(best > cfg.threshold);
                        }
                        break;
                    }
                    _ => {}
                }
            }
        }
    }
}

/// `memory_first: first_placement` acts, before any proposal, on the best initial sample
/// when one clears the threshold (so Falling_A's first placement is a scored prior sample
/// whenever one scored above 0.7), and proposes as before when none does.
#[test]
fn memory_first_acts_on_a_good_initial_sample_before_proposing() {
    let cfg = AgentConfig { memory_first: MemoryFirst::FirstPlacement, max_attempts: 1, ..AgentConfig::default() };
    let (mut from_memory, mut proposed) = (0, 0);
    for level in ["Falling_A", "Chaining"] {
        for seed in 0..4 {
            let ev = events(level, Model::Ssup, &cfg, seed);
            let mut initial: Vec<(String, f64, f64, f64)> = Vec::new();
            let mut proposals_before_first = 0;
            for e in &ev {
                match e {
                    AgentEvent::PriorSample { tool, x, y, reward, .. } => initial.push((tool.clone(), *x, *y, *reward)),
                    AgentEvent::Proposal { .. } => proposals_before_first += 1,
                    AgentEvent::Action { tool, x, y, origin, reason, .. } => {
                        let best = initial.iter().map(|c| c.3).fold(f64::MIN, f64::max);
                        if best > cfg.threshold {
                            assert_eq!(proposals_before_first, 0, "{level} seed {seed}: proposed past a good sample");
                            assert_eq!(*origin, Origin::Initial, "{level} seed {seed}");
                            assert_eq!(*reason, Reason::Threshold);
                            let chosen = initial.iter().find(|c| c.0 == *tool && c.1 == *x && c.2 == *y).unwrap();
                            assert_eq!(chosen.3, best, "{level} seed {seed}: not the best initial sample");
                            from_memory += 1;
                        } else {
                            assert!(proposals_before_first > 0, "{level} seed {seed}: acted with nothing above 0.7");
                            proposed += 1;
                        }
                        break;
                    }
                    _ => {}
                }
            }
        }
    }
    assert!(from_memory > 0 && proposed > 0, "{from_memory} runs from memory, {proposed} proposed: both must occur");
}

/// `edge` draws y at a half-normal distance from the object's top or bottom, and sliding
/// moves a colliding point away from the object until it fits: on Prevention_A a tool drawn
/// under the blocker settles in the slot between the blocker and the wall tops, where the
/// level is solved (the only points below the blocker where the tall tool fits).
#[test]
fn edge_prior_with_sliding_settles_tools_just_clear_of_objects() {
    let physics = PhysicsConfig::default();
    let level = catalog::load("Prevention_A").unwrap();
    let checker = PlacementChecker::new(&level);
    let prior = Prior::new(&level, &physics, 20.0, PriorY::Edge, 30.0).unwrap();
    let blocker = prior.objects.iter().find(|o| o.name == "Blocker").unwrap().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut side = [0usize; 2];
    for _ in 0..400 {
        let (x, y, s) = prior.sample_point_side(&mut rng);
        let o = prior.objects.iter().find(|o| x >= o.x_min - 20.0 && x <= o.x_max + 20.0).unwrap();
        assert!(s == 1.0 || s == -1.0);
        assert!(if s > 0.0 { y >= o.y_max.min(600.0) } else { y <= o.y_min }, "({x}, {y}) on the wrong side");
        side[(s > 0.0) as usize] += 1;
    }
    assert!(side[0] > 120 && side[1] > 120, "above and below equally often: {side:?}");
    // Tool obj1 (20 x 80) under the blocker (x 465..495, y 400..490): sliding finds the slot.
    let slide = Proposer::Prior(prior.clone().with_slide(1.0));
    let plain = Proposer::Prior(prior.clone());
    let under = |p: &Proposer, rng: &mut ChaCha8Rng| {
        let mut n = 0;
        for _ in 0..300 {
            let (x, y) = p.sample_valid(rng, &checker, "obj1", 1).unwrap_or((0.0, 0.0));
            if x >= blocker.x_min - 20.0 && x <= blocker.x_max + 20.0 && y > 300.0 && y < blocker.y_min {
                assert!(checker.check("obj1", x, y).is_ok());
                n += 1;
            }
        }
        n
    };
    let (with, without) = (under(&slide, &mut rng), under(&plain, &mut rng));
    assert!(
        with as f64 > 1.5 * without.max(10) as f64,
        "sliding puts tools under the blocker: {with} vs {without} of 300"
    );
}

/// `prior_clearance` moves a drawn point so the tool lies wholly on its side of the object
/// and inside the scene, that many px clear: on Prevention_A the tall tool drawn just under
/// the blocker lands flush under it (top at 397, where the authors' model's placements sit
/// and where the level is solved), one drawn on the blocker lands flush on top (bottom at
/// 493); without clearance neither height is ever drawn.
#[test]
fn clearance_puts_tools_flush_against_their_object() {
    let physics = PhysicsConfig::default();
    let level = catalog::load("Prevention_A").unwrap();
    let checker = PlacementChecker::new(&level);
    let count = |clearance: f64| {
        let prior = Prior::new(&level, &physics, 20.0, PriorY::Gaussian, 200.0).unwrap().with_clearance(clearance);
        let p = Proposer::Prior(prior);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (mut under, mut over) = (0, 0);
        for _ in 0..600 {
            let (x, y) = p.sample_valid(&mut rng, &checker, "obj1", 1000).unwrap();
            assert!(checker.check("obj1", x, y).is_ok());
            if clearance > 0.0 {
                // obj1 spans y - 40 .. y + 40: inside the scene, `clearance` px from its edges.
                assert!(y - 40.0 >= clearance - 1e-9 && y + 40.0 <= 600.0 - clearance + 1e-9, "y = {y}");
            }
            under += ((y - 357.0).abs() < 1e-6 && (445.0..=515.0).contains(&x)) as usize;
            over += ((y - 533.0).abs() < 1e-6 && (445.0..=515.0).contains(&x)) as usize;
        }
        (under, over)
    };
    let (under, over) = count(3.0);
    assert!(under >= 15 && over >= 15, "flush under / on the blocker: {under} / {over} of 600");
    assert_eq!(count(0.0), (0, 0));
}

/// `prior_x_margin_right` widens the objects' x-extent on the right alone (the authors'
/// model's placements stop at a movable object's right edge); `mixed` draws y by the
/// `gaussian` or the `above_below` rule, half the time each.
#[test]
fn prior_margins_are_one_sided_and_mixed_y_mixes_both_rules() {
    let physics = PhysicsConfig::default();
    // Basic's one movable object is the ball: x 85 to 115, y 200 to 230.
    let level = catalog::load("Basic").unwrap();
    let prior = Prior::new(&level, &physics, 20.0, PriorY::Gaussian, 200.0).unwrap().with_right_margin(0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let xs: Vec<f64> = (0..2000).map(|_| prior.sample_point(&mut rng).0).collect();
    assert!(xs.iter().all(|&x| (65.0..=115.0).contains(&x)), "x outside 65..115");
    // 20 of the range's 50 px lie left of the ball: 800 of 2000 expected.
    let left = xs.iter().filter(|&&x| x < 85.0).count();
    assert!((700..900).contains(&left), "{left} of 2000 left of the ball");
    assert!(prior.near_object(66.0) && !prior.near_object(116.0));

    let low = |rule: PriorY| {
        let p = Prior::new(&level, &physics, 20.0, rule, 200.0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        (0..20000).filter(|_| p.sample_point(&mut rng).1 < 50.0).count() as f64 / 20000.0
    };
    // Below y = 50: about 7.6% of truncated N(215, 200), 12.5% of uniform below or above.
    let (g, a, m) = (low(PriorY::Gaussian), low(PriorY::AboveBelow), low(PriorY::Mixed));
    assert!(a - g > 0.03, "gaussian {g} vs above_below {a}");
    assert!((m - (g + a) / 2.0).abs() < 0.01, "mixed {m} is not half of each ({g}, {a})");
}

/// `vtools agent LEVEL | head -1` must end quietly: a reader that stops early is not an
/// error. The read end is closed before the agent writes, so its first line hits a closed
/// pipe (`println!` would panic there and exit 101).
#[cfg(not(target_arch = "wasm32"))]
#[test]
fn cli_exits_quietly_when_stdout_closes() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_vtools"))
        .args(["agent", "Basic", "--seed", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}, stderr: {err}", out.status.code());
    assert!(!err.contains("panicked"), "{err}");
}

/// `below` draws y from N(object centre, sd) without truncation: a tool overlapping its
/// object goes `prior_clearance` px under it (never on top, where `gaussian` with clearance
/// puts the draws above the object's centre) and one reaching out of the scene comes back
/// inside. On Prevention_A the tall tool obj1 (20 x 80) lands flush under the blocker
/// (y 400 - 3 - 40 = 357, the authors' model's height there); with the right margin 0 no
/// draw passes an object's right edge; draws above the scene are rejected.
#[test]
fn below_prior_puts_overlapping_draws_under_their_object() {
    let physics = PhysicsConfig::default();
    let level = catalog::load("Prevention_A").unwrap();
    let checker = PlacementChecker::new(&level);
    let count = |rule: PriorY| {
        let prior = Prior::new(&level, &physics, 20.0, rule, 200.0)
            .unwrap()
            .with_clearance(3.0)
            .with_right_margin(0.0)
            .with_reject_above(true);
        let x_max = prior.objects.iter().map(|o| o.x_max).fold(f64::MIN, f64::max);
        let p = Proposer::Prior(prior);
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut under, mut over) = (0, 0);
        for _ in 0..1000 {
            let (x, y) = p.sample_valid(&mut rng, &checker, "obj1", 1000).unwrap();
            assert!(checker.check("obj1", x, y).is_ok());
            assert!(x <= x_max + 1e-9, "x = {x} right of every object");
            assert!((43.0 - 1e-9..=557.0 + 1e-9).contains(&y), "y = {y} outside the scene's clear band");
            let on_blocker = (445.0..=495.0).contains(&x);
            under += (on_blocker && (y - 357.0).abs() < 1e-9) as usize;
            over += (on_blocker && (y - 533.0).abs() < 1e-9) as usize;
        }
        (under, over)
    };
    let (under, over) = count(PriorY::Below);
    assert!(under >= 100 && over == 0, "below: {under} flush under, {over} flush on the blocker of 1000");
    let (g_under, g_over) = count(PriorY::Gaussian);
    assert!(g_under >= 30 && g_over >= 30, "gaussian: {g_under} under, {g_over} on the blocker of 1000");
}

/// The `below` prior with 3 px clearance, no right margin and points above the scene redrawn,
/// for the tests of one rule at a time.
fn below_prior(level: &vtools::level::Level, physics: &PhysicsConfig) -> Prior {
    Prior::new(level, physics, 20.0, PriorY::Below, 200.0)
        .unwrap()
        .with_clearance(3.0)
        .with_right_margin(0.0)
        .with_reject_above(true)
}

/// `prior_under: "centre"` sends a draw under its object only when the tool's box holds the
/// object's centre (widened by `reach` tool half-widths): on Prevention_A the plank obj3
/// (56 x 4) then rarely lands flush under the blocker (y 400 - 3 - 2 = 395), where
/// `overlap` puts it often (275 against 7 of 1000 draws with seed 9), and obj1 (20 x 80)
/// lands under it (y 357) only with its middle within 10 px (reach 1) or 20 px (reach 2) of
/// the blocker's centre x, 480.
#[test]
fn centre_rule_sends_only_draws_level_with_the_centre_under_the_object() {
    let physics = PhysicsConfig::default();
    let level = catalog::load("Prevention_A").unwrap();
    let checker = PlacementChecker::new(&level);
    let draws = |under: PriorUnder, reach: f64, tool: &str, flush: f64| {
        let prior = below_prior(&level, &physics).with_under(under, reach);
        let p = Proposer::Prior(prior);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        (0..1000)
            .map(|_| p.sample_valid(&mut rng, &checker, tool, 1000).unwrap())
            .filter(|&(x, y)| (440.0..=500.0).contains(&x) && (y - flush).abs() < 1e-9)
            .map(|(x, _)| x)
            .collect::<Vec<f64>>()
    };
    let overlap = draws(PriorUnder::Overlap, 1.0, "obj3", 395.0).len();
    let centre = draws(PriorUnder::Centre, 1.0, "obj3", 395.0).len();
    assert!(
        overlap >= 100 && centre * 10 <= overlap,
        "plank flush under the blocker: overlap {overlap}, centre {centre} of 1000"
    );
    for reach in [1.0, 2.0] {
        let xs = draws(PriorUnder::Centre, reach, "obj1", 357.0);
        assert!(xs.len() >= 10, "reach {reach}: only {} of 1000 under the blocker", xs.len());
        let far = xs.iter().map(|x| (x - 480.0).abs()).fold(0.0, f64::max);
        assert!(far <= 10.0 * reach + 1e-9, "reach {reach}: a tool {far} px from the centre went under");
        assert!(reach == 1.0 || far > 10.0, "reach 2 never used its wider reach ({far} px)");
    }
}

/// `below_centre` and `below_bottom` move an overlapping draw under its object only when the
/// tool's point lies below the object's centre (bottom edge); the other overlapping draws are
/// resampled. On Prevention_A (blocker y 400-490, centre 445) obj1 (20 x 80) goes flush under
/// the blocker (y 357) less often under each rule than under `overlap`, the plank obj3 (56 x 4,
/// flush at 395) almost never under `below_bottom` (it overlaps only with its point within the
/// blocker's height).
#[test]
fn below_rules_send_only_draws_under_the_centre_or_the_bottom_under_the_object() {
    let physics = PhysicsConfig::default();
    let level = catalog::load("Prevention_A").unwrap();
    let checker = PlacementChecker::new(&level);
    let flush = |under: PriorUnder, tool: &str, flush: f64| {
        let prior = below_prior(&level, &physics).with_under(under, 1.0);
        let p = Proposer::Prior(prior);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        (0..1000)
            .map(|_| p.sample_valid(&mut rng, &checker, tool, 1000).unwrap())
            .filter(|&(x, y)| (440.0..=500.0).contains(&x) && (y - flush).abs() < 1e-9)
            .count()
    };
    let (o1, c1, b1) = (
        flush(PriorUnder::Overlap, "obj1", 357.0),
        flush(PriorUnder::BelowCentre, "obj1", 357.0),
        flush(PriorUnder::BelowBottom, "obj1", 357.0),
    );
    assert!(
        o1 >= 100 && c1 >= 30 && b1 >= 30,
        "obj1 flush under the blocker: overlap {o1}, below_centre {c1}, below_bottom {b1}"
    );
    assert!(c1 * 10 <= o1 * 8 && b1 * 10 <= o1 * 8, "obj1: overlap {o1}, below_centre {c1}, below_bottom {b1}");
    let (o3, b3) = (flush(PriorUnder::Overlap, "obj3", 395.0), flush(PriorUnder::BelowBottom, "obj3", 395.0));
    assert!(o3 >= 100 && b3 * 10 <= o3, "plank flush under the blocker: overlap {o3}, below_bottom {b3}");
}

/// `prior_reject_top`: a tool reaching above the scene is resampled instead of being moved
/// 3 px under the ceiling. On Prevention_A obj1 (half-height 40) lands at y 557 often by
/// default and never with the rule, and every draw still lies inside the scene.
#[test]
fn reject_top_resamples_tools_reaching_above_the_scene() {
    let physics = PhysicsConfig::default();
    let level = catalog::load("Prevention_A").unwrap();
    let checker = PlacementChecker::new(&level);
    let draws = |reject_top: bool| {
        let prior = below_prior(&level, &physics).with_reject_top(reject_top);
        let p = Proposer::Prior(prior);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        (0..1000).map(|_| p.sample_valid(&mut rng, &checker, "obj1", 1000).unwrap()).collect::<Vec<_>>()
    };
    let at_ceiling = |v: &[(f64, f64)]| v.iter().filter(|&&(_, y)| (y - 557.0).abs() < 1e-9).count();
    let (clamped, rejected) = (draws(false), draws(true));
    assert!(at_ceiling(&clamped) >= 50, "default: {} of 1000 under the ceiling", at_ceiling(&clamped));
    assert_eq!(at_ceiling(&rejected), 0);
    assert!(rejected.iter().all(|&(_, y)| y + 40.0 <= 599.0), "a tool reaches above the scene");
}

/// Each `reward_norm` divides d_min by its own distance: `no_action` by the no-action run's
/// d_min, `start` by the distance at the start, `start_each` per goal object (the best one
/// counts); a solved run is worth 1 and rewards stop at the floor.
#[test]
fn reward_norms_divide_by_their_own_distance() {
    use vtools::agent::reward::{reward_with, Clamp, Norm, RunMeasure};
    let clamp = Clamp { min_base: 1.0, floor: -1.0 };
    let m = RunMeasure {
        d_min: 50.0,
        d_start: 200.0,
        d_min_each: vec![50.0, 10.0],
        d_start_each: vec![200.0, 100.0],
        solved: false,
        paths: vec![],
    };
    assert_eq!(reward_with(&m, Some(100.0), clamp, Norm::NoAction), 0.5);
    assert_eq!(reward_with(&m, None, clamp, Norm::NoAction), 0.75, "no baseline: the start");
    assert_eq!(reward_with(&m, Some(100.0), clamp, Norm::Start), 0.75);
    assert_eq!(reward_with(&m, Some(100.0), clamp, Norm::StartEach), 0.9);
    let far = RunMeasure { d_min: 500.0, ..m.clone() };
    assert_eq!(reward_with(&far, Some(100.0), clamp, Norm::NoAction), -1.0);
    let solved = RunMeasure { solved: true, ..far };
    for norm in [Norm::NoAction, Norm::Start, Norm::StartEach] {
        assert_eq!(reward_with(&solved, Some(100.0), clamp, norm), 1.0);
    }
}

#[test]
fn policy_init_moves_each_gaussian_to_its_initial_samples() {
    use vtools::agent::PolicyInit;
    for init in [PolicyInit::BestSample, PolicyInit::SampleMean] {
        let cfg = AgentConfig { n_init_per_tool: 3, policy_init: init, ..small() };
        let level = catalog::load("Catapult").unwrap();
        let tools = level.tools.len();
        let mut a = Agent::new(level, Model::Ssup, cfg.clone(), 5).unwrap();
        let mut samples: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); tools];
        let names: Vec<String> = a.level().tool_names();
        for _ in 0..3 * tools {
            match a.step() {
                AgentEvent::PriorSample { tool, x, y, reward, .. } => {
                    samples[names.iter().position(|n| *n == tool).unwrap()].push((x, y, reward))
                }
                e => panic!("expected an initial sample, got {e:?}"),
            }
        }
        let state = a.policy_state();
        for (k, s) in samples.iter().enumerate() {
            let want = match init {
                // The first of equals, as the memory's best.
                PolicyInit::BestSample => {
                    let b = s.iter().fold(s[0], |b, c| if c.2 > b.2 { *c } else { b });
                    [b.0, b.1]
                }
                _ => [s.iter().map(|c| c.0).sum::<f64>() / 3.0, s.iter().map(|c| c.1).sum::<f64>() / 3.0],
            };
            assert_eq!(state.tools[k].mean, want, "{init:?}, tool {k}");
            assert_eq!(state.tools[k].sd, [cfg.policy_sd; 2]);
        }
    }
    // The default leaves the policy where it starts (up to the initial samples' small steps).
    let mut a = Agent::new(catalog::load("Catapult").unwrap(), Model::Ssup, small(), 5).unwrap();
    for _ in 0..3 {
        a.step();
    }
    for t in a.policy_state().tools {
        assert!((t.mean[0] - 300.0).abs() < 5.0 && (t.mean[1] - 300.0).abs() < 5.0, "{t:?}");
    }
}

/// The reward an event reports (imagined or real), if it has one.
fn event_reward(e: &AgentEvent) -> Option<f64> {
    match e {
        AgentEvent::PriorSample { reward, .. }
        | AgentEvent::Proposal { reward, .. }
        | AgentEvent::Simulated { reward, .. }
        | AgentEvent::Action { reward, .. } => Some(*reward),
        _ => None,
    }
}

/// Counts (prior, policy) proposals made before and after the first reward above `v`.
fn proposal_sources(events: &[AgentEvent], v: f64) -> [[usize; 2]; 2] {
    use vtools::agent::Source;
    let mut seen = false;
    let mut n = [[0; 2]; 2];
    for e in events {
        if let AgentEvent::Proposal { source, .. } = e {
            n[seen as usize][(*source == Source::Policy) as usize] += 1;
        }
        seen |= event_reward(e).is_some_and(|r| r > v);
    }
    n
}

#[test]
fn prior_until_reward_keeps_proposals_on_the_prior_until_a_reward_clears_it() {
    // Unsupport: most placements move nothing that matters, so rewards stay near 0 for a while.
    let v = 0.5;
    let cfg = AgentConfig { prior_until_reward: Some(v), ..AgentConfig::default() };
    let (mut with, mut without) = ([[0; 2]; 2], [[0; 2]; 2]);
    for seed in 0..6 {
        let n = proposal_sources(&events("Unsupport", Model::Ssup, &cfg, seed), v);
        let d = proposal_sources(&events("Unsupport", Model::Ssup, &AgentConfig::default(), seed), v);
        for i in 0..2 {
            for j in 0..2 {
                with[i][j] += n[i][j];
                without[i][j] += d[i][j];
            }
        }
    }
    // [before, after][prior, policy]
    assert_eq!(with[0][1], 0, "no policy proposal before a reward above {v}: {with:?}");
    assert!(with[0][0] >= 20, "prior proposals before it: {with:?}");
    assert!(with[1][1] > 0, "the policy is searched once a reward cleared {v}: {with:?}");
    assert!(without[0][1] > without[0][0], "by default the policy is searched from the start: {without:?}");
    let bad = AgentConfig { prior_until_reward: Some(f64::NAN), ..AgentConfig::default() };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("prior_until_reward"), "{e}");
    assert_eq!(AgentConfig::from_json(r#"{"prior_until_reward": 0.3}"#).unwrap().prior_until_reward, Some(0.3));
}

#[test]
fn n_sims_init_sets_the_simulations_of_each_initial_sample_only() {
    let cfg = AgentConfig { n_sims_init: Some(1), max_attempts: 2, ..AgentConfig::default() };
    let evs = events("Bridge", Model::Ssup, &cfg, 3);
    // `sims` counts every simulation so far; the no-action baseline is the first.
    let mut last = 1;
    let (mut initial, mut later) = (0, 0);
    for e in &evs {
        match e {
            AgentEvent::PriorSample { sims, .. } => {
                assert_eq!(*sims, last + 1, "one simulation per initial sample");
                last = *sims;
                initial += 1;
            }
            AgentEvent::Proposal { sims, .. } | AgentEvent::Simulated { sims, .. } => {
                assert_eq!(*sims, last + cfg.n_sims as u64, "proposals keep n_sims");
                last = *sims;
                later += 1;
            }
            _ => {}
        }
    }
    assert_eq!(initial, 9, "3 initial samples per tool");
    assert!(later > 0);
    let bad = AgentConfig { n_sims_init: Some(0), ..AgentConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("n_sims_init"));
    assert_eq!(AgentConfig::from_json(r#"{"n_sims_init": 2}"#).unwrap().n_sims_init, Some(2));
}

/// After a failure the other tools are imagined at its spot; a tool already tried there gets
/// the new imagining as its value with `reimagine_replaces` (its failure forgotten), pooled
/// with its earlier simulations and its failure otherwise.
#[test]
fn reimagining_a_tried_action_replaces_its_value_only_when_asked() {
    let mut seen = [0, 0];
    for (i, replace) in [false, true].into_iter().enumerate() {
        let cfg = AgentConfig { reimagine_replaces: replace, ..AgentConfig::default() };
        for seed in 0..8 {
            let mut a = Agent::new(catalog::load("Chaining").unwrap(), Model::Ssup, cfg.clone(), seed).unwrap();
            let mut tried: Vec<(String, f64, f64)> = Vec::new();
            loop {
                let e = a.step();
                match &e {
                    AgentEvent::Action { tool, x, y, .. } => tried.push((tool.clone(), *x, *y)),
                    AgentEvent::Simulated { tool, x, y, reward, .. } if tried.contains(&(tool.clone(), *x, *y)) => {
                        let v = a.memory_value(tool, *x, *y).expect("a tried action stays in memory");
                        if replace {
                            assert_eq!(v, *reward, "seed {seed}: the new imagining is the value");
                        } else if *reward > 0.0 {
                            // Pooled with its failure (0, weight 8) and earlier simulations.
                            assert_ne!(v, *reward, "seed {seed}: the value pools, it is not replaced");
                        }
                        seen[i] += 1;
                    }
                    _ => {}
                }
                if e.is_terminal() {
                    break;
                }
            }
        }
    }
    assert!(seen[0] > 0 && seen[1] > 0, "tried actions re-imagined: {seen:?}");
    assert!(AgentConfig::from_json(r#"{"reimagine_replaces": true}"#).unwrap().reimagine_replaces);
}

/// With `counterfactual_real_weight`, another tool imagined at a failed spot is valued at its
/// simulations pooled with the failure's real reward, that weight against `n_sims`.
#[test]
fn counterfactuals_pool_with_the_real_reward_of_their_spot() {
    let cfg = AgentConfig { counterfactual_real_weight: 8.0, ..AgentConfig::default() };
    let n = cfg.n_sims as f64;
    let mut checked = 0;
    for seed in 0..4 {
        let mut a = Agent::new(catalog::load("Catapult").unwrap(), Model::Ssup, cfg.clone(), seed).unwrap();
        let mut scored: Vec<(String, f64, f64)> = Vec::new();
        let mut real = f64::NAN;
        loop {
            let e = a.step();
            match &e {
                AgentEvent::Action { tool, x, y, reward, .. } => {
                    real = *reward;
                    scored.push((tool.clone(), *x, *y));
                }
                AgentEvent::Simulated { tool, x, y, reward, .. } => {
                    let key = (tool.clone(), *x, *y);
                    if !scored.contains(&key) {
                        let want = (reward * n + real * 8.0) / (n + 8.0);
                        assert_eq!(a.memory_value(tool, *x, *y), Some(want), "seed {seed}");
                        checked += 1;
                    }
                    scored.push(key);
                }
                AgentEvent::PriorSample { tool, x, y, .. } | AgentEvent::Proposal { tool, x, y, .. } => {
                    scored.push((tool.clone(), *x, *y))
                }
                _ => {}
            }
            if e.is_terminal() {
                break;
            }
        }
    }
    assert!(checked >= 4, "{checked} counterfactuals checked");
    let bad = AgentConfig { counterfactual_real_weight: -1.0, ..AgentConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("counterfactual_real_weight"));
}

/// Scene noise comes from the seeded stream of each imagined run: the same seed gives the
/// same events, the samples are drawn where the noiseless model draws them (the noise takes
/// nothing from the agent's own stream) but imagined otherwise, and a bad sd is refused by name.
#[test]
fn scene_noise_is_seeded_and_changes_only_what_is_imagined() {
    let noisy = AgentConfig {
        sd_position_static: 5.0,
        sd_position_moving: 5.0,
        sd_gravity: 0.1,
        sd_position_tool: 5.0,
        ..small()
    };
    let a = events("Basic", Model::Ssup, &noisy, 5);
    assert_eq!(a, events("Basic", Model::Ssup, &noisy, 5));
    let plain = events("Basic", Model::Ssup, &small(), 5);
    let (AgentEvent::PriorSample { x, y, reward, .. }, AgentEvent::PriorSample { x: x0, y: y0, reward: r0, .. }) =
        (&a[0], &plain[0])
    else {
        panic!("both runs start with a prior sample: {:?} / {:?}", a[0], plain[0]);
    };
    assert_eq!((x, y), (x0, y0));
    assert_ne!(reward, r0, "the same placement imagined in other scenes");
    for field in ["sd_position_static", "sd_position_moving", "sd_gravity", "sd_position_tool"] {
        let err = AgentConfig::from_json(&format!(r#"{{"{field}": -1}}"#)).unwrap_err();
        assert!(err.to_string().contains(field), "{field}: {err}");
    }
}

/// With `failure_learning_skip_at_or_below`, a failed real attempt whose reward is at or below
/// the value leaves the policy exactly as it was, while failures above it still move it;
/// without it a failure that moved nothing (reward 0 or less) moves it too (the shift pushes
/// the Gaussian away; a policy already at its bounds may not move at all).
#[test]
fn a_failure_at_or_below_the_skip_value_teaches_the_policy_nothing() {
    // Per config (without, with the skip): failures at or below 0 / above 0 that moved the policy.
    let (mut moved, mut seen) = ([[0; 2]; 2], [[0; 2]; 2]);
    for (i, skip) in [None, Some(0.0)].into_iter().enumerate() {
        let cfg = AgentConfig { failure_learning_skip_at_or_below: skip, ..AgentConfig::default() };
        // Table_B: most failures leave the ball where it was (reward 0 or a hair off it).
        for seed in 0..2 {
            let mut a = Agent::new(catalog::load("Table_B").unwrap(), Model::Ssup, cfg.clone(), seed).unwrap();
            loop {
                let before = a.policy_state();
                let e = a.step();
                if let AgentEvent::Action { solved: false, reward, .. } = &e {
                    let k = usize::from(*reward > 0.0);
                    let changed = before != a.policy_state();
                    seen[i][k] += 1;
                    moved[i][k] += usize::from(changed);
                    if skip.is_some() && k == 0 {
                        assert!(!changed, "seed {seed}: a failure of reward {reward} changed the policy");
                    }
                }
                if e.is_terminal() {
                    break;
                }
            }
        }
    }
    assert!(seen.iter().all(|s| s[0] > 0 && s[1] > 0), "failures at or below / above 0: {seen:?}");
    assert!(moved[0][0] > 0 && moved[1][1] > 0 && moved[1][0] == 0, "moved {moved:?} of {seen:?}");
    assert!(AgentConfig::from_json(r#"{"failure_learning_skip_at_or_below": "x"}"#).is_err());
    let cfg = AgentConfig::from_json(r#"{"failure_learning_skip_at_or_below": 0.25}"#).unwrap();
    assert_eq!(cfg.failure_learning_skip_at_or_below, Some(0.25));
}

/// With `failure_learning_shift`, a failed real attempt teaches the policy its reward minus
/// the shift: a near miss (reward between 0 and 1) then pushes its tool's Gaussian away from
/// the spot instead of drawing it closer.
#[test]
fn a_failure_learning_shift_pushes_the_policy_away_from_a_near_miss() {
    let mut seen = [0, 0];
    for (i, shift) in [0.0, 1.0].into_iter().enumerate() {
        let cfg = AgentConfig {
            learning_rate_real: Some(500.0),
            failure_learning_shift: shift,
            max_attempts: 4,
            ..AgentConfig::default()
        };
        for seed in 0..4 {
            let mut a = Agent::new(catalog::load("SeeSaw").unwrap(), Model::Ssup, cfg.clone(), seed).unwrap();
            let names = a.level().tool_names();
            loop {
                let before = a.policy_state();
                let e = a.step();
                if let AgentEvent::Action { tool, x, y, solved: false, reward, .. } = &e {
                    let k = names.iter().position(|n| n == tool).unwrap();
                    let dist = |m: [f64; 2]| ((m[0] - x).powi(2) + (m[1] - y).powi(2)).sqrt();
                    let (d0, d1) = (dist(before.tools[k].mean), dist(a.policy_state().tools[k].mean));
                    if *reward > 0.01 && *reward < 0.99 && d0 > 1.0 {
                        if shift == 0.0 {
                            assert!(
                                d1 < d0,
                                "seed {seed}: a near miss (reward {reward}) draws the mean closer: {d0} -> {d1}"
                            );
                        } else {
                            assert!(d1 > d0, "seed {seed}: with a shift the near miss (reward {reward}) pushes it away: {d0} -> {d1}");
                        }
                        seen[i] += 1;
                    }
                }
                if e.is_terminal() {
                    break;
                }
            }
        }
    }
    assert!(seen[0] > 0 && seen[1] > 0, "near misses checked: {seen:?}");
    assert!(AgentConfig::from_json(r#"{"failure_learning_shift": "x"}"#).is_err());
    assert_eq!(AgentConfig::from_json(r#"{"failure_learning_shift": 1.5}"#).unwrap().failure_learning_shift, 1.5);
}
