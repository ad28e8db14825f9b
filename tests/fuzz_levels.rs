//! Generated mutations of every shipped level file: each gives a `Level` or an error naming the
//! file and the place (object, field), never a panic, within a time bound; every mutated level
//! that parses also simulates 20 s (with no tool, and with a tool at a generated point) without
//! a panic, a non-finite pose or more physics steps than the horizon allows.
//!
//! `VTOOLS_FUZZ_CASES` sets the number of generated cases per property (default 1000; the long
//! local run in the README uses 100000).
#![cfg(not(target_arch = "wasm32"))]

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use vtools::simulate::{simulate_recorded, Action, Status};
use vtools::{catalog, Level, PhysicsConfig};

/// Parsing or refusing one file, however mangled, takes less than this (the 50 MB files
/// included). A hang detector, not a speed test: parses take milliseconds.
const PARSE_BOUND: Duration = Duration::from_secs(10);
/// 20 s of level time on any accepted level (a hang detector as well).
const SIM_BOUND: Duration = Duration::from_secs(60);

fn cases(default: u32) -> u32 {
    std::env::var("VTOOLS_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn shipped() -> Vec<(String, Value)> {
    catalog::ENTRIES.iter().map(|e| (format!("{}.json", e.id), serde_json::from_str(e.json).unwrap())).collect()
}

/// What a mutation does at the node it reaches.
#[derive(Clone, Debug)]
enum Mutation {
    Drop,
    Rename,
    Retype(u8),
    Number(f64),
    Polygon(u8),
    Duplicate,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        Just(Mutation::Drop),
        Just(Mutation::Rename),
        (0u8..6).prop_map(Mutation::Retype),
        prop_oneof![
            Just(1e308),
            Just(-1e308),
            Just(0.0),
            Just(-1.0),
            Just(-1e-300),
            Just(5e-324),
            Just(1e15),
            Just(-600.0),
            any::<f64>().prop_filter("JSON numbers are finite", |x| x.is_finite()),
        ]
        .prop_map(Mutation::Number),
        (0u8..8).prop_map(Mutation::Polygon),
        Just(Mutation::Duplicate),
    ]
}

/// Degenerate and hostile polygons (and point lists).
fn polygon(kind: u8) -> Value {
    match kind {
        0 => json!([[10, 10], [10, 10], [10, 10]]),
        1 => json!([[0, 0], [10, 0], [20, 0], [30, 0]]),
        2 => json!([[0, 0], [40, 40], [40, 0], [0, 40]]), // self-intersecting bow-tie
        3 => json!([[0, 0], [10, 0]]),
        4 => json!([]),
        5 => {
            // 100,000 vertices on a circle: convex, but huge.
            let n = 100_000;
            let pts: Vec<Value> = (0..n)
                .map(|i| {
                    let a = i as f64 * std::f64::consts::TAU / n as f64;
                    json!([300.0 + 50.0 * a.cos(), 300.0 + 50.0 * a.sin()])
                })
                .collect();
            Value::Array(pts)
        }
        6 => json!([[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]]),
        _ => json!([[100, 100], [100, 100.0000001], [100.0000001, 100]]),
    }
}

fn retyped(kind: u8) -> Value {
    match kind {
        0 => Value::Null,
        1 => json!(true),
        2 => json!("text"),
        3 => json!(42),
        4 => json!([1, 2, 3]),
        _ => json!({"a": 1}),
    }
}

/// Walks from `node` by `path` (each step picks a child by index modulo its children) and
/// applies `m` where the walk ends. Returns false when it reached nothing it could change.
fn mutate(node: &mut Value, path: &[usize], m: &Mutation) -> bool {
    if let Some((&step, rest)) = path.split_first() {
        match node {
            Value::Object(map) if !map.is_empty() => {
                let key = map.keys().nth(step % map.len()).unwrap().clone();
                match (rest.is_empty(), m) {
                    (true, Mutation::Drop) => {
                        map.remove(&key);
                        return true;
                    }
                    (true, Mutation::Rename) => {
                        let v = map.remove(&key).unwrap();
                        map.insert(format!("{key}_renamed"), v);
                        return true;
                    }
                    _ => return mutate(map.get_mut(&key).unwrap(), rest, m),
                }
            }
            Value::Array(a) if !a.is_empty() => {
                let i = step % a.len();
                if rest.is_empty() && matches!(m, Mutation::Drop) {
                    a.remove(i);
                    return true;
                }
                return mutate(&mut a[i], rest, m);
            }
            _ => {}
        }
    }
    match m {
        Mutation::Retype(k) => *node = retyped(*k),
        Mutation::Number(x) if node.is_number() => *node = json!(x),
        Mutation::Polygon(k) => *node = polygon(*k),
        // A copy next to the original: the same object twice in a list, or a longer polygon.
        Mutation::Duplicate if node.as_array().is_some_and(|a| !a.is_empty()) => {
            let a = node.as_array_mut().unwrap();
            a.push(a[0].clone());
        }
        _ => return false,
    }
    true
}

