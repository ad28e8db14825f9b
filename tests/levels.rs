//! Every published level parses; malformed level files are rejected with an error that names
//! the file, the place in it and what is wrong.

use serde_json::{json, Value};
use vtools::catalog::{self, Group};
use vtools::level::{GoalCondition, Level, ObjectShape};

fn basic() -> Value {
    serde_json::from_str(catalog::entry("Basic").unwrap().json).unwrap()
}

/// Parses `v` as file "bad.json" and returns the error's location and message.
fn error_of(v: &Value) -> (String, String) {
    let e = Level::from_json("bad.json", &v.to_string()).expect_err("the level should be rejected");
    assert_eq!(e.file, "bad.json");
    (e.location, e.message)
}

fn assert_rejected(v: Value, location: &str, message_part: &str) {
    let (loc, msg) = error_of(&v);
    assert_eq!(loc, location, "message was: {msg}");
    assert!(msg.contains(message_part), "at {loc}: '{msg}' does not mention '{message_part}'");
}

#[test]
fn every_level_parses() {
    let mut counts = [0; 4];
    for e in catalog::ENTRIES {
        let level = catalog::load(e.id).unwrap_or_else(|err| panic!("{}: {err}", e.id));
        assert_eq!(level.id, e.id);
        assert_eq!(level.tools.len(), 3, "{}", e.id);
        assert!(level.objects.iter().any(|o| o.name == "_BottomWall"), "{}", e.id);
        counts[e.group as usize] += 1;
    }
    assert_eq!(counts, [20, 10, 1, 1], "original, validation, practice, intro");
    assert_eq!(catalog::ids(Group::Original).len(), 20);
    assert_eq!(catalog::resolve("all").unwrap().len(), 30);
}

#[test]
fn schema_features_used_by_the_published_levels() {
    let fm = catalog::load("FridgeMagnet").unwrap();
    assert!(matches!(&fm.goal, GoalCondition::SpecificInGoal { obj, .. } if obj == "PLACED"));
    assert!(fm.objects.iter().any(|o| matches!(o.shape, ObjectShape::Compound { .. })));
    // Falling_v2 writes its duration and some material properties as strings ("3", "0.5").
    let fv2 = catalog::load("Falling_v2").unwrap();
    assert_eq!(fv2.goal.duration(), 3.0);
    assert_eq!(fv2.object("Object2").unwrap().friction, 0.5);
    let shove = catalog::load("Shove").unwrap();
    assert!(matches!(shove.goal, GoalCondition::SpecificTouch { .. }));
    let chaining = catalog::load("Chaining").unwrap();
    assert!(matches!(&chaining.goal, GoalCondition::ManyInGoal { objlist, .. } if objlist.len() == 4));
    assert_eq!(chaining.blocks.len(), 1);
    // Objects keep their file order; per-object properties override the defaults.
    let launch = catalog::load("Launch_A").unwrap();
    assert_eq!(launch.objects[0].name, "_LeftWall");
    let table_b = catalog::load("Table_B").unwrap();
    let goal = table_b.object("Goal").unwrap();
    assert!(matches!(&goal.shape, ObjectShape::Container { inner_color: None, .. }));
    // Initial velocities (the published ones are all [0, 0]).
    let mut v = basic();
    v["world"]["objects"]["Ball"]["velocity"] = json!([30, -5]);
    let lv = Level::from_json("v.json", &v.to_string()).unwrap();
    assert_eq!((lv.object("Ball").unwrap().velocity.x, lv.object("Ball").unwrap().velocity.y), (30.0, -5.0));
    assert_eq!(catalog::entry("Towers_B").unwrap().pair, Some("Towers"));
    assert_eq!(catalog::entry("Table_A").unwrap().pair, Some("Table"));
    assert_eq!(catalog::entry("Basic").unwrap().pair, None);
}

#[test]
fn invalid_json() {
    let e = Level::from_json("broken.json", "{\"world\": [1, 2").unwrap_err();
    assert_eq!(e.file, "broken.json");
    assert!(e.message.contains("invalid JSON"), "{e}");
}

#[test]
fn a_file_that_is_not_an_object_is_refused_at_the_top_level() {
    // An array is refused before its values are parsed, so an unfinished one says the same.
    for (text, got) in
        [("[]", "an array"), ("  \n[1, 2, 3]", "an array"), ("[1, 2", "an array"), ("42", "a number"), ("null", "null")]
    {
        let e = Level::from_json("top.json", text).unwrap_err();
        assert_eq!((e.file.as_str(), e.location.as_str()), ("top.json", "(top level)"), "{text}: {e}");
        assert_eq!(e.message, format!("expected an object, got {got}"), "{text}: {e}");
    }
}

#[test]
fn missing_fields() {
    let mut v = basic();
    v.as_object_mut().unwrap().remove("world");
    assert_rejected(v, "(top level)", "missing field 'world'");
    let mut v = basic();
    v["world"]["objects"]["Ball"].as_object_mut().unwrap().remove("radius");
    assert_rejected(v, "world.objects.Ball", "missing field 'radius'");
    let mut v = basic();
    v["world"].as_object_mut().unwrap().remove("gcond");
    assert_rejected(v, "world", "missing field 'gcond'");
    let mut v = basic();
    v["world"]["objects"]["Table"].as_object_mut().unwrap().remove("vertices");
    assert_rejected(v, "world.objects.Table", "missing field 'vertices'");
}

#[test]
fn unknown_object_and_goal_types() {
    let mut v = basic();
    v["world"]["objects"]["Ball"]["type"] = json!("Blob");
    assert_rejected(v, "world.objects.Ball.type", "unknown object type 'Blob'");
    let mut v = basic();
    v["world"]["gcond"]["type"] = json!("Everywhere");
    assert_rejected(v, "world.gcond.type", "unknown goal type 'Everywhere'");
}

