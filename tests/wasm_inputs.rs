//! Every `#[wasm_bindgen]` export of src/wasm.rs, called with bad JS values (undefined, null,
//! numbers and objects where a string is expected, a 100,000-element array, NaN, infinite and
//! huge coordinates, wrong strings): each refusal is a JS `Error` whose message names the
//! argument or the problem, never a panic (a panic aborts the test), and the same instance or
//! module keeps working afterwards. Run with `wasm-pack test --node --release --test wasm_inputs`.
#![cfg(target_arch = "wasm32")]

use js_sys::{Array, Object, Reflect};
use vtools::wasm::{self as w, AgentHandle, Game};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::wasm_bindgen_test;

// Only the fixture's configuration and header are used here.
#[allow(dead_code)]
#[path = "common/agent_fixtures.rs"]
mod agent_fixtures;

const BASIC: &str = include_str!("../levels/original/Basic.json");
const AGENT_FIXTURE: &str = include_str!("fixtures/agent_basic.jsonl");
/// A known solution of Basic (tests/fixtures/known_outcomes.json: humans_original.csv line 104).
const SOLUTION: (&str, f64, f64) = ("obj2", 82.0, 416.0);
/// Coordinates no placement may have: a placement error each, not a panic.
const BAD_XY: [(f64, f64); 7] = [
    (f64::NAN, 300.0),
    (300.0, f64::NAN),
    (f64::INFINITY, 300.0),
    (300.0, f64::NEG_INFINITY),
    (1e308, 300.0),
    (300.0, -1e308),
    (5e-324, 5e-324),
];

/// The values given to each string argument, with the `typeof` the message must name.
fn bad_values() -> Vec<(&'static str, JsValue)> {
    let huge = Array::new_with_length(100_000).fill(&JsValue::from(1.0), 0, 100_000);
    vec![
        ("undefined", JsValue::UNDEFINED),
        ("null", JsValue::NULL),
        ("number", JsValue::from(3.0)),
        ("number", JsValue::from(f64::NAN)),
        ("object", Object::new().into()),
        ("object", huge.into()),
    ]
}

fn s(v: &str) -> JsValue {
    JsValue::from_str(v)
}

/// The message of the JS `Error` a refused call returns.
fn message<T>(what: &str, r: Result<T, JsError>) -> String {
    let e = match r {
        Ok(_) => panic!("{what}: accepted"),
        Err(e) => JsValue::from(e),
    };
    assert!(e.is_instance_of::<js_sys::Error>(), "{what}: the error is not a JS Error: {e:?}");
    e.unchecked_into::<js_sys::Error>().message().into()
}

fn refuses<T>(what: &str, r: Result<T, JsError>, want: &str) {
    let m = message(what, r);
    assert!(m.contains(want), "{what}: message {m:?} does not contain {want:?}");
}

/// Each bad value in each argument position in turn, the others valid; returns the cases tried.
fn bad_args<T, const N: usize>(
    export: &str,
    names: [&str; N],
    valid: [JsValue; N],
    call: impl Fn(&[JsValue; N]) -> Result<T, JsError>,
) -> usize {
    let mut n = 0;
    for (i, name) in names.iter().enumerate() {
        for (kind, bad) in bad_values() {
            let mut args = valid.clone();
            args[i] = bad;
            refuses(
                &format!("{export}: {name} = {kind}"),
                call(&args),
                &format!("{name} must be a string, got {kind}"),
            );
            n += 1;
        }
    }
    n
}

/// `v.a.b...` through Reflect.
fn get(v: &JsValue, path: &str) -> JsValue {
    path.split('.').fold(v.clone(), |o, k| Reflect::get(&o, &s(k)).unwrap_or(JsValue::UNDEFINED))
}

fn get_str(v: &JsValue, path: &str) -> String {
    get(v, path).as_string().unwrap_or_else(|| panic!("{path} is not a string in {v:?}"))
}

/// Why a placement at one of `BAD_XY` is refused (5e-324 is inside the scene, on the wall).
fn refused_coordinates(reason: &str) -> bool {
    ["not a finite number", "outside the scene", "overlaps object '_LeftWall'"].iter().any(|r| reason.contains(r))
}

fn assert_solves_basic() {
    let r = w::run_placement(s("Basic"), s(SOLUTION.0), SOLUTION.1, SOLUTION.2, 11).unwrap();
    assert_eq!(get_str(&r, "outcome.status"), "solved");
}

