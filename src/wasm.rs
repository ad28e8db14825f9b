//! The JavaScript boundary: the only file that names wasm-bindgen, js-sys, web-sys or
//! serde-wasm-bindgen. Each function converts its arguments, calls the core once, and
//! converts the result back; errors become `JsError`, never a panic.

use crate::{agent, catalog, level, scene, simulate};
use wasm_bindgen::prelude::*;

#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

fn to_js<T: serde::Serialize>(v: &T) -> Result<JsValue, JsError> {
    v.serialize(&serde_wasm_bindgen::Serializer::json_compatible()).map_err(|e| JsError::new(&e.to_string()))
}

fn err(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// A string argument. Parameters are taken as `JsValue`, not `&str`: wasm-bindgen's glue does
/// not check the type of a `&str` argument, and a number passed there read out of bounds.
fn text(v: &JsValue, what: &str) -> Result<String, JsError> {
    v.as_string().ok_or_else(|| {
        let kind = v.js_typeof().as_string().unwrap_or_default();
        JsError::new(&format!("{what} must be a string, got {}", if v.is_null() { "null" } else { &kind }))
    })
}

/// The built-in levels: `[{id, group, pair}]`.
#[wasm_bindgen]
pub fn levels() -> Result<JsValue, JsError> {
    to_js(&catalog::ENTRIES)
}

/// Simulates one placement with the default physics; returns the outcome and the digest of
/// the trajectory recorded every `every` steps.
#[wasm_bindgen(js_name = runPlacement)]
pub fn run_placement(level: JsValue, tool: JsValue, x: f64, y: f64, every: u32) -> Result<JsValue, JsError> {
    let lv = catalog::load(&text(&level, "level")?).map_err(err)?;
    let action = simulate::Action::new(text(&tool, "tool")?, x, y);
    let (outcome, traj) = simulate::simulate_recorded(&lv, Some(&action), &crate::PhysicsConfig::default(), every);
    to_js(&serde_json::json!({ "outcome": outcome, "digest": traj.digest() }))
}

/// One level being played (see `scene::Game`); JS frees it with `free()`.
#[wasm_bindgen]
pub struct Game {
    inner: scene::Game,
}

#[wasm_bindgen]
impl Game {
    /// A built-in level by id.
    #[wasm_bindgen(constructor)]
    pub fn new(level: JsValue) -> Result<Game, JsError> {
        let level = text(&level, "level")?;
        Ok(Game { inner: scene::Game::from_id(&level, &crate::PhysicsConfig::default()).map_err(err)? })
    }

    /// A level file's text (the authors' schema); `file` names it in error messages.
    #[wasm_bindgen(js_name = fromJson)]
    pub fn from_json(file: JsValue, json: JsValue) -> Result<Game, JsError> {
        let (file, json) = (text(&file, "file")?, text(&json, "level file text")?);
        Ok(Game { inner: scene::Game::from_json(&file, &json, &crate::PhysicsConfig::default()).map_err(err)? })
    }

    /// Everything to draw: `{id, width, height, background, objects, blocks, tools, goal,
    /// success_text, bodies}`.
    pub fn scene(&self) -> Result<JsValue, JsError> {
        to_js(&self.inner.scene())
    }

    /// `{valid, reason, what}`: the placement check the simulation uses.
    pub fn check(&self, tool: JsValue, x: f64, y: f64) -> Result<JsValue, JsError> {
        to_js(&self.inner.check(&text(&tool, "tool")?, x, y))
    }

    /// Places a tool and starts the run; `{valid, reason, what}` (a refusal changes nothing).
    pub fn place(&mut self, tool: JsValue, x: f64, y: f64) -> Result<JsValue, JsError> {
        to_js(&self.inner.place(&text(&tool, "tool")?, x, y).map_err(err)?)
    }

    /// One 0.1 s tick: `{phase: idle|running|solved|failed, time, ticks}`.
    pub fn tick(&mut self) -> Result<JsValue, JsError> {
        to_js(&self.inner.tick())
    }

    /// Runs to the end; the outcome `{status, time_s, steps}`.
    pub fn finish(&mut self) -> Result<JsValue, JsError> {
        to_js(&self.inner.finish())
    }

    /// x, y, angle per dynamic body (the placed tool last).
    pub fn frame(&self) -> Vec<f32> {
        self.inner.frame()
    }

    /// The poses after each physics step of the last tick, `stepsPerTick` frames.
    #[wasm_bindgen(js_name = stepFrames)]
    pub fn step_frames(&self) -> Vec<f32> {
        self.inner.step_frames().to_vec()
    }

    #[wasm_bindgen(getter, js_name = stepsPerTick)]
    pub fn steps_per_tick(&self) -> u32 {
        self.inner.steps_per_tick()
    }

    #[wasm_bindgen(getter, js_name = tickSeconds)]
    pub fn tick_seconds(&self) -> f64 {
        self.inner.tick_seconds()
    }

    pub fn phase(&self) -> Result<JsValue, JsError> {
        to_js(&self.inner.phase())
    }

    pub fn reset(&mut self) {
        self.inner.reset()
    }
}

/// The models in the CLI's order: `[{name, simulates, updates}]` (`ssup` and its ablations);
/// `simulates`: does it imagine proposals under the default config.
#[wasm_bindgen(js_name = agentModels)]
pub fn agent_models() -> Result<JsValue, JsError> {
    let defaults = agent::AgentConfig::default();
    let all: Vec<_> = agent::Model::ALL
        .iter()
        .map(|m| serde_json::json!({ "name": m.as_str(), "simulates": m.imagines(&defaults), "updates": m.updates() }))
        .collect();
    to_js(&all)
}

/// `AgentConfig::default()` as an object (every field, so the page can show and edit it).
#[wasm_bindgen(js_name = agentDefaults)]
pub fn agent_defaults() -> Result<JsValue, JsError> {
    to_js(&agent::AgentConfig::default())
}

/// One run of the model (see `agent::Agent`), stepped by the caller; JS frees it with `free()`.
#[wasm_bindgen]
pub struct AgentHandle {
    inner: agent::Agent,
}

/// The parts every constructor shares: model name and config text (any subset of the fields
/// of `AgentConfig`, unknown fields refused), then the core's constructor.
fn new_agent(lv: level::Level, model: &JsValue, config_json: &JsValue, seed: u64) -> Result<AgentHandle, JsError> {
    let model: agent::Model = text(model, "model")?.parse().map_err(err)?;
    let cfg = agent::AgentConfig::from_json(&text(config_json, "config")?).map_err(err)?;
    Ok(AgentHandle { inner: agent::Agent::new(lv, model, cfg, seed).map_err(err)? })
}

#[wasm_bindgen]
impl AgentHandle {
    /// A run on a built-in level; `seed` is a u64 (a BigInt in JS), as `vtools agent --seed`.
    #[wasm_bindgen(constructor)]
    pub fn new(level: JsValue, model: JsValue, config_json: JsValue, seed: u64) -> Result<AgentHandle, JsError> {
        new_agent(catalog::load(&text(&level, "level")?).map_err(err)?, &model, &config_json, seed)
    }

    /// A run on a level file's text (the authors' schema); `file` names it in error messages.
    #[wasm_bindgen(js_name = fromJson)]
    pub fn from_json(
        file: JsValue,
        json: JsValue,
        model: JsValue,
        config_json: JsValue,
        seed: u64,
    ) -> Result<AgentHandle, JsError> {
        let (file, json) = (text(&file, "file")?, text(&json, "level file text")?);
        new_agent(level::Level::from_json(&file, &json).map_err(err)?, &model, &config_json, seed)
    }

    /// One unit of work; the event as the JSON text `vtools agent` prints for it (the same
    /// serializer, so the page's log is byte-identical to the native one).
    pub fn step(&mut self) -> Result<String, JsError> {
        serde_json::to_string(&self.inner.step()).map_err(err)
    }

    /// The policy now: `{tools: [{tool, weight, mean: [x, y], sd: [sx, sy]}]}` (px).
    pub fn policy(&self) -> Result<JsValue, JsError> {
        to_js(&self.inner.policy_state())
    }

    /// The full configuration in use (defaults filled in).
    pub fn config(&self) -> Result<JsValue, JsError> {
        to_js(self.inner.config())
    }

    /// Internal simulations so far.
    pub fn sims(&self) -> f64 {
        self.inner.sims() as f64
    }

    #[wasm_bindgen(js_name = isDone)]
    pub fn is_done(&self) -> bool {
        self.inner.is_done()
    }
}

/// The host's monotonic clock in ms (`performance.now()`), for benchmarks only.
fn now_ms() -> f64 {
    js_sys::Reflect::get(&js_sys::global(), &JsValue::from_str("performance"))
        .ok()
        .and_then(|p| {
            let f = js_sys::Reflect::get(&p, &JsValue::from_str("now")).ok()?;
            js_sys::Function::from(f).call0(&p).ok()?.as_f64()
        })
        .unwrap_or_else(js_sys::Date::now)
}

/// `vtools bench` in wasm: times the first `per_level` placements per level of a CSV in the
/// human schema; returns the same report (`{median_ms, placements_per_s, levels, ...}`).
#[wasm_bindgen(js_name = benchPlacements)]
pub fn bench_placements(csv: JsValue, per_level: usize) -> Result<JsValue, JsError> {
    let rows = crate::data::read_placements("placements.csv", &text(&csv, "csv")?).map_err(err)?;
    let rows = crate::bench::first_per_level(&rows, per_level);
    to_js(&crate::bench::bench(&rows, &crate::PhysicsConfig::default(), &now_ms).map_err(err)?)
}

// ---------------------------------------------------------------------------------------
// The level studio (web/studio.js): validation by the parser, the shipped files' text, and
// the solution map's grid in chunks (the same point set and rule as `vtools grid`).

/// The text of a built-in level's file (the authors' schema), for the studio to edit.
#[wasm_bindgen(js_name = levelJson)]
pub fn level_json(level: JsValue) -> Result<String, JsError> {
    let id = text(&level, "level")?;
    catalog::entry(&id).map(|e| e.json.to_string()).ok_or_else(|| JsError::new(&format!("there is no level '{id}'")))
}

/// Parses a level file's text as `vtools` does: `{ok: true, id, tools}` or `{ok: false, file,
/// location, message, text}` (`location` as the parser writes it, e.g.
/// `world.objects.Ball.radius`; `text` the whole message).
#[wasm_bindgen(js_name = validateLevel)]
pub fn validate_level(file: JsValue, json: JsValue) -> Result<JsValue, JsError> {
    let (file, json) = (text(&file, "file")?, text(&json, "level file text")?);
    match level::Level::from_json(&file, &json) {
        Ok(lv) => to_js(&serde_json::json!({ "ok": true, "id": lv.id, "tools": lv.tool_names() })),
        Err(e) => to_js(&serde_json::json!({
            "ok": false, "file": e.file, "location": e.location, "message": e.message, "text": e.to_string(),
        })),
    }
}

/// The grid's points for a level file (`grid::points`): x0, y0, x1, y1, ...
#[wasm_bindgen(js_name = gridPoints)]
pub fn grid_points(file: JsValue, json: JsValue, step: f64) -> Result<Vec<f64>, JsError> {
    let lv = level::Level::from_json(&text(&file, "file")?, &text(&json, "level file text")?).map_err(err)?;
    Ok(crate::grid::points(&lv, step).map_err(err)?.into_iter().flat_map(|(x, y)| [x, y]).collect())
}

/// One chunk of the solution map (`grid::chunk`): `tool` at the points `xy` (x0, y0, x1, ...);
/// per point 0 = invalid placement, 1 = valid and not solved, 2 = solved.
#[wasm_bindgen(js_name = gridChunk)]
pub fn grid_chunk(file: JsValue, json: JsValue, tool: JsValue, xy: Vec<f64>) -> Result<Vec<u8>, JsError> {
    let lv = level::Level::from_json(&text(&file, "file")?, &text(&json, "level file text")?).map_err(err)?;
    let tool = text(&tool, "tool")?;
    if lv.tool(&tool).is_none() {
        return Err(JsError::new(&format!("the level has no tool '{tool}'")));
    }
    if xy.len() % 2 != 0 {
        return Err(JsError::new("xy must hold pairs of numbers"));
    }
    let pts: Vec<(f64, f64)> = xy.chunks_exact(2).map(|p| (p[0], p[1])).collect();
    Ok(crate::grid::chunk(&lv, &tool, &pts, &crate::PhysicsConfig::default()))
}