/// Byte-level damage to the file text.
#[derive(Clone, Debug)]
enum TextDamage {
    Truncate(usize),
    /// A number literal JSON cannot hold (NaN, infinities, out of range) at a number's place.
    BadNumber(usize, u8),
    /// The first object key written twice (serde_json's map would hide it).
    DuplicateKey,
    /// 100,000 nested arrays where a value was.
    DeepNesting(usize),
    /// Bytes that are not UTF-8 (a stray Latin-1 byte, a lone continuation byte, a cut
    /// multi-byte sequence) inserted at a character boundary.
    NotUtf8(usize, u8),
    None,
}

fn damage(text: &str, d: &TextDamage) -> Vec<u8> {
    if let TextDamage::NotUtf8(n, k) = d {
        let at = floor_char(text, n % text.len().max(1));
        let bad: &[u8] = [&[0xe9u8][..], &[0x80], &[0xe2, 0x82], &[0xff, 0xfe], &[0xc0, 0xaf]][*k as usize % 5];
        return [&text.as_bytes()[..at], bad, &text.as_bytes()[at..]].concat();
    }
    damage_text(text, d).into_bytes()
}

fn damage_text(text: &str, d: &TextDamage) -> String {
    match d {
        TextDamage::Truncate(n) => text[..floor_char(text, n % text.len().max(1))].to_string(),
        TextDamage::BadNumber(n, k) => {
            let bad = ["NaN", "Infinity", "-Infinity", "1e999", "-1e999", "0x10", "1.", "--1"][*k as usize % 8];
            let digits: Vec<usize> = text.match_indices(|c: char| c.is_ascii_digit()).map(|(i, _)| i).collect();
            let Some(&at) = digits.get(n % digits.len().max(1)) else {
                return text.to_string();
            };
            let end = at + text[at..].find(|c: char| !c.is_ascii_digit() && c != '.' && c != 'e').unwrap_or(0);
            format!("{}{}{}", &text[..at], bad, &text[end..])
        }
        TextDamage::DuplicateKey => {
            // (A mutation may have turned "objects" into something else: nothing to duplicate.)
            let Some(i) = text.find("\"objects\": {").or_else(|| text.find("\"objects\":{")) else {
                return text.to_string();
            };
            let open = i + text[i..].find('{').unwrap() + 1;
            let rest = &text[open..];
            // The first entry: up to the comma that ends it at depth 0.
            let mut depth = 0;
            let mut end = rest.len();
            for (j, c) in rest.char_indices() {
                match c {
                    '{' | '[' => depth += 1,
                    '}' | ']' if depth == 0 => {
                        end = j;
                        break;
                    }
                    '}' | ']' => depth -= 1,
                    ',' if depth == 0 => {
                        end = j;
                        break;
                    }
                    _ => {}
                }
            }
            let first = &rest[..end];
            format!("{}{},{}", &text[..open], first, rest)
        }
        TextDamage::DeepNesting(n) => {
            let colons: Vec<usize> = text.match_indices(':').map(|(i, _)| i).collect();
            let Some(&colon) = colons.get(n % colons.len().max(1)) else {
                return text.to_string();
            };
            let at = colon + 1;
            format!("{}{}{}{}", &text[..at], "[".repeat(100_000), "]".repeat(100_000), skip_value(&text[at..]))
        }
        TextDamage::None | TextDamage::NotUtf8(..) => text.to_string(),
    }
}

fn floor_char(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The text after the JSON value at the start of `s` (a rough scan, enough for these files).
fn skip_value(s: &str) -> &str {
    let s_trim = s.trim_start();
    let off = s.len() - s_trim.len();
    let mut depth = 0;
    let mut in_str = false;
    for (j, c) in s_trim.char_indices() {
        match c {
            '"' => in_str = !in_str,
            _ if in_str => {}
            '{' | '[' => depth += 1,
            '}' | ']' if depth == 0 => return &s[off + j..],
            '}' | ']' => {
                depth -= 1;
                if depth == 0 {
                    return &s[off + j + 1..];
                }
            }
            ',' if depth == 0 => return &s[off + j..],
            _ => {}
        }
    }
    ""
}

fn text_damage() -> impl Strategy<Value = TextDamage> {
    prop_oneof![
        6 => Just(TextDamage::None),
        2 => any::<usize>().prop_map(TextDamage::Truncate),
        2 => (any::<usize>(), any::<u8>()).prop_map(|(n, k)| TextDamage::BadNumber(n, k)),
        1 => Just(TextDamage::DuplicateKey),
        1 => any::<usize>().prop_map(TextDamage::DeepNesting),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(n, k)| TextDamage::NotUtf8(n, k)),
    ]
}

