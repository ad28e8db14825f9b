//! # vtools: the Virtual Tools game and the SSUP model
//!
//! A rebuild of the Virtual Tools game of Allen, Smith & Tenenbaum, "Rapid trial-and-error
//! learning with simulation supports flexible tool use and physical reasoning" (PNAS 2020):
//! the levels, placement rules, goal conditions and a rapier2d world tuned to behave like the
//! original chipmunk engine, compiled natively and to WebAssembly.
//!
//! Units and coordinates everywhere: pixels, y up, origin at the bottom-left of the 600 x 600
//! scene; time in seconds of level time (one 0.1 s tick = 11 physics steps of 0.01 s, as in
//! the original engine).
//!
//! Modules: [`level`] (the authors' JSON schema), [`catalog`] (the built-in levels),
//! [`geom`] (polygon math), [`world`] (the only module that uses rapier), [`placement`],
//! [`goal`], [`simulate`] (the one stepping loop), [`noise`] (collision noise for the model),
//! [`scene`] (the game as the page plays it), [`agent`] (the SSUP model and its ablations).
//! Data analysis: [`compare`] (model against human data, the paper's statistics) and, natively,
//! [`plots`] (its SVG figures). The study server, natively: [`server`] (`vtools serve`),
//! [`results`] (the page's results document), [`store`] (SQLite) and [`export`].

pub mod agent;
pub mod bench;
pub mod catalog;
pub mod compare;
pub mod data;
#[cfg(not(target_arch = "wasm32"))]
pub mod export;
pub mod fingerprint;
pub mod geom;
pub mod goal;
pub mod grid;
pub mod level;
pub mod noise;
mod par;
pub mod placement;
#[cfg(not(target_arch = "wasm32"))]
pub mod plots;
pub mod replay;
#[cfg(not(target_arch = "wasm32"))]
pub mod results;
pub mod scene;
#[cfg(not(target_arch = "wasm32"))]
pub mod server;
pub mod simulate;
#[cfg(not(target_arch = "wasm32"))]
pub mod store;
pub mod world;

// Public so tests/wasm_inputs.rs can call the exports with arbitrary `JsValue`s.
#[cfg(target_arch = "wasm32")]
pub mod wasm;

pub use catalog::{CatalogError, Group};
pub use level::{Level, LevelError};
pub use placement::{PlacementChecker, PlacementError};
pub use simulate::{simulate, Action, Outcome, Status, Trajectory};
pub use world::PhysicsConfig;
