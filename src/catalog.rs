//! The built-in levels (compiled in from `levels/`), in a stable order, with their
//! experiment groups and matched pairs.

use crate::level::{Level, LevelError};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Group {
    /// The 20 levels of experiment 1.
    Original,
    /// The 10 levels of experiment 2.
    Validation,
    /// FridgeMagnet, played by everyone at a random point of experiment 1.
    Practice,
    /// The instructions' introduction level (not part of any published experiment).
    Intro,
}

impl Group {
    pub fn as_str(self) -> &'static str {
        match self {
            Group::Original => "original",
            Group::Validation => "validation",
            Group::Practice => "practice",
            Group::Intro => "intro",
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct Entry {
    pub id: &'static str,
    pub group: Group,
    /// The matched pair (Falling, Launch, ...) for the A/B levels of experiment 1.
    pub pair: Option<&'static str>,
    #[serde(skip)]
    pub json: &'static str,
}

macro_rules! levels {
    ($($group:ident $dir:literal [$($id:literal),* $(,)?])*) => {
        &[$($(Entry {
            id: $id,
            group: Group::$group,
            pair: pair_of($id),
            json: include_str!(concat!("../levels/", $dir, "/", $id, ".json")),
        },)*)*]
    };
}

const fn pair_of(id: &str) -> Option<&'static str> {
    // Matched pairs are the ids ending in _A / _B.
    let b = id.as_bytes();
    let n = b.len();
    if n < 3 || b[n - 2] != b'_' || (b[n - 1] != b'A' && b[n - 1] != b'B') {
        return None;
    }
    Some(match b[0] {
        b'F' => "Falling",
        b'L' => "Launch",
        b'P' => "Prevention",
        b'S' => "Shafts",
        b'T' if b[1] == b'a' => "Table",
        b'T' => "Towers",
        _ => return None,
    })
}

/// Every built-in level: the 20 original, the 10 validation, the practice and the intro level.
pub const ENTRIES: &[Entry] = levels! {
    Original "original" [
        "Basic", "Bridge", "Catapult", "Chaining", "Falling_A", "Falling_B", "Gap", "Launch_A",
        "Launch_B", "Prevention_A", "Prevention_B", "SeeSaw", "Shafts_A", "Shafts_B", "Table_A",
        "Table_B", "Towers_A", "Towers_B", "Unbox", "Unsupport",
    ]
    Validation "validation" [
        "Balance", "Basic_v2", "Collapse", "Falling_v2", "Launch_v2", "Remove", "Shove", "Spiky",
        "Table_v2", "Trap",
    ]
    Practice "practice" ["FridgeMagnet"]
    Intro "intro" ["Intro"]
};

pub fn entry(id: &str) -> Option<&'static Entry> {
    ENTRIES.iter().find(|e| e.id == id)
}

pub fn ids(group: Group) -> Vec<&'static str> {
    ENTRIES.iter().filter(|e| e.group == group).map(|e| e.id).collect()
}

/// Why a level could not be had from the catalog.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CatalogError {
    #[error("unknown level '{0}' (run `vtools levels` for the list)")]
    Unknown(String),
    #[error(transparent)]
    Invalid(#[from] LevelError),
}

/// Parses a built-in level.
pub fn load(id: &str) -> Result<Level, CatalogError> {
    let e = entry(id).ok_or_else(|| CatalogError::Unknown(id.to_string()))?;
    Ok(Level::from_json(&format!("{}/{}.json", e.group.as_str(), e.id), e.json)?)
}

/// Resolves a level list: `original`, `validation`, `all` (original + validation), or ids
/// separated by commas.
pub fn resolve(spec: &str) -> Result<Vec<&'static str>, CatalogError> {
    match spec {
        "original" => Ok(ids(Group::Original)),
        "validation" => Ok(ids(Group::Validation)),
        "all" => Ok(ENTRIES
            .iter()
            .filter(|e| matches!(e.group, Group::Original | Group::Validation))
            .map(|e| e.id)
            .collect()),
        list => list
            .split(',')
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
            .map(|s| entry(s).map(|e| e.id).ok_or_else(|| CatalogError::Unknown(s.to_string())))
            .collect(),
    }
}