/// Whether a parser location (`world.objects.Ball.radius`, `toolNames[1]`, `tools.obj1[0][2]`)
/// names a place in the document `v`: every step exists, except that the last may be the
/// missing field the error is about. `(file)` and `(top level)` name the whole file.
fn names_a_place(v: &Value, loc: &str) -> bool {
    if loc.starts_with('(') {
        return true;
    }
    let mut steps: Vec<Result<&str, usize>> = Vec::new();
    for seg in loc.split('.') {
        let (key, idx) = seg.split_once('[').map_or((seg, ""), |(k, r)| (k, r));
        if !key.is_empty() {
            steps.push(Ok(key));
        }
        for i in idx.split(['[', ']']).filter(|s| !s.is_empty()) {
            match i.parse() {
                Ok(i) => steps.push(Err(i)),
                Err(_) => return false,
            }
        }
    }
    let mut node = v;
    for (k, step) in steps.iter().enumerate() {
        let next = match step {
            Ok(key) => node.get(*key),
            Err(i) => node.get(*i),
        };
        match next {
            Some(n) => node = n,
            None => return k + 1 == steps.len(),
        }
    }
    true
}

/// Parses the bytes of `file`: a level, or an error that names the file and a place in it.
/// `doc` is the document the bytes were written from, when they still are one (no damage to
/// the text): then the place must be in it.
fn parse(file: &str, bytes: &[u8], doc: Option<&Value>) -> Result<Option<Level>, TestCaseError> {
    let t0 = Instant::now();
    let r = Level::from_bytes(file, bytes);
    let dt = t0.elapsed();
    prop_assert!(dt < PARSE_BOUND, "parsing took {dt:?}");
    match r {
        Ok(level) => Ok(Some(level)),
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.starts_with(&format!("{file}: ")), "the error names the file: {msg}");
            prop_assert!(!e.location.is_empty() && !e.message.is_empty(), "a place and a reason: {msg}");
            if std::str::from_utf8(bytes).is_err() {
                prop_assert!(e.location == "(file)" && e.message.contains("not UTF-8"), "{msg}");
            }
            if let Some(doc) = doc {
                prop_assert!(names_a_place(doc, &e.location), "'{}' is not a place in the file: {msg}", e.location);
            }
            Ok(None)
        }
    }
}

/// 20 s of simulation: no panic (the test would fail), finite poses, bounded steps and time.
fn simulates(level: &Level, action: Option<&Action>) -> Result<(), TestCaseError> {
    let cfg = PhysicsConfig::default();
    let t0 = Instant::now();
    let (outcome, traj) = simulate_recorded(level, action, &cfg, 110);
    let dt = t0.elapsed();
    prop_assert!(dt < SIM_BOUND, "{}: simulating took {dt:?}", level.id);
    let max_steps = (cfg.horizon_s / cfg.tick_s).ceil() as u32 * cfg.steps_per_tick + cfg.steps_per_tick;
    prop_assert!(outcome.steps <= max_steps, "{} steps", outcome.steps);
    prop_assert!(outcome.time_s.is_finite() && outcome.time_s <= cfg.horizon_s + cfg.tick_s);
    if !matches!(outcome.status, Status::Invalid { .. }) {
        for (k, f) in traj.frames.iter().enumerate() {
            for (i, p) in f.iter().enumerate() {
                prop_assert!(
                    p.x.is_finite() && p.y.is_finite() && p.angle.is_finite(),
                    "{}: body {} at frame {k}: {p:?}",
                    level.id,
                    traj.names[i]
                );
            }
        }
    }
    Ok(())
}

fn runner(default_cases: u32) -> TestRunner {
    TestRunner::new(Config { cases: cases(default_cases), failure_persistence: None, ..Config::default() })
}

