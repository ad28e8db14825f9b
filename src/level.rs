//! Levels in the authors' JSON schema (`world`, `tools`, `toolNames`, `sucText`), parsed and
//! validated into [`Level`]. Every error names the file, the object and the field.

use crate::geom::{self, Vec2};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

/// What is wrong with a level file, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {location}: {message}")]
pub struct LevelError {
    /// The file (or level id) being read.
    pub file: String,
    /// Where in the file: e.g. `world.objects.Ball.radius`.
    pub location: String,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Defaults {
    pub density: f64,
    pub friction: f64,
    pub elasticity: f64,
    pub color: String,
    pub bk_color: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type")]
pub enum ObjectShape {
    /// A convex polygon in world coordinates.
    Poly {
        vertices: Vec<Vec2>,
    },
    Ball {
        position: Vec2,
        radius: f64,
    },
    /// One body made of several convex polygons.
    Compound {
        polys: Vec<Vec<Vec2>>,
    },
    /// A sensor region (green); no physical presence.
    Goal {
        vertices: Vec<Vec2>,
    },
    /// A polyline with thick walls and an interior sensor (the polygon the points enclose).
    Container {
        points: Vec<Vec2>,
        width: f64,
        inner_color: Option<String>,
        outer_color: Option<String>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Object {
    pub name: String,
    pub shape: ObjectShape,
    pub color: Option<String>,
    /// 0 means static.
    pub density: f64,
    pub friction: f64,
    pub elasticity: f64,
    pub velocity: Vec2,
}

impl Object {
    /// The object moved by `d` (every point of its shape).
    pub fn translate(&mut self, d: Vec2) {
        let shift = |v: &mut Vec<Vec2>| v.iter_mut().for_each(|p| *p = *p + d);
        match &mut self.shape {
            ObjectShape::Poly { vertices } | ObjectShape::Goal { vertices } => shift(vertices),
            ObjectShape::Ball { position, .. } => *position = *position + d,
            ObjectShape::Compound { polys } => polys.iter_mut().for_each(shift),
            ObjectShape::Container { points, .. } => shift(points),
        }
    }

    pub fn is_static(&self) -> bool {
        self.density == 0.0 || matches!(self.shape, ObjectShape::Goal { .. })
    }
    /// A goal region (Goal) or a region-bearing object (Container).
    pub fn region(&self) -> Option<&[Vec2]> {
        match &self.shape {
            ObjectShape::Goal { vertices } => Some(vertices),
            ObjectShape::Container { points, .. } => Some(points),
            _ => None,
        }
    }
}

/// A grey region where tools may not be placed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Block {
    pub name: String,
    pub color: Option<String>,
    pub vertices: Vec<Vec2>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type")]
pub enum GoalCondition {
    /// `obj` in the region `goal` for `duration` s.
    SpecificInGoal { goal: String, obj: String, duration: f64 },
    /// Any object of `objlist` in `goal`, the timer running from the first entry until none is left.
    ManyInGoal { goal: String, objlist: Vec<String>, duration: f64 },
    /// Any dynamic object not in `exclusions` in `goal`.
    AnyInGoal { goal: String, exclusions: Vec<String>, duration: f64 },
    /// Solid contact between `obj` and `goal`.
    SpecificTouch { goal: String, obj: String, duration: f64 },
}

impl GoalCondition {
    pub fn duration(&self) -> f64 {
        match self {
            GoalCondition::SpecificInGoal { duration, .. }
            | GoalCondition::ManyInGoal { duration, .. }
            | GoalCondition::AnyInGoal { duration, .. }
            | GoalCondition::SpecificTouch { duration, .. } => *duration,
        }
    }
    pub fn goal(&self) -> &str {
        match self {
            GoalCondition::SpecificInGoal { goal, .. }
            | GoalCondition::ManyInGoal { goal, .. }
            | GoalCondition::AnyInGoal { goal, .. }
            | GoalCondition::SpecificTouch { goal, .. } => goal,
        }
    }
    /// The objects whose distance to the goal the model's reward measures (red objects).
    pub fn target_objects(&self) -> Vec<String> {
        match self {
            GoalCondition::SpecificInGoal { obj, .. } | GoalCondition::SpecificTouch { obj, .. } => {
                vec![obj.clone()]
            }
            GoalCondition::ManyInGoal { objlist, .. } => objlist.clone(),
            GoalCondition::AnyInGoal { .. } => vec![],
        }
    }
}

/// A tool: convex polygons relative to the placement point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tool {
    pub name: String,
    pub polys: Vec<Vec<Vec2>>,
}

impl Tool {
    /// The tool's shape and size in words, for listings: "bar 80 x 10", "block 40 x 40",
    /// "triangle 60 x 40", "5-sided 60 x 50", "disc 80 x 80" (a many-sided polygon),
    /// "compound of 3, 70 x 50". Sizes are the bounding box in px.
    pub fn describe(&self) -> String {
        let pts = || self.polys.iter().flatten();
        let (lo, hi) = pts().fold(
            (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY)),
            |(lo, hi), v| (Vec2::new(lo.x.min(v.x), lo.y.min(v.y)), Vec2::new(hi.x.max(v.x), hi.y.max(v.y))),
        );
        let (w, h) = (hi.x - lo.x, hi.y - lo.y);
        let size = format!("{} x {}", libm::round(w), libm::round(h));
        match self.polys.as_slice() {
            [p] => {
                let on_box = |v: &Vec2| (v.x == lo.x || v.x == hi.x) && (v.y == lo.y || v.y == hi.y);
                let kind = match p.len() {
                    4 if p.iter().all(on_box) && w.max(h) >= 3.0 * w.min(h) => "bar".to_string(),
                    4 if p.iter().all(on_box) => "block".to_string(),
                    3 => "triangle".to_string(),
                    n if n >= 12 => (if (w - h).abs() <= 0.05 * w.max(h) { "disc" } else { "oval" }).to_string(),
                    n => format!("{n}-sided"),
                };
                format!("{kind} {size}")
            }
            ps => format!("compound of {}, {size}", ps.len()),
        }
    }
}

/// The name a placed tool takes in the world (goal conditions may refer to it).
pub const PLACED: &str = "PLACED";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Level {
    pub id: String,
    pub dims: Vec2,
    /// The engine's basic time step (s).
    pub bts: f64,
    /// Downward acceleration (px/s^2).
    pub gravity: f64,
    pub defaults: Defaults,
    /// In file order (which is also the order bodies are created in).
    pub objects: Vec<Object>,
    pub blocks: Vec<Block>,
    pub goal: GoalCondition,
    /// In `toolNames` order.
    pub tools: Vec<Tool>,
    pub success_text: String,
}

impl Level {
    /// Parses a level file. `file` names it in error messages (a path or a level id); the
    /// level id is its stem.
    pub fn from_json(file: &str, text: &str) -> Result<Level, LevelError> {
        let err = |location: &str, message: String| LevelError {
            file: file.to_string(),
            location: location.to_string(),
            message,
        };
        // A level is an object: a file that opens an array is refused before its values are
        // built (50 MB of numbers would become about 1 GB of tree first).
        if text.trim_start().starts_with('[') {
            return Err(err("(top level)", "expected an object, got an array".to_string()));
        }
        let root: Json = serde_json::from_str(text).map_err(|e| err("(file)", format!("invalid JSON: {e}")))?;
        let id = std::path::Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| file.to_string());
        let p = Parser { file };
        p.unique_keys(&root, "")?;
        p.level(id, &root)
    }

    /// Parses a level file's bytes: text that is not UTF-8 is refused with the line and column
    /// of the first bad byte (a file saved in another encoding, or damaged).
    pub fn from_bytes(file: &str, bytes: &[u8]) -> Result<Level, LevelError> {
        match std::str::from_utf8(bytes) {
            Ok(text) => Level::from_json(file, text),
            Err(e) => {
                let good = &bytes[..e.valid_up_to()];
                let line = good.iter().filter(|&&b| b == b'\n').count() + 1;
                let line_start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
                let column = String::from_utf8_lossy(&good[line_start..]).chars().count() + 1;
                Err(LevelError {
                    file: file.to_string(),
                    location: "(file)".into(),
                    message: format!(
                        "not UTF-8 text: byte {} (line {line}, column {column}) is 0x{:02x}",
                        e.valid_up_to(),
                        bytes[e.valid_up_to()]
                    ),
                })
            }
        }
    }

    pub fn object(&self, name: &str) -> Option<&Object> {
        self.objects.iter().find(|o| o.name == name)
    }

    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }

