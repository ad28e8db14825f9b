//! The agent in wasm makes exactly the decisions it makes natively: the events of fixed runs
//! on Basic (the defaults, and with scene noise), as JSON text (bit-exact floats), equal the
//! fixtures written by the native tests `native_events_match_fixture` and
//! `native_scene_noise_events_match_fixture` in tests/agent.rs. Run with `wasm-pack test --node --release`.
#![cfg(target_arch = "wasm32")]

use vtools::agent::{Agent, AgentConfig, Model};
use wasm_bindgen_test::wasm_bindgen_test;

const FIXTURE: &str = include_str!("fixtures/agent_basic.jsonl");
const SCENE_NOISE_FIXTURE: &str = include_str!("fixtures/agent_basic_scene_noise.jsonl");

/// Must equal `fixture_config` in tests/agent.rs (the fixture's header line checks it).
fn fixture_config() -> AgentConfig {
    AgentConfig { n_sims: 2, n_init_per_tool: 1, max_proposals: 2, max_attempts: 3, ..AgentConfig::default() }
}

/// Must equal `scene_noise_fixture_config` in tests/agent.rs.
fn scene_noise_fixture_config() -> AgentConfig {
    AgentConfig {
        sd_position_static: 5.0,
        sd_position_moving: 5.0,
        sd_gravity: 0.1,
        sd_position_tool: 3.0,
        scene_redraw_overlap: true,
        ..fixture_config()
    }
}

fn replay(fixture: &str, cfg: AgentConfig) {
    let header = serde_json::json!({ "level": "Basic", "model": "ssup", "seed": 7, "config": cfg }).to_string();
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
    replay(FIXTURE, fixture_config());
}

/// Scene noise (shifted groups, jittered objects, gravity, where the tool lands) draws the
/// same scenes in wasm as natively.
#[wasm_bindgen_test]
fn wasm_scene_noise_events_match_native_fixture() {
    replay(SCENE_NOISE_FIXTURE, scene_noise_fixture_config());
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