#[test]
fn mutated_levels_parse_or_name_the_place_and_accepted_ones_simulate() {
    let levels = shipped();
    let accepted = std::cell::Cell::new(0usize);
    let refused = std::cell::Cell::new(0usize);
    let strategy = (
        0..levels.len(),
        prop::collection::vec(any::<usize>(), 1..7),
        mutation(),
        text_damage(),
        (0u8..3, 0.0f64..600.0, 0.0f64..600.0),
    );
    let mut run = runner(1000);
    let result = run.run(&strategy, |(li, path, m, d, (tool, x, y))| {
        let (file, value) = &levels[li];
        let mut v = value.clone();
        mutate(&mut v, &path, &m);
        let text = damage(&serde_json::to_string_pretty(&v).unwrap(), &d);
        let doc = matches!(d, TextDamage::None).then_some(&v);
        match parse(file, &text, doc)? {
            Some(level) => {
                accepted.set(accepted.get() + 1);
                simulates(&level, None)?;
                if let Some(t) = level.tools.get(tool as usize) {
                    simulates(&level, Some(&Action::new(t.name.clone(), x, y)))?;
                }
            }
            None => refused.set(refused.get() + 1),
        }
        Ok(())
    });
    let (accepted, refused) = (accepted.get(), refused.get());
    eprintln!("level mutations: {} cases, {accepted} parsed and simulated, {refused} refused", accepted + refused);
    result.unwrap();
    assert!(accepted > 0 && refused > 0, "the mutations reach both outcomes");
}

#[test]
fn hostile_files_are_refused_by_name_quickly() {
    let base: Value = serde_json::from_str(catalog::entry("Basic").unwrap().json).unwrap();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = base.clone();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };
    let ball = |v: &mut Value| v["world"]["objects"]["Ball"].clone();
    let cases: Vec<(&str, String, &str)> = vec![
        ("negative radius", with(&|v| v["world"]["objects"]["Ball"]["radius"] = json!(-5)), "Ball"),
        ("zero radius", with(&|v| v["world"]["objects"]["Ball"]["radius"] = json!(0)), "Ball"),
        (
            "container of 2 points",
            with(&|v| v["world"]["objects"]["Goal"]["points"] = json!([[0, 0], [10, 0]])),
            "Goal",
        ),
        ("100,000-vertex tool", with(&|v| v["tools"]["obj1"] = json!([polygon(5)])), "obj1"),
        ("self-intersecting tool", with(&|v| v["tools"]["obj1"] = json!([polygon(2)])), "obj1"),
        ("collinear tool", with(&|v| v["tools"]["obj1"] = json!([polygon(1)])), "obj1"),
        ("huge ball", with(&|v| v["world"]["objects"]["Ball"]["position"] = json!([1e308, 1e308])), "Ball"),
        (
            "10,000 balls",
            with(&|v| {
                let b = ball(v);
                for i in 0..10_000 {
                    v["world"]["objects"][format!("B{i}")] = b.clone();
                }
            }),
            "objects",
        ),
        ("deep nesting", format!("{{\"world\": {}{}}}", "[".repeat(100_000), "]".repeat(100_000)), "(file)"),
        ("deep nesting at the top", format!("{}{}", "[".repeat(100_000), "]".repeat(100_000)), "(top level)"),
        ("50 MB of padding", format!("{{\"pad\": \"{}\"}}", "x".repeat(50 << 20)), "world"),
        ("50 MB of numbers", format!("[{}1]", "1,".repeat(25 << 20)), "(top level)"),
    ];
    for (what, text, place) in cases {
        let t0 = Instant::now();
        let r = Level::from_json("hostile.json", &text);
        let dt = t0.elapsed();
        assert!(dt < PARSE_BOUND, "{what}: {dt:?}");
        let msg = r.map(|_| "accepted".to_string()).unwrap_or_else(|e| e.to_string());
        assert!(msg.starts_with("hostile.json: ") && msg.contains(place), "{what}: {msg}");
    }
    // A file saved as Latin-1: the first byte that is not UTF-8 is named by line and column.
    let text = serde_json::to_string_pretty(&base).unwrap().replace("Get the red", "Get the r\u{e9}d");
    let at = text.find('\u{e9}').unwrap();
    let line = text[..at].matches('\n').count() + 1;
    let column = at - text[..at].rfind('\n').map_or(0, |i| i + 1) + 1;
    let latin1: Vec<u8> = text.chars().map(|c| c as u32 as u8).collect();
    let e = Level::from_bytes("latin1.json", &latin1).unwrap_err();
    assert_eq!(e.location, "(file)");
    assert!(e.message.contains(&format!("line {line}, column {column}")) && e.message.contains("0xe9"), "{e}");
}
