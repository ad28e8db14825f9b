//! The agent in wasm makes exactly the decisions it makes natively: the events of fixed runs
//! on Basic (the defaults, and with scene noise), as JSON text (bit-exact floats), equal the
//! fixtures written by the native tests `native_events_match_fixture` and
//! `native_scene_noise_events_match_fixture` in tests/agent.rs. Run with `wasm-pack test --node --release`.
#![cfg(target_arch = "wasm32")]

use vtools::agent::{Agent, AgentConfig, Model};
use wasm_bindgen_test::wasm_bindgen_test;

#[path = "common/agent_fixtures.rs"]
mod agent_fixtures;

const FIXTURE: &str = include_str!("fixtures/agent_basic.jsonl");
const SCENE_NOISE_FIXTURE: &str = include_str!("fixtures/agent_basic_scene_noise.jsonl");

fn replay(fixture: &str, cfg: AgentConfig) {
    let header = agent_fixtures::header(&cfg);
    let mut lines = fixture.lines();
    assert_eq!(lines.next(), Some(header.as_str()), "the fixture was made with another configuration");
    let mut agent = Agent::new(vtools::catalog::load("Basic").unwrap(), Model::Ssup, cfg, 7).unwrap();
    let mut n = 0;
    loop {
        let e = agent.step();
        let got = serde_json::to_string(&e).unwrap();
        assert_eq!(Some(got.as_str()), lines.next(), "event {n} differs from the native run");
        n += 1;
        if e.is_terminal() {
            break;
        }
    }
    assert_eq!(lines.next(), None, "the native run had more events");
    assert!(n > 5);
}

#[wasm_bindgen_test]
fn wasm_events_match_native_fixture() {
    replay(FIXTURE, agent_fixtures::fixture_config());
}

/// Scene noise (shifted groups, jittered objects, gravity, where the tool lands) draws the
/// same scenes in wasm as natively.
#[wasm_bindgen_test]
fn wasm_scene_noise_events_match_native_fixture() {
    replay(SCENE_NOISE_FIXTURE, agent_fixtures::scene_noise_fixture_config());
}

/// The full model in wasm: solves Basic like the native build does (tests/agent.rs), and
/// reports the time per run under node (`wasm-pack test --node --release --test wasm_agent -- --nocapture`).
#[wasm_bindgen_test]
fn wasm_ssup_solves_basic_and_reports_time_per_run() {
    let level = vtools::catalog::load("Basic").unwrap();
    let (runs, mut solved, mut sims) = (5, 0, 0);
    let t0 = js_sys::Date::now();
    for seed in 0..runs {
        let mut a = Agent::new(level.clone(), Model::Ssup, AgentConfig::default(), seed).unwrap();
        solved += matches!(a.run(), vtools::agent::AgentEvent::Solved { attempts, .. } if attempts <= 10) as usize;
        sims += a.sims();
    }
    let ms = js_sys::Date::now() - t0;
    web_sys::console::log_1(
        &format!(
            "wasm: Basic, {runs} ssup runs: {:.0} ms per run, {sims} simulations, {:.0} simulations/s",
            ms / runs as f64,
            sims as f64 * 1000.0 / ms
        )
        .into(),
    );
    assert!(solved >= 4, "solved {solved} of {runs}");
}
