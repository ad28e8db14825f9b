//! Generated placements and configs: any tool name and any f64 pair (NaN, infinities,
//! subnormals, huge) give a placement error naming the tool or the coordinate, or an outcome
//! with finite numbers; generated `PhysicsConfig` and `AgentConfig` JSON is accepted or refused
//! with the field's name, and an accepted one runs to its end without a panic.
//!
//! `VTOOLS_FUZZ_CASES` sets the number of cases per property (defaults below).
#![cfg(not(target_arch = "wasm32"))]

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use serde_json::{json, Map, Value};
use vtools::agent::{Agent, AgentConfig, Model};
use vtools::placement::PlacementChecker;
use vtools::simulate::{simulate_checked, simulate_recorded, Action};
use vtools::{catalog, PhysicsConfig};

fn runner(default_cases: u32) -> TestRunner {
    let cases = std::env::var("VTOOLS_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default_cases);
    TestRunner::new(Config { cases, failure_persistence: None, ..Config::default() })
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        16 => 0.0f64..600.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(5e-324),
        1 => Just(-0.0),
        1 => Just(1e308),
        1 => Just(-1e300),
        1 => any::<f64>(),
    ]
}

fn tool_name() -> impl Strategy<Value = String> {
    prop_oneof![
        12 => (1u8..4).prop_map(|i| format!("obj{i}")),
        1 => Just(String::new()),
        1 => Just("obj4".to_string()),
        1 => Just("OBJ1".to_string()),
        1 => "\\PC{0,12}",
    ]
}

#[test]
fn any_tool_and_coordinates_give_an_error_or_a_finite_outcome() {
    let levels: Vec<_> = catalog::ENTRIES.iter().map(|e| catalog::load(e.id).unwrap()).collect();
    let checkers: Vec<_> = levels.iter().map(PlacementChecker::new).collect();
    let cfg = PhysicsConfig::default();
    let counts = std::cell::Cell::new((0usize, 0usize));
    let r = runner(400).run(&(0..levels.len(), tool_name(), coordinate(), coordinate()), |(li, tool, x, y)| {
        let (level, checker) = (&levels[li], &checkers[li]);
        match checker.check(&tool, x, y) {
            Err(e) => {
                let msg = e.to_string();
                let known = level.tool(&tool).is_some();
                if known {
                    prop_assert!(
                        msg.contains(&format!("{x}"))
                            || msg.contains("overlap")
                            || msg.contains("grey")
                            || msg.contains("scene")
                            || msg.contains("region"),
                        "says where or why: {msg}"
                    );
                } else {
                    prop_assert!(msg.contains(&format!("'{tool}'")), "names the tool: {msg}");
                }
                counts.set((counts.get().0, counts.get().1 + 1));
            }
            Ok(_) => {
                prop_assert!(x.is_finite() && y.is_finite(), "({x}, {y}) accepted");
                let o = simulate_checked(checker, level, Some(&Action::new(tool.clone(), x, y)), &cfg, None);
                prop_assert!(!o.status.is_invalid(), "{:?}", o.status);
                prop_assert!(o.time_s.is_finite() && o.time_s <= cfg.horizon_s + cfg.tick_s);
                counts.set((counts.get().0 + 1, counts.get().1));
            }
        }
        Ok(())
    });
    let (placed, refused) = counts.get();
    eprintln!("placements: {placed} simulated, {refused} refused");
    r.unwrap();
    assert!(placed > 0 && refused > 0);
}

/// A JSON value of any of the kinds a config field could be given.
fn json_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        (-3i64..2000).prop_map(|n| json!(n)),
        prop_oneof![Just(0.0), Just(-1.0), Just(1e-9), Just(0.5), Just(1e12), Just(1e308), Just(-1e308)]
            .prop_map(|x| json!(x)),
        any::<f64>().prop_filter("finite", |x| x.is_finite()).prop_map(|x| json!(x)),
        "[a-z_]{0,8}".prop_map(Value::String),
        Just(json!([1, 2])),
        Just(json!({"x": 1})),
    ]
}

/// A config object: some of the real fields (from the default's own keys), an unknown one now
/// and then, each with a generated value.
fn config_json(keys: Vec<String>) -> impl Strategy<Value = Value> {
    let n = keys.len();
    (prop::collection::vec((0..n + 1, json_value()), 0..4)).prop_map(move |fields| {
        let mut m = Map::new();
        for (k, v) in fields {
            let key = keys.get(k).cloned().unwrap_or_else(|| "not_a_field".to_string());
            m.insert(key, v);
        }
        Value::Object(m)
    })
}

fn keys_of(v: Value) -> Vec<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

