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
