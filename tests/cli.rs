//! What a new user of the command line meets: `replay`'s handling of rows it cannot replay,
//! `run`'s printed level time and help, and `levels` listing each level's tools.

use std::path::PathBuf;
use std::process::Command;

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vtools")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn temp_csv(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vtools-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const HEADER: &str = "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace\n";

/// Two good Basic rows (a solution and a miss) around one bad row at line 3.
fn with_bad_row(bad: &str) -> String {
    format!("{HEADER}p,Basic,0,obj2,82,416,100,True,1,True\n{bad}\np,Basic,2,obj1,85,252,300,True,1,False\n")
}

#[test]
fn replay_refuses_a_tool_the_level_does_not_have_with_its_line() {
    let csv = temp_csv("tool.csv", &with_bad_row("p,Basic,1,obj9,82,416,200,True,1,True"));
    let (ok, out, err) = cli(&["replay", "--placements", csv.to_str().unwrap()]);
    assert!(!ok, "an unknown tool must not be counted as a disagreement: {out}");
    assert!(err.contains("line 3") && err.contains("'obj9'") && err.contains("obj1, obj2, obj3"), "{err}");
    assert!(err.contains("tool.csv"), "names the file: {err}");
}

#[test]
fn replay_still_refuses_an_unknown_level_with_its_line() {
    let csv = temp_csv("level.csv", &with_bad_row("p,Basik,1,obj1,82,416,200,True,1,True"));
    let (ok, _, err) = cli(&["replay", "--placements", csv.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("line 3") && err.contains("Basik"), "{err}");
}

#[test]
fn replay_skip_bad_leaves_out_and_reports_each_bad_row() {
    let csv = temp_csv("skip.csv", &with_bad_row("p,Basic,1,obj9,82,416,200,True,1,True"));
    let (ok, out, err) = cli(&["replay", "--placements", csv.to_str().unwrap(), "--skip-bad", "--json"]);
    assert!(ok, "{err}");
    assert!(err.contains("skipped line 3") && err.contains("1 row(s) skipped"), "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(v["skipped"], 1);
    // The two good rows replay to their recorded outcomes.
    assert_eq!((v["total"].as_u64(), v["agree"].as_u64()), (Some(2), Some(2)), "{v}");
}

#[test]
fn replay_runs_reads_model_runs_with_the_last_placement_of_a_solved_run_as_its_success() {
    // Run 0 misses (obj1 at 85, 252) and then solves (obj2 at 82, 416); run 1 misses 11 times
    // (unsolved), the last of them at the solving spot: recorded as a failure, so it disagrees.
    let mut csv = String::from("Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n");
    csv.push_str("Basic,0,0,2,obj1,85,252\nBasic,0,1,2,obj2,82,416\n");
    for a in 0..10 {
        csv.push_str(&format!("Basic,1,{a},11,obj1,85,252\n"));
    }
    csv.push_str("Basic,1,10,11,obj2,82,416\n");
    let runs = temp_csv("runs.csv", &csv);
    let dis = runs.with_file_name("runs-dis.csv");
    let args = ["replay", "--runs", runs.to_str().unwrap(), "--json", "--disagreements", dis.to_str().unwrap()];
    let (ok, out, err) = cli(&args);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!((v["total"].as_u64(), v["agree"].as_u64()), (Some(13), Some(12)), "{v}");
    let share = |k: &str| v[k].as_f64().unwrap() * 13.0;
    assert!((share("recorded_solved") - 1.0).abs() < 1e-9, "one recorded success: {v}");
    assert!((share("ours_solved") - 2.0).abs() < 1e-9, "two successes here: {v}");
    let d = std::fs::read_to_string(&dis).unwrap();
    assert_eq!(d.lines().count(), 2, "{d}");
    assert!(d.lines().nth(1).unwrap().contains("run 1,Basic,10,obj2,82,416,False,,True"), "{d}");
    let (ok, _, err) = cli(&["replay", "--runs", runs.to_str().unwrap(), "--placements", runs.to_str().unwrap()]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");
    // A TotalAttempts no run can have is refused with its line, as `compare` refuses it.
    let bad = temp_csv(
        "runs-bad.csv",
        "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\nBasic,0,0,1,obj2,82,416\nBasic,1,0,12,obj1,85,252\n",
    );
    let (ok, _, err) = cli(&["replay", "--runs", bad.to_str().unwrap()]);
    assert!(!ok, "{err}");
    assert!(
        err.contains("runs-bad.csv") && err.contains("line 3") && err.contains("TotalAttempts 12 is outside 1..=11"),
        "{err}"
    );
}

#[test]
fn run_prints_level_time_as_the_tick_it_is() {
    // Level time is a float sum of 0.1 s ticks: tick 87 sums to 8.700000000000001.
    let (ok, out, err) = cli(&["run", "Basic", "obj2", "82", "416"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["outcome"]["status"], "solved");
    assert!(out.contains("\"time_s\":8.7,") || out.contains("\"time_s\":8.7}"), "{out}");
}

#[test]
fn run_help_says_what_tool_x_y_and_the_digest_are() {
    let (ok, out, _) = cli(&["run", "--help"]);
    assert!(ok);
    for needle in ["obj1, obj2 or obj3", "x in world px", "y in world px", "y points up", "--every"] {
        assert!(out.contains(needle), "'{needle}' missing from run --help:\n{out}");
    }
    assert!(out.contains("digest") && out.contains("recording interval"), "{out}");
}

#[test]
fn levels_lists_every_levels_tools() {
    let (ok, out, _) = cli(&["levels"]);
    assert!(ok);
    let basic = out.lines().find(|l| l.starts_with("Basic ")).unwrap();
    assert!(basic.contains("obj1: 4-sided 60 x 30") && basic.contains("obj3: bar 80 x 10"), "{basic}");
    let (ok, out, _) = cli(&["levels", "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let levels = v.as_array().unwrap();
    assert_eq!(levels.len(), 32);
    assert!(levels.iter().all(|l| l["tools"].as_array().map(|t| t.len()) == Some(3)), "three tools each");
    let falling = levels.iter().find(|l| l["id"] == "Falling_A").unwrap();
    assert_eq!(falling["tools"][1]["shape"], "disc 80 x 80");
    assert_eq!(falling["tools"][2]["shape"], "compound of 5, 89 x 48");
}
