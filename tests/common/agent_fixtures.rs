//! The configurations of the agent's event fixtures, shared by the native test that writes
//! them (agent.rs) and the wasm test that replays them (wasm_agent.rs).

use vtools::agent::AgentConfig;

/// A short run: the defaults with fewer simulations, proposals and attempts.
pub fn fixture_config() -> AgentConfig {
    AgentConfig { n_sims: 2, n_init_per_tool: 1, max_proposals: 2, max_attempts: 3, ..AgentConfig::default() }
}

/// The same run with every scene-noise field on.
pub fn scene_noise_fixture_config() -> AgentConfig {
    AgentConfig {
        sd_position_static: 5.0,
        sd_position_moving: 5.0,
        sd_gravity: 0.1,
        sd_position_tool: 3.0,
        scene_redraw_overlap: true,
        ..fixture_config()
    }
}

/// A fixture's first line: what made it.
pub fn header(cfg: &AgentConfig) -> String {
    serde_json::json!({ "level": "Basic", "model": "ssup", "seed": 7, "config": cfg }).to_string()
}