#[wasm_bindgen_test]
fn run_placement_refuses_bad_values_then_solves() {
    let n = bad_args("runPlacement", ["level", "tool"], [s("Basic"), s("obj2")], |a| {
        w::run_placement(a[0].clone(), a[1].clone(), 82.0, 416.0, 11)
    });
    assert_eq!(n, 12);
    refuses(
        "runPlacement: unknown level",
        w::run_placement(s("NoSuchLevel"), s("obj2"), 82.0, 416.0, 1),
        "unknown level 'NoSuchLevel'",
    );
    // A refused placement is an outcome, as in `vtools run`.
    let r = w::run_placement(s("Basic"), s("obj9"), 82.0, 416.0, 1).unwrap();
    assert_eq!(get_str(&r, "outcome.status"), "invalid");
    assert!(get_str(&r, "outcome.reason").contains("unknown tool 'obj9'"));
    for (x, y) in BAD_XY {
        let r = w::run_placement(s("Basic"), s("obj2"), x, y, 1).unwrap();
        assert_eq!(get_str(&r, "outcome.status"), "invalid", "({x}, {y})");
        let reason = get_str(&r, "outcome.reason");
        assert!(refused_coordinates(&reason), "({x}, {y}): {reason}");
    }
    assert_solves_basic();
}