    pub fn tool(&self, name: &str) -> Option<&Tool> {
        self.tools.iter().find(|t| t.name == name)
    }

    pub fn tool_names(&self) -> Vec<String> {
        self.tools.iter().map(|t| t.name.clone()).collect()
    }
}

// ---------------------------------------------------------------------------------------
// A JSON value that keeps object keys in file order and keeps duplicates, so that a
// duplicated name or field is an error instead of silently replacing the first.

#[derive(Clone, Debug)]
enum Json {
    Null,
    Bool,
    Number(f64),
    String(String),
    Array(Vec<Json>),
    Object(Vec<(String, Json)>),
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Json, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Json;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_unit<E>(self) -> Result<Json, E> {
                Ok(Json::Null)
            }
            fn visit_bool<E>(self, _: bool) -> Result<Json, E> {
                Ok(Json::Bool)
            }
            fn visit_i64<E>(self, n: i64) -> Result<Json, E> {
                Ok(Json::Number(n as f64))
            }
            fn visit_u64<E>(self, n: u64) -> Result<Json, E> {
                Ok(Json::Number(n as f64))
            }
            fn visit_f64<E>(self, n: f64) -> Result<Json, E> {
                Ok(Json::Number(n))
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<Json, E> {
                Ok(Json::String(s.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Json, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element()? {
                    v.push(x);
                }
                Ok(Json::Array(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Json, A::Error> {
                let mut v = Vec::new();
                while let Some((k, x)) = map.next_entry::<String, Json>()? {
                    v.push((k, x));
                }
                Ok(Json::Object(v))
            }
        }
        d.deserialize_any(V)
    }
}

impl Json {
    fn kind(&self) -> &'static str {
        match self {
            Json::Null => "null",
            Json::Bool => "a boolean",
            Json::Number(_) => "a number",
            Json::String(_) => "a string",
            Json::Array(_) => "an array",
            Json::Object(_) => "an object",
        }
    }
    fn get(&self, key: &str) -> Option<&Json> {
        match self {
            Json::Object(kv) => kv.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
}

/// The largest number a level may hold (px, px/s, px/s^2, material constants). Published levels
/// stay under 1,000; beyond 1e6 the physics' f32 loses sub-pixel precision and products such as
/// mass x velocity overflow to infinity.
pub const MAX_MAGNITUDE: f64 = 1e6;

/// At most this many points in one polygon, container or goal (published levels: 30), and this
/// many objects in a level (published: under 30). They bound the cost of a step, and so the time
/// 20 s of simulation can take.
pub const MAX_VERTICES: usize = 1000;
pub const MAX_OBJECTS: usize = 200;

struct Parser<'a> {
    file: &'a str,
}

type R<T> = Result<T, LevelError>;

impl Parser<'_> {
    fn err<T>(&self, loc: &str, message: impl Into<String>) -> R<T> {
        Err(LevelError { file: self.file.to_string(), location: loc.to_string(), message: message.into() })
    }

    fn field<'j>(&self, obj: &'j Json, loc: &str, key: &str) -> R<&'j Json> {
        match obj {
            Json::Object(_) => match obj.get(key) {
                Some(v) => Ok(v),
                None => self.err(loc, format!("missing field '{key}'")),
            },
            other => self.err(loc, format!("expected an object, got {}", other.kind())),
        }
    }

    /// A key given twice anywhere in the file (an object's name, or a field such as two
    /// `radius` in one ball) is an error: JSON parsers disagree on which copy wins.
    fn unique_keys(&self, v: &Json, loc: &str) -> R<()> {
        let at = |k: &str| if loc.is_empty() { k.to_string() } else { format!("{loc}.{k}") };
        match v {
            Json::Object(kv) => {
                let mut seen = std::collections::HashSet::with_capacity(kv.len());
                for (k, x) in kv {
                    if !seen.insert(k.as_str()) {
                        return self.err(&at(k), format!("duplicate name '{k}'"));
                    }
                    self.unique_keys(x, &at(k))?;
                }
                Ok(())
            }
            Json::Array(a) => a.iter().enumerate().try_for_each(|(i, x)| self.unique_keys(x, &format!("{loc}[{i}]"))),
            _ => Ok(()),
        }
    }

    fn entries<'j>(&self, v: &'j Json, loc: &str) -> R<&'j [(String, Json)]> {
        match v {
            Json::Object(kv) => Ok(kv),
            other => self.err(loc, format!("expected an object, got {}", other.kind())),
        }
    }

    fn number(&self, v: &Json, loc: &str) -> R<f64> {
        match v {
            Json::Number(n) if n.is_finite() && n.abs() <= MAX_MAGNITUDE => Ok(*n),
            Json::Number(n) if n.is_finite() => {
                self.err(loc, format!("{n} is out of range (at most {MAX_MAGNITUDE:e} in magnitude)"))
            }
            Json::Number(_) => self.err(loc, "number is not finite"),
            other => self.err(loc, format!("expected a number, got {}", other.kind())),
        }
    }

    fn string(&self, v: &Json, loc: &str) -> R<String> {
        match v {
            Json::String(s) => Ok(s.clone()),
            other => self.err(loc, format!("expected a string, got {}", other.kind())),
        }
    }

    /// Colours are strings or null (no fill).
    fn color(&self, v: Option<&Json>, loc: &str) -> R<Option<String>> {
        match v {
            None | Some(Json::Null) => Ok(None),
            Some(Json::String(s)) => Ok(Some(s.clone())),
            Some(other) => self.err(loc, format!("expected a colour name or null, got {}", other.kind())),
        }
    }

    fn array<'j>(&self, v: &'j Json, loc: &str) -> R<&'j [Json]> {
        match v {
            Json::Array(a) => Ok(a),
            other => self.err(loc, format!("expected an array, got {}", other.kind())),
        }
    }

    fn point(&self, v: &Json, loc: &str) -> R<Vec2> {
        let a = self.array(v, loc)?;
        if a.len() != 2 {
            return self.err(loc, format!("expected a point [x, y], got an array of {} items", a.len()));
        }
        Ok(Vec2::new(self.number(&a[0], &format!("{loc}[0]"))?, self.number(&a[1], &format!("{loc}[1]"))?))
    }

    fn points(&self, v: &Json, loc: &str) -> R<Vec<Vec2>> {
        let a = self.array(v, loc)?;
        if a.len() > MAX_VERTICES {
            return self.err(loc, format!("too many points ({}; at most {MAX_VERTICES})", a.len()));
        }
        a.iter().enumerate().map(|(i, p)| self.point(p, &format!("{loc}[{i}]"))).collect()
    }

    fn convex(&self, v: &Json, loc: &str) -> R<Vec<Vec2>> {
        let pts = self.points(v, loc)?;
        match geom::check_convex(&pts) {
            Ok(()) => Ok(pts),
            Err(defect) => self.err(loc, defect.to_string()),
        }
    }

    /// Numbers, or numeric strings: one published level writes "1" and "0.5" for material
    /// properties, which the original engine coerces to numbers.
    fn coerced_number(&self, v: &Json, loc: &str) -> R<f64> {
        match v {
            Json::String(s) => match s.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => self.number(&Json::Number(x), loc),
                _ => self.err(loc, format!("expected a number, got the string '{s}'")),
            },
            other => self.number(other, loc),
        }
    }

    fn non_negative(&self, v: &Json, loc: &str) -> R<f64> {
        let x = self.coerced_number(v, loc)?;
        if x < 0.0 {
            return self.err(loc, format!("must not be negative, got {x}"));
        }
        Ok(x)
    }

    fn opt_non_negative(&self, o: &Json, loc: &str, key: &str, default: f64) -> R<f64> {
        match o.get(key) {
            None => Ok(default),
            Some(v) => self.non_negative(v, &format!("{loc}.{key}")),
        }
    }

    fn level(&self, id: String, root: &Json) -> R<Level> {
        let world = self.field(root, "(top level)", "world")?;
        let dims_loc = "world.dims";
        let dims = self.point(self.field(world, "world", "dims")?, dims_loc)?;
        if dims.x <= 0.0 || dims.y <= 0.0 {
            return self.err(dims_loc, "dimensions must be positive");
        }
        let bts = self.number(self.field(world, "world", "bts")?, "world.bts")?;
        if bts <= 0.0 {
            return self.err("world.bts", "the time step must be positive");
        }
        let gravity = self.number(self.field(world, "world", "gravity")?, "world.gravity")?;
        let d = self.field(world, "world", "defaults")?;
        let defaults = Defaults {
            density: self.non_negative(self.field(d, "world.defaults", "density")?, "world.defaults.density")?,
            friction: self.non_negative(self.field(d, "world.defaults", "friction")?, "world.defaults.friction")?,
            elasticity: self
                .non_negative(self.field(d, "world.defaults", "elasticity")?, "world.defaults.elasticity")?,
            color: match d.get("color") {
                Some(v) => self.string(v, "world.defaults.color")?,
                None => "black".into(),
            },
            bk_color: match d.get("bk_color") {
                Some(v) => self.string(v, "world.defaults.bk_color")?,
                None => "white".into(),
            },
        };

        let mut objects = Vec::new();
        let entries = self.entries(self.field(world, "world", "objects")?, "world.objects")?;
        if entries.len() > MAX_OBJECTS {
            return self.err("world.objects", format!("too many objects ({}; at most {MAX_OBJECTS})", entries.len()));
        }
        for (name, o) in entries {
            if name == PLACED {
                return self.err(&format!("world.objects.{name}"), "the name PLACED is reserved for the placed tool");
            }
            objects.push(self.object(name, o, &defaults)?);
        }
        let mut blocks = Vec::new();
        if let Some(b) = world.get("blocks") {
            for (name, o) in self.entries(b, "world.blocks")? {
                let loc = format!("world.blocks.{name}");
                blocks.push(Block {
                    name: name.clone(),
                    color: self.color(o.get("color"), &format!("{loc}.color"))?,
                    vertices: self.convex(self.field(o, &loc, "vertices")?, &format!("{loc}.vertices"))?,
                });
            }
        }
        if let Some(c) = world.get("constraints") {
            if !self.entries(c, "world.constraints")?.is_empty() {
                return self.err("world.constraints", "constraints are not supported (no published level has any)");
            }
        }
        let goal = self.goal(self.field(world, "world", "gcond")?, &objects)?;
        let tools = self.tools(root)?;
        let success_text = match root.get("sucText") {
            Some(v) => self.string(v, "sucText")?,
            None => String::new(),
        };
        Ok(Level { id, dims, bts, gravity, defaults, objects, blocks, goal, tools, success_text })
    }

    fn object(&self, name: &str, o: &Json, defaults: &Defaults) -> R<Object> {
        let loc = format!("world.objects.{name}");
        let ty = self.string(self.field(o, &loc, "type")?, &format!("{loc}.type"))?;
        let f = |key: &str| format!("{loc}.{key}");
        let shape = match ty.as_str() {
            "Poly" => ObjectShape::Poly { vertices: self.convex(self.field(o, &loc, "vertices")?, &f("vertices"))? },
            "Goal" => ObjectShape::Goal { vertices: self.convex(self.field(o, &loc, "vertices")?, &f("vertices"))? },
            "Ball" => {
                let position = self.point(self.field(o, &loc, "position")?, &f("position"))?;
                let radius = self.number(self.field(o, &loc, "radius")?, &f("radius"))?;
                if radius <= 0.0 {
                    return self.err(&f("radius"), format!("radius must be positive, got {radius}"));
                }
                ObjectShape::Ball { position, radius }
            }
            "Compound" => {
                let polys = self.array(self.field(o, &loc, "polys")?, &f("polys"))?;
                if polys.is_empty() {
                    return self.err(&f("polys"), "a compound needs at least one polygon");
                }
                let polys = polys
                    .iter()
                    .enumerate()
                    .map(|(i, p)| self.convex(p, &format!("{loc}.polys[{i}]")))
                    .collect::<R<Vec<_>>>()?;
                ObjectShape::Compound { polys }
            }
            "Container" => {
                let points = self.points(self.field(o, &loc, "points")?, &f("points"))?;
                if points.len() < 3 {
                    return self.err(&f("points"), "a container needs at least 3 points");
                }
                let width = self.number(self.field(o, &loc, "width")?, &f("width"))?;
                if width <= 0.0 {
                    return self.err(&f("width"), format!("wall width must be positive, got {width}"));
                }
                if let Err(defect) = geom::check_convex(&points) {
                    return self.err(&f("points"), format!("the container's interior: {defect}"));
                }
                for (i, wall) in geom::container_walls(&points, width).iter().enumerate() {
                    if let Err(defect) = geom::check_convex(wall) {
                        return self.err(&f("points"), format!("wall segment {i}: {defect}"));
                    }
                }
                ObjectShape::Container {
                    points,
                    width,
                    inner_color: self.color(o.get("innerColor"), &f("innerColor"))?,
                    outer_color: self.color(o.get("outerColor"), &f("outerColor"))?,
                }
            }
            other => {
                return self.err(
                    &f("type"),
                    format!("unknown object type '{other}' (expected Poly, Ball, Compound, Goal or Container)"),
                )
            }
        };
        let velocity = match o.get("velocity") {
            None | Some(Json::Null) => Vec2::ZERO,
            Some(v) => self.point(v, &f("velocity"))?,
        };
        Ok(Object {
            name: name.to_string(),
            color: self.color(o.get("color"), &f("color"))?,
            density: self.opt_non_negative(o, &loc, "density", defaults.density)?,
            friction: self.opt_non_negative(o, &loc, "friction", defaults.friction)?,
            elasticity: self.opt_non_negative(o, &loc, "elasticity", defaults.elasticity)?,
            velocity,
            shape,
        })
    }

    /// Durations are numbers or numeric strings ("3"), as the original engine coerces them.
    fn duration(&self, v: &Json, loc: &str) -> R<f64> {
        let d = self.coerced_number(v, loc)?;
        if d < 0.0 {
            return self.err(loc, format!("duration must not be negative, got {d}"));
        }
        Ok(d)
    }

    fn goal(&self, g: &Json, objects: &[Object]) -> R<GoalCondition> {
        let loc = "world.gcond";
        let ty = self.string(self.field(g, loc, "type")?, "world.gcond.type")?;
        let duration = self.duration(self.field(g, loc, "duration")?, "world.gcond.duration")?;
        let goal = self.string(self.field(g, loc, "goal")?, "world.gcond.goal")?;
        let find = |name: &str, at: &str| -> R<Option<&Object>> {
            if name == PLACED {
                return Ok(None);
            }
            match objects.iter().find(|o| o.name == name) {
                Some(o) => Ok(Some(o)),
                None => self.err(at, format!("names '{name}', which is not an object of this level")),
            }
        };
        let need_region = |at: &str| -> R<()> {
            match find(&goal, at)? {
                Some(o) if o.region().is_some() => Ok(()),
                Some(o) => self.err(at, format!("'{}' is not a Goal or Container region", o.name)),
                None => self.err(at, "the placed tool cannot be a goal region"),
            }
        };
        let obj_field = |key: &str| -> R<String> {
            let at = format!("world.gcond.{key}");
            let name = self.string(self.field(g, loc, key)?, &at)?;
            find(&name, &at)?;
            Ok(name)
        };
        let names = |key: &str| -> R<Vec<String>> {
            let at = format!("world.gcond.{key}");
            let list = self.array(self.field(g, loc, key)?, &at)?;
            list.iter()
                .enumerate()
                .map(|(i, v)| {
                    let at_i = format!("{at}[{i}]");
                    let n = self.string(v, &at_i)?;
                    find(&n, &at_i)?;
                    Ok(n)
                })
                .collect()
        };
        Ok(match ty.as_str() {
            "SpecificInGoal" => {
                need_region("world.gcond.goal")?;
                GoalCondition::SpecificInGoal { obj: obj_field("obj")?, goal, duration }
            }
            "ManyInGoal" => {
                need_region("world.gcond.goal")?;
                let objlist = names("objlist")?;
                if objlist.is_empty() {
                    return self.err("world.gcond.objlist", "the list of objects is empty");
                }
                GoalCondition::ManyInGoal { objlist, goal, duration }
            }
            "AnyInGoal" => {
                need_region("world.gcond.goal")?;
                let exclusions = if g.get("exclusions").is_some() { names("exclusions")? } else { vec![] };
                GoalCondition::AnyInGoal { exclusions, goal, duration }
            }
            "SpecificTouch" => {
                find(&goal, "world.gcond.goal")?;
                GoalCondition::SpecificTouch { obj: obj_field("obj")?, goal, duration }
            }
            other => {
                return self.err(
                    "world.gcond.type",
                    format!(
                        "unknown goal type '{other}' (expected SpecificInGoal, ManyInGoal, AnyInGoal or SpecificTouch)"
                    ),
                )
            }
        })
    }

    fn tools(&self, root: &Json) -> R<Vec<Tool>> {
        let tools = self.field(root, "(top level)", "tools")?;
        let entries = self.entries(tools, "tools")?;
        let order: Vec<String> = match root.get("toolNames") {
            Some(v) => self
                .array(v, "toolNames")?
                .iter()
                .enumerate()
                .map(|(i, n)| self.string(n, &format!("toolNames[{i}]")))
                .collect::<R<_>>()?,
            None => entries.iter().map(|(k, _)| k.clone()).collect(),
        };
        if order.is_empty() {
            return self.err("tools", "a level needs at least one tool");
        }
        let mut out = Vec::new();
        for (i, name) in order.iter().enumerate() {
            if order[..i].contains(name) {
                return self.err(&format!("toolNames[{i}]"), format!("duplicate tool name '{name}'"));
            }
            let loc = format!("tools.{name}");
            let Some((_, t)) = entries.iter().find(|(k, _)| k == name) else {
                return self.err(&format!("toolNames[{i}]"), format!("names '{name}', which is not in 'tools'"));
            };
            let polys = self.array(t, &loc)?;
            if polys.is_empty() {
                return self.err(&loc, "a tool needs at least one polygon");
            }
            let polys =
                polys.iter().enumerate().map(|(j, p)| self.convex(p, &format!("{loc}[{j}]"))).collect::<R<Vec<_>>>()?;
            out.push(Tool { name: name.clone(), polys });
        }
        if let Some((extra, _)) = entries.iter().find(|(k, _)| !order.contains(k)) {
            return self.err(&format!("tools.{extra}"), "this tool is missing from 'toolNames'");
        }
        Ok(out)
    }
}