#[test]
fn wrong_types() {
    let mut v = basic();
    v["world"]["objects"]["Ball"]["radius"] = json!("fifteen");
    assert_rejected(v, "world.objects.Ball.radius", "expected a number, got a string");
    let mut v = basic();
    v["world"]["objects"]["Table"]["vertices"] = json!({"a": 1});
    assert_rejected(v, "world.objects.Table.vertices", "expected an array, got an object");
    let mut v = basic();
    v["world"]["objects"]["Ball"]["position"] = json!([100]);
    assert_rejected(v, "world.objects.Ball.position", "expected a point [x, y]");
    let mut v = basic();
    v["world"]["gcond"]["duration"] = json!("soon");
    assert_rejected(v, "world.gcond.duration", "got the string 'soon'");
}

#[test]
fn non_convex_and_degenerate_polygons() {
    let mut v = basic();
    v["world"]["objects"]["Table"]["vertices"] = json!([[0, 0], [150, 50], [300, 0], [150, 200]]);
    assert_rejected(v, "world.objects.Table.vertices", "not convex");
    let mut v = basic();
    v["world"]["objects"]["Table"]["vertices"] = json!([[0, 0], [100, 100], [200, 200]]);
    assert_rejected(v, "world.objects.Table.vertices", "zero area");
    let mut v = basic();
    v["world"]["objects"]["Table"]["vertices"] = json!([[0, 0], [100, 100]]);
    assert_rejected(v, "world.objects.Table.vertices", "at least 3 vertices");
    let mut v = basic();
    v["tools"]["obj2"] = json!([[[0, 0], [10, 10], [20, 0], [10, 30], [0, 20], [15, 15]]]);
    assert_rejected(v, "tools.obj2[0]", "not convex");
}

#[test]
fn non_finite_numbers() {
    // JSON has no NaN; an out-of-range literal is the way a non-finite number reaches us.
    let text = catalog::entry("Basic").unwrap().json.replace("\"radius\": 15", "\"radius\": 1e999");
    let e = Level::from_json("inf.json", &text).unwrap_err();
    assert!(e.to_string().contains("inf.json"), "{e}");
    let text = catalog::entry("Basic").unwrap().json.replace("[100, 215]", "[1e400, 215]");
    assert!(Level::from_json("inf.json", &text).is_err());
}

#[test]
fn duplicate_names() {
    let text = catalog::entry("Basic").unwrap().json.replacen(
        "\"Table\": {",
        "\"Ball\": {\"type\": \"Ball\", \"color\": \"blue\", \"density\": 1, \"position\": [500, 500], \"radius\": 5}, \"Table\": {",
        1,
    );
    let e = Level::from_json("dup.json", &text).unwrap_err();
    assert_eq!(e.location, "world.objects.Ball");
    assert!(e.message.contains("duplicate name 'Ball'"), "{e}");
    // A field given twice: which copy wins differs between JSON parsers, so neither does.
    let text = catalog::entry("Basic").unwrap().json.replacen("\"radius\": ", "\"radius\": 3, \"radius\": ", 1);
    let e = Level::from_json("dupfield.json", &text).unwrap_err();
    assert!(e.location.starts_with("world.objects.") && e.location.ends_with(".radius"), "{e}");
    assert!(e.message.contains("duplicate name 'radius'"), "{e}");
    let mut v = basic();
    v["toolNames"] = json!(["obj1", "obj1", "obj3"]);
    assert_rejected(v, "toolNames[1]", "duplicate tool name 'obj1'");
}

#[test]
fn goal_naming_a_missing_object() {
    let mut v = basic();
    v["world"]["gcond"]["obj"] = json!("Ghost");
    assert_rejected(v, "world.gcond.obj", "'Ghost', which is not an object");
    let mut v = basic();
    v["world"]["gcond"]["goal"] = json!("Nowhere");
    assert_rejected(v, "world.gcond.goal", "'Nowhere'");
    let mut v = basic();
    v["world"]["gcond"]["goal"] = json!("Ball");
    assert_rejected(v, "world.gcond.goal", "not a Goal or Container");
}

#[test]
fn empty_and_unlisted_tools() {
    let mut v = basic();
    v["tools"]["obj3"] = json!([]);
    assert_rejected(v, "tools.obj3", "at least one polygon");
    let mut v = basic();
    v["toolNames"] = json!(["obj1", "obj2", "obj4"]);
    assert_rejected(v, "toolNames[2]", "'obj4', which is not in 'tools'");
    let mut v = basic();
    v["toolNames"] = json!(["obj1", "obj2"]);
    assert_rejected(v, "tools.obj3", "missing from 'toolNames'");
}

#[test]
fn bad_values() {
    let mut v = basic();
    v["world"]["objects"]["Ball"]["radius"] = json!(-3);
    assert_rejected(v, "world.objects.Ball.radius", "must be positive");
    let mut v = basic();
    v["world"]["objects"]["Ball"]["density"] = json!(-1);
    assert_rejected(v, "world.objects.Ball.density", "must not be negative");
    let mut v = basic();
    v["world"]["objects"]["Goal"]["width"] = json!(0);
    assert_rejected(v, "world.objects.Goal.width", "must be positive");
    let mut v = basic();
    v["world"]["gcond"]["duration"] = json!(-2);
    assert_rejected(v, "world.gcond.duration", "must not be negative");
    let mut v = basic();
    v["world"]["objects"]["PLACED"] = json!({"type": "Ball", "position": [1, 1], "radius": 1});
    assert_rejected(v, "world.objects.PLACED", "reserved");
}