#[wasm_bindgen_test]
fn game_constructors_refuse_bad_values_then_work() {
    assert_eq!(bad_args("new Game", ["level"], [s("Basic")], |a| Game::new(a[0].clone())), 6);
    assert_eq!(
        bad_args("Game.fromJson", ["file", "level file text"], [s("mine.json"), s(BASIC)], |a| {
            Game::from_json(a[0].clone(), a[1].clone())
        }),
        12
    );
    refuses("new Game: unknown level", Game::new(s("NoSuchLevel")), "unknown level 'NoSuchLevel'");
    refuses("new Game: empty id", Game::new(s("")), "unknown level ''");
    refuses("Game.fromJson: bad file", Game::from_json(s("mine.json"), s(r#"{"world": 1}"#)), "mine.json");
    refuses("Game.fromJson: not JSON", Game::from_json(s("mine.json"), s("{")), "mine.json");
    let g = Game::from_json(s("mine.json"), s(BASIC)).unwrap();
    assert_eq!(get_str(&g.scene().unwrap(), "id"), "mine");
    assert_eq!(get_str(&Game::new(s("Basic")).unwrap().scene().unwrap(), "id"), "Basic");
}

#[wasm_bindgen_test]
fn game_methods_refuse_bad_values_then_the_same_game_solves() {
    let mut g = Game::new(s("Basic")).unwrap();
    let n = bad_args("Game.check", ["tool"], [s("obj2")], |a| g.check(a[0].clone(), 82.0, 416.0));
    assert_eq!(n, 6);
    for (kind, bad) in bad_values() {
        refuses(
            &format!("Game.place: tool = {kind}"),
            g.place(bad, 82.0, 416.0),
            &format!("tool must be a string, got {kind}"),
        );
    }
    for (x, y) in BAD_XY {
        for r in [g.check(s("obj2"), x, y).unwrap(), g.place(s("obj2"), x, y).unwrap()] {
            assert_eq!(get(&r, "valid"), JsValue::FALSE, "({x}, {y})");
            let reason = get_str(&r, "reason");
            assert!(refused_coordinates(&reason), "({x}, {y}): {reason}");
        }
    }
    let r = g.place(s("obj9"), 82.0, 416.0).unwrap();
    assert!(get(&r, "valid") == JsValue::FALSE && get_str(&r, "reason").contains("unknown tool 'obj9'"));
    // Nothing was placed: the game is still idle and at rest.
    assert_eq!(g.phase().unwrap().as_string().unwrap(), "idle");
    let rest = g.frame();
    assert_eq!(g.tick_seconds(), 0.1);
    // The same game then plays the known solution to the end.
    assert_eq!(get(&g.check(s(SOLUTION.0), SOLUTION.1, SOLUTION.2).unwrap(), "valid"), JsValue::TRUE);
    assert_eq!(get(&g.place(s(SOLUTION.0), SOLUTION.1, SOLUTION.2).unwrap(), "valid"), JsValue::TRUE);
    refuses("Game.place twice", g.place(s("obj2"), 300.0, 300.0), "already placed");
    assert_eq!(get_str(&g.tick().unwrap(), "phase"), "running");
    assert_eq!(g.step_frames().len(), g.steps_per_tick() as usize * g.frame().len());
    assert_eq!(get_str(&g.finish().unwrap(), "status"), "solved");
    assert_eq!(g.frame().len(), rest.len() + 3, "the placed tool's pose comes last");
    assert!(g.frame().iter().all(|v| v.is_finite()));
    assert_eq!(get_str(&g.scene().unwrap(), "id"), "Basic");
    g.reset();
    assert_eq!(g.phase().unwrap().as_string().unwrap(), "idle");
    assert_eq!(g.frame(), rest);
}

#[wasm_bindgen_test]
fn agent_constructors_refuse_bad_values_then_replay_the_fixture() {
    let cfg = agent_fixtures::fixture_config();
    assert_eq!(AGENT_FIXTURE.lines().next(), Some(agent_fixtures::header(&cfg).as_str()));
    let cfg = serde_json::to_string(&cfg).unwrap();
    let n = bad_args("new AgentHandle", ["level", "model", "config"], [s("Basic"), s("ssup"), s("{}")], |a| {
        AgentHandle::new(a[0].clone(), a[1].clone(), a[2].clone(), 7)
    });
    assert_eq!(n, 18);
    let n = bad_args(
        "AgentHandle.fromJson",
        ["file", "level file text", "model", "config"],
        [s("Basic.json"), s(BASIC), s("ssup"), s("{}")],
        |a| AgentHandle::from_json(a[0].clone(), a[1].clone(), a[2].clone(), a[3].clone(), 7),
    );
    assert_eq!(n, 24);
    refuses(
        "new AgentHandle: level",
        AgentHandle::new(s("NoSuchLevel"), s("ssup"), s("{}"), 7),
        "unknown level 'NoSuchLevel'",
    );
    refuses("new AgentHandle: model", AgentHandle::new(s("Basic"), s("nope"), s("{}"), 7), "unknown model 'nope'");
    refuses(
        "new AgentHandle: config",
        AgentHandle::new(s("Basic"), s("ssup"), s(r#"{"n_sims": "four"}"#), 7),
        "n_sims",
    );
    refuses("new AgentHandle: field", AgentHandle::new(s("Basic"), s("ssup"), s(r#"{"no_such": 1}"#), 7), "no_such");
    refuses(
        "AgentHandle.fromJson: file",
        AgentHandle::from_json(s("mine.json"), s("{"), s("ssup"), s("{}"), 7),
        "mine.json",
    );
    refuses(
        "AgentHandle.fromJson: model",
        AgentHandle::from_json(s("mine.json"), s(BASIC), s(""), s("{}"), 7),
        "unknown model ''",
    );
    // Both constructors then make exactly the native run of the fixture (seed 7).
    let want: Vec<&str> = AGENT_FIXTURE.lines().skip(1).collect();
    for mut a in [
        AgentHandle::new(s("Basic"), s("ssup"), s(&cfg), 7).unwrap(),
        AgentHandle::from_json(s("Basic.json"), s(BASIC), s("ssup"), s(&cfg), 7).unwrap(),
    ] {
        assert_eq!(get(&a.config().unwrap(), "n_sims").as_f64(), Some(2.0));
        let got: Vec<String> = want.iter().map(|_| a.step().unwrap()).collect();
        assert_eq!(got, want);
        assert!(a.is_done());
        let last: serde_json::Value = serde_json::from_str(want[want.len() - 1]).unwrap();
        assert_eq!(Some(a.sims()), last["sims"].as_f64());
        let tools = Array::from(&get(&a.policy().unwrap(), "tools"));
        assert_eq!(tools.length(), 3);
    }
}

#[wasm_bindgen_test]
fn bench_placements_refuses_bad_values_then_times_a_placement() {
    assert_eq!(bad_args("benchPlacements", ["csv"], [s("")], |a| w::bench_placements(a[0].clone(), 1)), 6);
    refuses("benchPlacements: not the schema", w::bench_placements(s("a,b\n1,2\n"), 1), "placements.csv");
    let header = "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace,Robust";
    let unknown = format!("{header}\nS,NoSuchLevel,0,obj2,82.0,416.0,1,True,1,True,True\n");
    refuses("benchPlacements: unknown level", w::bench_placements(s(&unknown), 1), "NoSuchLevel");
    let csv = format!(
        "{header}\nS,Basic,0,obj2,82.0,416.0,1,True,1,True,True\nS,Basic,1,obj2,0.0,416.0,2,True,1,True,True\n"
    );
    let r = w::bench_placements(s(&csv), 5).unwrap();
    assert_eq!(get(&r, "placements").as_f64(), Some(2.0));
    assert_eq!(get(&r, "levels.Basic.placements").as_f64(), Some(2.0));
    assert!(get(&r, "median_ms").as_f64().is_some_and(|m| m.is_finite() && m >= 0.0));
}

#[wasm_bindgen_test]
fn level_json_and_validate_level_refuse_bad_values_then_work() {
    assert_eq!(bad_args("levelJson", ["level"], [s("Basic")], |a| w::level_json(a[0].clone())), 6);
    refuses("levelJson: unknown level", w::level_json(s("NoSuchLevel")), "there is no level 'NoSuchLevel'");
    assert_eq!(w::level_json(s("Basic")).unwrap(), BASIC);
    let n = bad_args("validateLevel", ["file", "level file text"], [s("mine.json"), s(BASIC)], |a| {
        w::validate_level(a[0].clone(), a[1].clone())
    });
    assert_eq!(n, 12);
    // An invalid file is an answer, not an error: the studio shows where it is wrong.
    let bad = BASIC.replace(r#""radius": 15"#, r#""radius": "big""#);
    let r = w::validate_level(s("mine.json"), s(&bad)).unwrap();
    assert_eq!(get(&r, "ok"), JsValue::FALSE);
    assert_eq!(get_str(&r, "file"), "mine.json");
    assert!(get_str(&r, "location").contains("Ball"), "{r:?}");
    let r = w::validate_level(s("mine.json"), s(BASIC)).unwrap();
    assert_eq!(get(&r, "ok"), JsValue::TRUE);
    let tools: Vec<String> = Array::from(&get(&r, "tools")).iter().map(|t| t.as_string().unwrap()).collect();
    assert_eq!(tools, ["obj1", "obj2", "obj3"]);
}

#[wasm_bindgen_test]
fn grid_points_refuses_bad_values_and_steps_then_works() {
    let n = bad_args("gridPoints", ["file", "level file text"], [s("mine.json"), s(BASIC)], |a| {
        w::grid_points(a[0].clone(), a[1].clone(), 50.0)
    });
    assert_eq!(n, 12);
    refuses("gridPoints: bad file", w::grid_points(s("mine.json"), s("{"), 50.0), "mine.json");
    for step in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        refuses(&format!("gridPoints: step {step}"), w::grid_points(s("mine.json"), s(BASIC), step), "positive number");
    }
    for step in [1e-20, 5e-324, 0.001, 0.5] {
        refuses(
            &format!("gridPoints: step {step}"),
            w::grid_points(s("mine.json"), s(BASIC), step),
            "more than 1000000",
        );
    }
    // 600 px / 50 px: 11 points per axis strictly inside.
    let xy = w::grid_points(s("mine.json"), s(BASIC), 50.0).unwrap();
    assert_eq!(xy.len(), 2 * 11 * 11);
    assert_eq!((xy[0], xy[1], xy[xy.len() - 2], xy[xy.len() - 1]), (50.0, 50.0, 550.0, 550.0));
}

#[wasm_bindgen_test]
fn grid_chunk_refuses_bad_values_then_solves_the_known_point() {
    let n = bad_args("gridChunk", ["file", "level file text", "tool"], [s("mine.json"), s(BASIC), s("obj2")], |a| {
        w::grid_chunk(a[0].clone(), a[1].clone(), a[2].clone(), vec![82.0, 416.0])
    });
    assert_eq!(n, 18);
    refuses(
        "gridChunk: unknown tool",
        w::grid_chunk(s("mine.json"), s(BASIC), s("obj9"), vec![82.0, 416.0]),
        "no tool 'obj9'",
    );
    refuses("gridChunk: odd xy", w::grid_chunk(s("mine.json"), s(BASIC), s("obj2"), vec![82.0]), "pairs");
    let bad: Vec<f64> = BAD_XY.iter().flat_map(|&(x, y)| [x, y]).collect();
    assert_eq!(w::grid_chunk(s("mine.json"), s(BASIC), s("obj2"), bad).unwrap(), vec![0; BAD_XY.len()]);
    let (tool, x, y) = SOLUTION;
    assert_eq!(w::grid_chunk(s("mine.json"), s(BASIC), s(tool), vec![x, y, f64::NAN, y]).unwrap(), vec![2, 0]);
    assert!(w::grid_chunk(s("mine.json"), s(BASIC), s(tool), vec![]).unwrap().is_empty());
}

/// The exports without arguments, after all the refusals above (same module instance).
#[wasm_bindgen_test]
fn argument_free_exports_work() {
    // Installs the panic hook; a second call is a no-op. (Run after a failed test, it panics:
    // a panic does not unwind in wasm, so the thread still counts as panicking.)
    w::start();
    w::start();
    let ids: Vec<String> = Array::from(&w::levels().unwrap()).iter().map(|l| get_str(&l, "id")).collect();
    assert!(ids.len() >= 30 && ids.iter().any(|i| i == "Basic"), "{ids:?}");
    let models: Vec<String> = Array::from(&w::agent_models().unwrap()).iter().map(|m| get_str(&m, "name")).collect();
    assert_eq!(models[0], "ssup");
    assert_eq!(models.len(), vtools::agent::Model::ALL.len());
    let d = w::agent_defaults().unwrap();
    assert_eq!(get(&d, "n_sims").as_f64(), Some(vtools::agent::AgentConfig::default().n_sims as f64));
    assert_solves_basic();
}
