//! Goal conditions on small constructed scenes, with the original engine's timer semantics
//! (entry time = the level time of the tick, win checked once per 0.1 s tick, time summed in
//! floating point as the original does).

use serde_json::{json, Value};
use vtools::level::Level;
use vtools::simulate::{simulate, Status};
use vtools::PhysicsConfig;

fn level(objects: Value, gcond: Value) -> Level {
    let mut objs = json!({
        "_LeftWall": {"type": "Poly", "color": "black", "density": 0, "vertices": [[-1, -1], [-1, 601], [1, 601], [1, -1]]},
        "_BottomWall": {"type": "Poly", "color": "black", "density": 0, "vertices": [[-1, -1], [-1, 1], [601, 1], [601, -1]]},
        "_RightWall": {"type": "Poly", "color": "black", "density": 0, "vertices": [[599, -1], [599, 601], [601, 601], [601, -1]]},
    });
    for (k, v) in objects.as_object().unwrap() {
        objs[k] = v.clone();
    }
    let doc = json!({
        "world": {"dims": [600, 600], "bts": 0.01, "gravity": 200,
                  "defaults": {"density": 1, "friction": 0.5, "elasticity": 0.5, "color": "black", "bk_color": "white"},
                  "objects": objs, "blocks": {}, "constraints": {}, "gcond": gcond},
        "tools": {"obj1": [[[-5, -5], [-5, 5], [5, 5], [5, -5]]]},
        "toolNames": ["obj1"], "sucText": "test",
    });
    Level::from_json("test.json", &doc.to_string()).unwrap()
}

fn ball(x: f64, y: f64) -> Value {
    json!({"type": "Ball", "color": "red", "density": 1, "position": [x, y], "radius": 10, "elasticity": 0})
}

fn floor_goal() -> Value {
    json!({"type": "Goal", "color": "green", "density": 0, "vertices": [[100, 1], [100, 40], [200, 40], [200, 1]]})
}

/// The level time at which a condition that starts holding on tick `entry` and keeps
/// holding is won, summing 0.1 per tick in f64 like the original.
fn win_time(entry: u32, duration: f64) -> f64 {
    let mut t = 0.0f64;
    let mut tin = 0.0;
    for tick in 1.. {
        t += 0.1;
        if tick == entry {
            tin = t;
        }
        if tick >= entry && (duration - (t - tin)).max(0.0) == 0.0 {
            return tick as f64 * 0.1;
        }
    }
    unreachable!()
}

fn run(lv: &Level) -> (Status, f64) {
    let o = simulate(lv, None, &PhysicsConfig::default());
    (o.status, o.time_s)
}

#[test]
fn specific_in_goal_timer_counts_from_entry_tick() {
    // Resting inside the region from the start: entry on tick 1.
    let lv = level(
        json!({"Goal": floor_goal(), "Ball": ball(150.0, 11.0)}),
        json!({"type": "SpecificInGoal", "goal": "Goal", "obj": "Ball", "duration": 1}),
    );
    let (status, t) = run(&lv);
    assert_eq!(status, Status::Solved);
    assert_eq!(t, win_time(1, 1.0));
    assert!((t - 1.2).abs() < 1e-9, "1 s held from tick 1 is won on tick 12 (float rounding), got {t}");
    // A string duration behaves like the number.
    let lv = level(
        json!({"Goal": floor_goal(), "Ball": ball(150.0, 11.0)}),
        json!({"type": "SpecificInGoal", "goal": "Goal", "obj": "Ball", "duration": "2"}),
    );
    assert_eq!(run(&lv), (Status::Solved, win_time(1, 2.0)));
}

#[test]
fn specific_in_goal_needs_the_named_object() {
    // Another ball sits in the goal; the named one is elsewhere.
    let lv = level(
        json!({"Goal": floor_goal(), "Other": ball(150.0, 11.0), "Ball": ball(400.0, 11.0)}),
        json!({"type": "SpecificInGoal", "goal": "Goal", "obj": "Ball", "duration": 1}),
    );
    assert_eq!(run(&lv).0, Status::NotSolved);
}

#[test]
fn passing_through_the_region_resets_the_timer() {
    // A thin region high up: the ball falls through it in a few ticks and never comes back.
    let lv = level(
        json!({"Band": {"type": "Goal", "color": "green", "density": 0, "vertices": [[100, 300], [100, 310], [200, 310], [200, 300]]},
               "Ball": ball(150.0, 340.0)}),
        json!({"type": "SpecificInGoal", "goal": "Band", "obj": "Ball", "duration": 1}),
    );
    assert_eq!(run(&lv).0, Status::NotSolved);
    // With duration 0 the same passage wins on the tick it happens.
    let lv = level(
        json!({"Band": {"type": "Goal", "color": "green", "density": 0, "vertices": [[100, 300], [100, 310], [200, 310], [200, 300]]},
               "Ball": ball(150.0, 340.0)}),
        json!({"type": "SpecificInGoal", "goal": "Band", "obj": "Ball", "duration": 0}),
    );
    let (status, t) = run(&lv);
    assert_eq!(status, Status::Solved);
    assert!(t > 0.1 && t < 1.0, "{t}");
}

#[test]
fn many_in_goal_any_listed_object_counts() {
    let gc = json!({"type": "ManyInGoal", "goal": "Goal", "objlist": ["A", "B"], "duration": 1});
    let lv = level(json!({"Goal": floor_goal(), "A": ball(400.0, 11.0), "B": ball(150.0, 11.0)}), gc.clone());
    assert_eq!(run(&lv), (Status::Solved, win_time(1, 1.0)));
    // An unlisted object in the goal does not count.
    let lv = level(
        json!({"Goal": floor_goal(), "A": ball(400.0, 11.0), "B": ball(450.0, 11.0), "C": ball(150.0, 11.0)}),
        gc,
    );
    assert_eq!(run(&lv).0, Status::NotSolved);
}

#[test]
fn any_in_goal_respects_exclusions() {
    let gc = |excl: Value| json!({"type": "AnyInGoal", "goal": "Goal", "exclusions": excl, "duration": 1});
    let lv = level(json!({"Goal": floor_goal(), "A": ball(150.0, 11.0)}), gc(json!([])));
    assert_eq!(run(&lv).0, Status::Solved);
    let lv = level(json!({"Goal": floor_goal(), "A": ball(150.0, 11.0)}), gc(json!(["A"])));
    assert_eq!(run(&lv).0, Status::NotSolved);
}

#[test]
fn specific_touch_wins_on_contact() {
    let strip =
        json!({"type": "Poly", "color": "green", "density": 0, "vertices": [[100, 1], [100, 20], [200, 20], [200, 1]]});
    let gc = json!({"type": "SpecificTouch", "goal": "Strip", "obj": "Ball", "duration": 0});
    // Dropped onto the strip from 100 px: touches after about 1 s.
    let lv = level(json!({"Strip": strip.clone(), "Ball": ball(150.0, 130.0)}), gc.clone());
    let (status, t) = run(&lv);
    assert_eq!(status, Status::Solved);
    assert!(t > 0.8 && t < 1.3, "{t}");
    // Dropped beside it: never touches.
    let lv = level(json!({"Strip": strip, "Ball": ball(400.0, 130.0)}), gc);
    assert_eq!(run(&lv).0, Status::NotSolved);
}
