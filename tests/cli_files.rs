//! The CLI's level arguments take level files as well as ids: an exported or hand-made file
//! runs through `grid` and `eval` exactly as the built-in level with the same content.

use std::process::Command;

fn vtools(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vtools")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("vtools-cli-files-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A copy of Basic under another id, in a temporary file.
fn basic_copy(dir: &std::path::Path, id: &str) -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/levels/original/Basic.json")).unwrap();
    let path = dir.join(format!("{id}.json"));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn a_level_file_that_is_not_utf8_is_named_with_the_place_of_its_first_bad_byte() {
    let dir = scratch("latin1");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/levels/original/Basic.json")).unwrap();
    // "Get the red ball" with an e-acute saved as Latin-1 (one byte, 0xe9).
    let at = text.find("red ball").unwrap() + 1;
    let bytes = [&text.as_bytes()[..at], &[0xe9], &text.as_bytes()[at + 1..]].concat();
    let path = dir.join("Latin1.json");
    std::fs::write(&path, bytes).unwrap();
    let file = path.display().to_string();
    for cmd in [vec!["levels", &file], vec!["run", &file, "obj1", "90", "400"], vec!["grid", &file, "--step", "100"]] {
        let (ok, _, err) = vtools(&cmd);
        assert!(!ok, "{cmd:?} accepted it");
        let column = at + 1;
        assert!(
            err.contains(&file)
                && err.contains(&format!("not UTF-8 text: byte {at} (line 1, column {column}) is 0xe9")),
            "{cmd:?}: {err}"
        );
    }
}

#[test]
fn grid_refuses_a_step_that_would_never_end() {
    for (step, says) in [("1e-20", "more than 1000000"), ("0", "positive"), ("NaN", "positive")] {
        let (ok, _, err) = vtools(&["grid", "Basic", "--step", step]);
        assert!(!ok, "--step {step} was accepted");
        assert!(err.contains("--step") && err.contains(says), "--step {step}: {err}");
    }
}

#[test]
fn grid_on_a_file_equals_grid_on_the_level() {
    let dir = scratch("grid");
    let file = basic_copy(&dir, "MyBasic");
    let (ok, by_id, err) = vtools(&["grid", "Basic", "--step", "60"]);
    assert!(ok, "{err}");
    let (ok, by_file, err) = vtools(&["grid", &file, "--step", "60"]);
    assert!(ok, "{err}");
    // Same numbers, the file's level named by its file name.
    let words = |s: &str| s.replace("MyBasic", "Basic").split_whitespace().collect::<Vec<_>>().join(" ");
    assert_eq!(words(&by_file), words(&by_id));
    assert!(by_id.contains("solved      5"), "Basic has solutions on this grid: {by_id}");
    assert!(by_file.contains("MyBasic"), "{by_file}");
}

#[test]
fn eval_on_files_and_ids_writes_catalog_levels_then_files() {
    let dir = scratch("eval");
    let file = basic_copy(&dir, "MyBasic");
    let out = dir.join("runs.csv");
    let levels = format!("{file},Gap");
    let (ok, _, err) = vtools(&[
        "eval",
        "--model",
        "guessing",
        "--levels",
        &levels,
        "--runs",
        "2",
        "--seed",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // Not a terminal: progress comes as plain lines, the last one at the last run.
    assert!(err.lines().any(|l| l.starts_with("eval: 1/4 runs")), "{err}");
    assert!(err.lines().any(|l| l.starts_with("eval: 4/4 runs") && l.contains("eta 0 s")), "{err}");
    let csv = std::fs::read_to_string(&out).unwrap();
    let trials: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    let first_file = trials.iter().position(|t| *t == "MyBasic").expect("the file's runs are written");
    assert!(trials[..first_file].iter().all(|t| *t == "Gap") && first_file > 0, "{trials:?}");
    // The same id twice is refused, naming the file.
    let twice = format!("{file},{file}");
    let (ok, _, err) =
        vtools(&["eval", "--model", "guessing", "--levels", &twice, "--runs", "1", "--out", out.to_str().unwrap()]);
    assert!(!ok && err.contains("given twice") && err.contains("MyBasic"), "{err}");
    // A missing file is an error naming it.
    let (ok, _, err) = vtools(&["grid", "/nonexistent/level.json"]);
    assert!(!ok && err.contains("/nonexistent/level.json"), "{err}");
}

#[test]
fn levels_checks_and_lists_files() {
    let dir = scratch("levels");
    let file = basic_copy(&dir, "MyBasic");
    let (ok, out, err) = vtools(&["levels", "--json", &file]);
    assert!(ok, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc.as_array().unwrap().len(), 1);
    assert_eq!(doc[0]["id"], "MyBasic");
    assert_eq!(doc[0]["group"], "file");
    let (_, all, _) = vtools(&["levels", "--json"]);
    let all: serde_json::Value = serde_json::from_str(&all).unwrap();
    let basic = all.as_array().unwrap().iter().find(|l| l["id"] == "Basic").unwrap();
    assert_eq!(doc[0]["tools"], basic["tools"]);
    // A broken file is refused with the parser's message naming the file.
    let bad = dir.join("Broken.json");
    std::fs::write(&bad, r#"{"world": {}}"#).unwrap();
    let (ok, _, err) = vtools(&["levels", bad.to_str().unwrap()]);
    assert!(!ok && err.contains("Broken.json"), "{err}");
}

/// Basic's known solution (obj2 at 82,416) and miss (obj1 at 85,252) as rows of `trial`.
fn basic_rows(trial: &str) -> String {
    format!(
        "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace\n\
         p,{trial},0,obj2,82,416,100,True,1,True\n\
         p,{trial},1,obj1,85,252,200,True,1,False\n"
    )
}

#[test]
fn replay_matches_rows_to_level_files_by_name() {
    let dir = scratch("replay");
    let file = basic_copy(&dir, "MyBasic");
    let csv = dir.join("placements.csv");
    // The file's rows with one on the built-in Basic, recorded as a failure although it solves.
    let text = format!("{}p,Basic,0,obj2,82,416,100,True,1,False\n", basic_rows("MyBasic"));
    std::fs::write(&csv, text).unwrap();
    let csv = csv.to_str().unwrap();
    // Without the file its rows name an unknown level, as before.
    let (ok, _, err) = vtools(&["replay", "--placements", csv]);
    assert!(!ok && err.contains("line 2") && err.contains("unknown level 'MyBasic'"), "{err}");
    let (ok, out, err) = vtools(&["replay", "--placements", csv, "--level", &file, "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!((v["total"].as_u64(), v["agree"].as_u64()), (Some(3), Some(2)), "{v}");
    let mine = &v["levels"]["MyBasic"];
    assert_eq!((mine["total"].as_u64(), mine["agree"].as_u64()), (Some(2), Some(2)), "{v}");
    assert_eq!((mine["success_rate"].as_f64(), mine["fail_rate"].as_f64()), (Some(1.0), Some(1.0)), "{v}");
    assert_eq!(v["levels"]["Basic"]["agree"], 0, "{v}");
    assert_eq!(v["skipped"], 0, "{v}");
    // The table names the file's level too.
    assert!(out.lines().any(|l| l.starts_with("MyBasic ")), "{out}");
    // Another level's rows still fail as unknown, or are skipped with --skip-bad.
    let other = dir.join("other.csv");
    std::fs::write(&other, format!("{}p,Theirs,0,obj1,1,1,100,True,1,False\n", basic_rows("MyBasic"))).unwrap();
    let other = other.to_str().unwrap();
    let (ok, _, err) = vtools(&["replay", "--placements", other, "--level", &file]);
    assert!(!ok && err.contains("line 4") && err.contains("unknown level 'Theirs'"), "{err}");
    let (ok, out, err) = vtools(&["replay", "--placements", other, "--level", &file, "--skip-bad", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!((v["total"].as_u64(), v["agree"].as_u64(), v["skipped"].as_u64()), (Some(2), Some(2), Some(1)), "{v}");
}

#[test]
fn replay_refuses_a_level_file_whose_id_is_taken() {
    let dir = scratch("replay-clash");
    let csv = dir.join("placements.csv");
    std::fs::write(&csv, basic_rows("Basic")).unwrap();
    let csv = csv.to_str().unwrap();
    // Named like a built-in level.
    let builtin = basic_copy(&dir, "Basic");
    let (ok, out, err) = vtools(&["replay", "--placements", csv, "--level", &builtin]);
    assert!(!ok && out.is_empty(), "{out}");
    assert!(err.contains(&builtin) && err.contains("'Basic'") && err.contains("built-in"), "{err}");
    // Two files of the same name, in different directories.
    let mine = basic_copy(&dir, "MyBasic");
    let sub = dir.join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let again = basic_copy(&sub, "MyBasic");
    let (ok, _, err) = vtools(&["replay", "--placements", csv, "--level", &mine, "--level", &again]);
    assert!(!ok && err.contains(&again) && err.contains("'MyBasic'") && err.contains("given twice"), "{err}");
    // A level id is not a file.
    let (ok, _, err) = vtools(&["replay", "--placements", csv, "--level", "Gap"]);
    assert!(!ok && err.contains("--level Gap") && err.contains(".json"), "{err}");
}