#[test]
fn physics_configs_are_accepted_or_refused_by_field_name_and_accepted_ones_run() {
    let keys = keys_of(serde_json::to_value(PhysicsConfig::default()).unwrap());
    let level = catalog::load("Basic").unwrap();
    let counts = std::cell::Cell::new((0usize, 0usize));
    let r = runner(300).run(&config_json(keys), |v| {
        let text = v.to_string();
        match PhysicsConfig::from_json(&text) {
            Ok(cfg) => {
                // Bounded: at most horizon/tick ticks; a solution still simulates to an outcome,
                // with a finite pose for every body at every tick.
                let (o, traj) = simulate_recorded(&level, Some(&Action::new("obj2", 82.0, 416.0)), &cfg, 1);
                prop_assert!(o.time_s.is_finite(), "{text}: {o:?}");
                for (k, f) in traj.frames.iter().enumerate() {
                    let bad = f.iter().position(|p| !(p.x.is_finite() && p.y.is_finite() && p.angle.is_finite()));
                    prop_assert!(bad.is_none(), "{text}: {} at frame {k}", traj.names[bad.unwrap_or(0)]);
                }
                counts.set((counts.get().0 + 1, counts.get().1));
            }
            Err(e) => {
                let msg = e.to_string();
                let obj = v.as_object().unwrap();
                prop_assert!(obj.keys().any(|k| msg.contains(k.as_str())), "{text}: names no field: {msg}");
                counts.set((counts.get().0, counts.get().1 + 1));
            }
        }
        Ok(())
    });
    let (ok, refused) = counts.get();
    eprintln!("physics configs: {ok} accepted and run, {refused} refused");
    r.unwrap();
    assert!(ok > 0 && refused > 0);
}

#[test]
fn agent_configs_are_accepted_or_refused_by_field_name_and_accepted_ones_run() {
    let mut keys = keys_of(serde_json::to_value(AgentConfig::default()).unwrap());
    keys.retain(|k| k != "imagination");
    for k in keys_of(serde_json::to_value(vtools::agent::Imagination::default()).unwrap_or(json!({})).clone())
        .into_iter()
        .chain(["rest_ticks", "horizon_s", "steps_per_tick", "pgs_iterations"].map(String::from))
    {
        keys.push(format!("imagination.{k}"));
    }
    keys.dedup();
    let level = catalog::load("Basic").unwrap();
    let counts = std::cell::Cell::new((0usize, 0usize));
    let r = runner(150).run(&config_json(keys), |v| {
        // "imagination.x" keys go inside the imagination object.
        let mut cfg = Map::new();
        let mut imagination = Map::new();
        for (k, val) in v.as_object().unwrap() {
            match k.strip_prefix("imagination.") {
                Some(ik) => drop(imagination.insert(ik.to_string(), val.clone())),
                None => drop(cfg.insert(k.clone(), val.clone())),
            }
        }
        if !imagination.is_empty() {
            cfg.insert("imagination".into(), Value::Object(imagination));
        }
        // Small runs: the limits a config sets are its own (n_sims 1e9 takes as long as it says).
        for (k, cap) in
            [("n_sims", 3), ("max_proposals", 4), ("max_attempts", 3), ("max_resample", 50), ("prior_object_tries", 50)]
        {
            if cfg.get(k).and_then(Value::as_u64).is_some_and(|n| n > cap) {
                cfg.insert(k.into(), json!(cap));
            }
        }
        let text = Value::Object(cfg.clone()).to_string();
        match AgentConfig::from_json(&text) {
            Ok(c) => match Agent::new(level.clone(), Model::Ssup, c, 7) {
                Ok(mut agent) => {
                    let mut events = 0;
                    while !agent.is_done() {
                        agent.step();
                        events += 1;
                        prop_assert!(events < 100_000, "{text}: the run does not end");
                    }
                    counts.set((counts.get().0 + 1, counts.get().1));
                }
                Err(e) => {
                    let msg = e.to_string();
                    prop_assert!(
                        cfg.keys().any(|k| msg.contains(k.as_str())) || msg.contains("physics config"),
                        "{text}: {msg}"
                    );
                    counts.set((counts.get().0, counts.get().1 + 1));
                }
            },
            Err(e) => {
                let msg = e.to_string();
                let named = cfg.keys().any(|k| msg.contains(k.as_str()))
                    || cfg
                        .get("imagination")
                        .and_then(Value::as_object)
                        .is_some_and(|m| m.keys().any(|k| msg.contains(k.as_str())));
                prop_assert!(named, "{text}: names no field: {msg}");
                counts.set((counts.get().0, counts.get().1 + 1));
            }
        }
        Ok(())
    });
    let (ok, refused) = counts.get();
    eprintln!("agent configs: {ok} accepted and run, {refused} refused");
    r.unwrap();
    assert!(ok > 0 && refused > 0);
}
