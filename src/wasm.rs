//! The JavaScript boundary: the only file that names wasm-bindgen, js-sys, web-sys or
//! serde-wasm-bindgen. Each function converts its arguments, calls the core once, and
//! converts the result back; errors become `JsError`, never a panic.

use crate::{catalog, simulate};
use wasm_bindgen::prelude::*;

#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

fn to_js<T: serde::Serialize>(v: &T) -> Result<JsValue, JsError> {
    v.serialize(&serde_wasm_bindgen::Serializer::json_compatible()).map_err(|e| JsError::new(&e.to_string()))
}

/// The built-in levels: `[{id, group, pair}]`.
#[wasm_bindgen]
pub fn levels() -> Result<JsValue, JsError> {
    to_js(&catalog::ENTRIES)
}

/// Simulates one placement with the default physics; returns the outcome and the digest of
/// the trajectory recorded every `every` steps.
#[wasm_bindgen(js_name = runPlacement)]
pub fn run_placement(level: &str, tool: &str, x: f64, y: f64, every: u32) -> Result<JsValue, JsError> {
    let lv = catalog::load(level).map_err(|e| JsError::new(&e.to_string()))?;
    let action = simulate::Action::new(tool, x, y);
    let (outcome, traj) = simulate::simulate_recorded(&lv, Some(&action), &crate::PhysicsConfig::default(), every);
    to_js(&serde_json::json!({ "outcome": outcome, "digest": traj.digest() }))
}
