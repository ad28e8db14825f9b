//! `vtools::compare` and the `vtools compare` CLI: hand-computed statistics on tiny files, the
//! published data against the paper's numbers, and the CLI's output contract.

use std::path::{Path, PathBuf};
use std::process::Command;
use vtools::compare::{self, BadTotalAttempts, CompareError, Options};

const HUMAN_HEADER: &str = "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace\n";
const MODEL_HEADER: &str = "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n";

/// Human rows as (ID, Trial, AttemptNum, Time ms, SuccessPlace).
fn humans(rows: &[(&str, &str, i64, u64, bool)]) -> String {
    let mut s = HUMAN_HEADER.to_string();
    for (id, trial, n, t, ok) in rows {
        let ok = if *ok { "True" } else { "False" };
        s.push_str(&format!("{id},{trial},{n},obj1,100.0,200.0,{t},{ok},1,{ok}\n"));
    }
    s
}

/// Model runs as (Trial, Idx, TotalAttempts); each run gets min(TotalAttempts, 11) rows.
fn model(runs: &[(&str, i64, i64)]) -> String {
    let mut s = MODEL_HEADER.to_string();
    for (trial, idx, total) in runs {
        for a in 0..(*total).min(11) {
            s.push_str(&format!("{trial},{idx},{a},{total},obj2,300.5,400.25\n"));
        }
    }
    s
}

/// Three levels whose statistics are worked out by hand in the comments below.
fn tiny() -> (String, String) {
    let h = humans(&[
        // A: P1 solves at placement 2; P2's success at 119999 ms is inside the window; P3's at
        // exactly 120000 ms is not (1 placement counted, unsolved); P4 only placed after 120 s.
        // accuracy 2/4 = 0.5, attempts (2 + 2 + 1 + 0) / 4 = 1.25.
        ("P1", "A", 0, 1000, false),
        ("P1", "A", 1, 2000, true),
        ("P2", "A", 0, 5000, false),
        ("P2", "A", 1, 119_999, true),
        ("P3", "A", 0, 10_000, false),
        ("P3", "A", 1, 120_000, true),
        ("P4", "A", 0, 130_000, true),
        // B: P1 solves at 1; P2 at 3 (rows out of order on purpose). accuracy 1, attempts 2.
        ("P1", "B", 0, 500, true),
        ("P2", "B", 2, 9000, true),
        ("P2", "B", 0, 3000, false),
        ("P2", "B", 1, 6000, false),
        // C: P1 fails 4 times, P2 solves at 1. accuracy 0.5, attempts 2.5.
        ("P1", "C", 0, 1000, false),
        ("P1", "C", 1, 2000, false),
        ("P1", "C", 2, 3000, false),
        ("P1", "C", 3, 4000, false),
        ("P2", "C", 0, 1000, true),
        // Practice level: not in the model file, so left out.
        ("P1", "FridgeMagnet", 0, 1000, true),
    ]);
    let m = model(&[
        // A: TotalAttempts 1, 11 (unsolved, counts 10), 3, 10 (solved at the 10th).
        // accuracy 3/4 = 0.75, attempts (1 + 10 + 3 + 10) / 4 = 6.
        ("A", 0, 1),
        ("A", 1, 11),
        ("A", 2, 3),
        ("A", 3, 10),
        // B: accuracy 1, attempts 2.
        ("B", 0, 2),
        ("B", 1, 2),
        // C: accuracy 0.5, attempts (10 + 4) / 2 = 7.
        ("C", 0, 11),
        ("C", 1, 4),
        // Not in the human file: left out.
        ("D", 0, 1),
    ]);
    (h, m)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn opts(bootstrap: usize, seed: u64) -> Options {
    Options { bootstrap, seed, ..Options::default() }
}

#[test]
fn hand_computed_levels() {
    let (h, m) = tiny();
    let (c, skipped) = compare::compare_csv("h.csv", &h, "m.csv", &m, &opts(0, 0)).unwrap();
    assert!(skipped.is_empty());
    assert_eq!(c.levels.keys().collect::<Vec<_>>(), ["A", "B", "C"]);
    assert_eq!(c.human_only, ["FridgeMagnet"]);
    assert_eq!(c.model_only, ["D"]);
    let a = &c.levels["A"];
    assert_eq!((a.participants, a.runs), (4, 4));
    assert_eq!((a.human_accuracy, a.human_attempts), (0.5, 1.25));
    assert_eq!((a.model_accuracy, a.model_attempts), (0.75, 6.0));
    let b = &c.levels["B"];
    assert_eq!((b.human_accuracy, b.human_attempts, b.model_accuracy, b.model_attempts), (1.0, 2.0, 1.0, 2.0));
    let cc = &c.levels["C"];
    assert_eq!((cc.human_accuracy, cc.human_attempts, cc.model_accuracy, cc.model_attempts), (0.5, 2.5, 0.5, 7.0));
}

#[test]
fn window_boundary_is_exclusive() {
    // The same participant with the success at 119999 ms solves; at 120000 ms does not.
    let m = model(&[("A", 0, 1)]);
    let inside = humans(&[("P", "A", 0, 1000, false), ("P", "A", 1, 119_999, true)]);
    let at = humans(&[("P", "A", 0, 1000, false), ("P", "A", 1, 120_000, true)]);
    let (ci, _) = compare::compare_csv("h", &inside, "m", &m, &opts(0, 0)).unwrap();
    let (ca, _) = compare::compare_csv("h", &at, "m", &m, &opts(0, 0)).unwrap();
    assert_eq!((ci.levels["A"].human_accuracy, ci.levels["A"].human_attempts), (1.0, 2.0));
    assert_eq!((ca.levels["A"].human_accuracy, ca.levels["A"].human_attempts), (0.0, 1.0));
    assert_eq!(compare::WINDOW_MS, 120_000.0);
}

#[test]
fn cumulative_curves() {
    let (h, m) = tiny();
    let (c, _) = compare::compare_csv("h", &h, "m", &m, &opts(0, 0)).unwrap();
    let a = &c.levels["A"];
    // Humans solved at placements 2, 2 (P3 and P4 unsolved within the window).
    assert_eq!(a.human_curve, [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]);
    // Runs solved at 1, 3 and 10; the TotalAttempts 11 run never.
    assert_eq!(a.model_curve, [0.25, 0.25, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.75]);
    // B: P2's rows are out of order in the file; sorted by AttemptNum the success is 3rd.
    assert_eq!(c.levels["B"].human_curve[..3], [0.5, 0.5, 1.0]);
    assert_eq!(c.levels["C"].model_curve[..4], [0.0, 0.0, 0.0, 0.5]);
}

#[test]
fn hand_computed_fit() {
    let (h, m) = tiny();
    let (c, _) = compare::compare_csv("h", &h, "m", &m, &opts(0, 0)).unwrap();
    // Accuracy: human (0.5, 1, 0.5), model (0.75, 1, 0.5). Deviations (-1/6, 1/3, -1/6) and
    // (0, 1/4, -1/4): sxy = 1/8, sxx = 1/6, syy = 1/8, r = (1/8) / sqrt(1/48) = sqrt(3)/2.
    // RMSE = sqrt(0.25^2 / 3).
    assert!(close(c.accuracy.r.unwrap(), 3f64.sqrt() / 2.0, 1e-12), "{:?}", c.accuracy);
    assert!(close(c.accuracy.rmse, 0.25 / 3f64.sqrt(), 1e-12));
    assert!(close(c.accuracy.human_mean, 2.0 / 3.0, 1e-12) && close(c.accuracy.model_mean, 0.75, 1e-12));
    // Attempts: human (1.25, 2, 2.5), model (6, 2, 7). Deviations (-8, 1, 7)/12 and (1, -3, 2):
    // sxy = 3/12, sxx = 114/144, syy = 14, r = 3 / sqrt(1596). RMSE = sqrt((4.75^2 + 4.5^2) / 3).
    assert!(close(c.attempts.r.unwrap(), 3.0 / 1596f64.sqrt(), 1e-12), "{:?}", c.attempts);
    assert!(close(c.attempts.rmse, ((4.75f64.powi(2) + 4.5f64.powi(2)) / 3.0).sqrt(), 1e-12));
    assert!(close(c.mean_attempts.human, 5.75 / 3.0, 1e-12));
    assert!(close(c.mean_attempts.model, 5.0, 1e-12));
    // No resamples, no intervals.
    assert!(c.accuracy.r_ci.is_none() && c.mean_attempts.human_ci.is_none());
}

#[test]
fn pearson_and_rmse_helpers() {
    assert!(close(compare::pearson(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap(), 1.0, 1e-12));
    assert!(close(compare::pearson(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap(), -1.0, 1e-12));
    assert_eq!(compare::pearson(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]), None);
    assert_eq!(compare::pearson(&[1.0], &[1.0]), None);
    assert!(close(compare::rmse(&[0.0, 0.0], &[3.0, 4.0]), 12.5f64.sqrt(), 1e-12));
}

#[test]
fn bootstrap_is_seeded_and_brackets_plausible_values() {
    let (h, m) = tiny();
    let run = |seed| compare::compare_csv("h", &h, "m", &m, &opts(500, seed)).unwrap().0;
    let (a, b, other) = (run(7), run(7), run(8));
    assert_eq!(a, b);
    assert_ne!(a.mean_attempts.human_ci, other.mean_attempts.human_ci);
    // Resampled human attempts per level stay within each level's min..max, so the mean over
    // levels lies in [(0 + 1 + 1)/3, (2 + 3 + 4)/3].
    let [lo, hi] = a.mean_attempts.human_ci.unwrap();
    assert!(2.0 / 3.0 <= lo && lo <= a.mean_attempts.human && a.mean_attempts.human <= hi && hi <= 3.0, "{lo} {hi}");
    let [lo, hi] = a.accuracy.rmse_ci.unwrap();
    assert!(0.0 <= lo && lo <= hi);
    // Some resamples make a level constant on one side (e.g. C's humans all solved), but with
    // 3 levels most keep variance; the undefined ones are counted, not used.
    assert!(a.undefined_resamples[0] < 500);
}

#[test]
fn model_file_blemishes() {
    // Float-formatted integers load; a broken line is skipped and reported with its number.
    let m = format!("{MODEL_HEADER}A,0.0,0.0,2.0,obj1,1,2\nA,0.0,1.0,2.0,obj1,1,2\n94,489.1599\nA,1,0,1,obj1,1,2\n");
    let h = humans(&[("P", "A", 0, 1, true), ("Q", "A", 0, 1, false)]);
    let (c, skipped) = compare::compare_csv("h", &h, "m.csv", &m, &opts(0, 0)).unwrap();
    assert_eq!(skipped.len(), 1);
    assert_eq!(skipped[0].line, 4);
    assert_eq!((c.levels["A"].runs, c.levels["A"].model_attempts), (2, 1.5));
}

#[test]
fn run_with_disagreeing_rows_uses_its_first_row() {
    let m = format!("{MODEL_HEADER}A,0,0,11,obj1,1,2\nA,0,0,1,obj1,1,2\nA,1,0,1,obj1,1,2\n");
    let h = humans(&[("P", "A", 0, 1, true)]);
    let (c, _) = compare::compare_csv("h", &h, "m", &m, &opts(0, 0)).unwrap();
    assert_eq!(c.inconsistent_runs, [("A".to_string(), 0)]);
    assert_eq!((c.levels["A"].runs, c.levels["A"].model_accuracy), (2, 0.5));
}

#[test]
fn errors() {
    let h = humans(&[("P", "A", 0, 1, true)]);
    // A missing column is named.
    let no_total = "Trial,Idx,AttemptNum,Tool,PosX,PosY\nA,0,0,obj1,1,2\n";
    let e = compare::compare_csv("h", &h, "m.csv", no_total, &opts(0, 0)).unwrap_err();
    assert!(matches!(e, CompareError::Data(_)), "{e:?}");
    assert!(e.to_string().contains("TotalAttempts") && e.to_string().contains("m.csv"), "{e}");
    // TotalAttempts outside 1..=11.
    let twelve = model(&[("A", 0, 12)]);
    let e = compare::compare_csv("h", &h, "m.csv", &twelve, &opts(0, 0)).unwrap_err();
    assert!(matches!(e, CompareError::BadTotalAttempts(BadTotalAttempts { value: 12, line: 2, .. })), "{e:?}");
    // No level in common.
    let e = compare::compare_csv("h", &h, "m", &model(&[("B", 0, 1)]), &opts(0, 0)).unwrap_err();
    assert!(matches!(e, CompareError::NoCommonLevels { .. }), "{e:?}");
    // Unreadable human rows are errors (only model files get the lenient reading).
    let bad = format!("{HUMAN_HEADER}P,A,0,obj1,x,2,1,True,1,True\n");
    let e = compare::compare_csv("h.csv", &bad, "m", &model(&[("A", 0, 1)]), &opts(0, 0)).unwrap_err();
    assert!(e.to_string().contains("PosX"), "{e}");
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn published(bootstrap: usize) -> compare::Comparison {
    let read = |n| std::fs::read_to_string(data(n)).unwrap();
    let (h, m) = (read("humans_original.csv"), read("ssup_full.csv"));
    let (c, skipped) = compare::compare_csv("humans", &h, "ssup", &m, &opts(bootstrap, 1)).unwrap();
    assert!(skipped.is_empty());
    c
}

#[test]
fn reproduces_the_paper_on_published_data() {
    let c = published(300);
    assert_eq!(c.levels.len(), 20);
    assert_eq!(c.human_only, ["FridgeMagnet"]);
    let (acc_r, att_r) = (c.accuracy.r.unwrap(), c.attempts.r.unwrap());
    assert!(close(acc_r, 0.861, 0.0005), "accuracy r {acc_r}");
    assert!(close(att_r, 0.710, 0.0005), "attempts r {att_r}");
    // 4.4550 and 4.2412 (the data README quotes 4.45 and 4.24).
    assert!(close(c.mean_attempts.human, 4.455, 0.0005), "{}", c.mean_attempts.human);
    assert!(close(c.mean_attempts.model, 4.24, 0.005), "{}", c.mean_attempts.model);
    // Human solve rate over levels: 81.4%.
    assert!(close(c.accuracy.human_mean, 0.814, 0.0005));
    // The ranges the README gives: 31% to 100% solved, 1.46 to 9.40 placements.
    let hs: Vec<_> = c.levels.values().collect();
    let min = |f: fn(&&compare::LevelStats) -> f64| hs.iter().map(f).fold(f64::INFINITY, f64::min);
    let max = |f: fn(&&compare::LevelStats) -> f64| hs.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    assert!(close(min(|s| s.human_accuracy), 0.3125, 1e-9) && max(|s| s.human_accuracy) == 1.0);
    assert!(close(min(|s| s.human_attempts), 1.46, 0.005) && close(max(|s| s.human_attempts), 9.40, 0.005));
    assert_eq!(c.levels.values().map(|s| s.runs).sum::<usize>(), 5010);
    for (ci, point) in [
        (c.accuracy.r_ci, acc_r),
        (c.attempts.r_ci, att_r),
        (c.mean_attempts.human_ci, c.mean_attempts.human),
        (c.mean_attempts.model_ci, c.mean_attempts.model),
    ] {
        let [lo, hi] = ci.unwrap();
        assert!(lo < point && point < hi && hi <= lo + 1.0, "{lo} {point} {hi}");
    }
    // With only the runs resampled (the people as recorded) the interval is narrower, and a
    // file of 250 runs per level of the authors' own model lands below 0.86 as often as not:
    // its lower end is about 0.83.
    for (f, point) in [(&c.accuracy, acc_r), (&c.attempts, att_r)] {
        let ([lo, hi], [rlo, rhi]) = (f.r_ci.unwrap(), f.r_ci_runs.unwrap());
        assert!(rlo < point && point < rhi && rhi - rlo < hi - lo, "{rlo} {point} {rhi} against {lo} {hi}");
    }
    let [lo, hi] = c.accuracy.r_ci_runs.unwrap();
    assert!(0.81 < lo && lo < 0.85 && 0.87 < hi && hi < 0.9, "{lo} {hi}");
}

#[test]
fn runs_only_interval_is_the_point_when_runs_agree() {
    // Every run of a level alike: resampling runs cannot move r, whatever the people do.
    let (h, _) = tiny();
    let m = model(&[("A", 0, 1), ("A", 1, 1), ("B", 0, 4), ("B", 1, 4), ("C", 0, 11), ("C", 1, 11)]);
    let c = compare::compare_csv("h", &h, "m", &m, &opts(200, 3)).unwrap().0;
    let r = c.accuracy.r.unwrap();
    let [lo, hi] = c.accuracy.r_ci_runs.unwrap();
    assert!(close(lo, r, 1e-12) && close(hi, r, 1e-12), "{lo} {r} {hi}");
    let [lo, hi] = c.accuracy.r_ci.unwrap();
    assert!(lo < hi, "people resampled: {lo} {hi}");
    // No resamples, no intervals.
    let c = compare::compare_csv("h", &h, "m", &m, &opts(0, 3)).unwrap().0;
    assert_eq!((c.accuracy.r_ci_runs, c.attempts.r_ci_runs), (None, None));
}

#[test]
fn reach_counts_the_runs_alone_resamples_at_or_above_a_target() {
    // Every run of a level alike: each resample's r is the point r, so a target at the point
    // is always reached and one just above it never; no target, no share.
    let (h, _) = tiny();
    let m = model(&[("A", 0, 1), ("A", 1, 1), ("B", 0, 4), ("B", 1, 4), ("C", 0, 11), ("C", 1, 11)]);
    let at = |acc: f64, att: Option<f64>| {
        let o = Options { bootstrap: 50, seed: 3, reach: [Some(acc), att] };
        compare::compare_csv("h", &h, "m", &m, &o).unwrap().0
    };
    let r = compare::compare_csv("h", &h, "m", &m, &opts(0, 3)).unwrap().0.accuracy.r.unwrap();
    assert_eq!(at(r, None).accuracy.r_runs_reach, Some(1.0));
    assert_eq!(at(r + 1e-9, None).accuracy.r_runs_reach, Some(0.0));
    assert_eq!(at(r, None).attempts.r_runs_reach, None);
    let c = compare::compare_csv("h", &h, "m", &m, &opts(50, 3)).unwrap().0;
    assert_eq!((c.accuracy.r_runs_reach, c.attempts.r_runs_reach), (None, None));
    // No resamples: nothing to count, even with a target.
    let o = Options { bootstrap: 0, seed: 3, reach: [Some(0.5), Some(0.5)] };
    assert_eq!(compare::compare_csv("h", &h, "m", &m, &o).unwrap().0.accuracy.r_runs_reach, None);

    // The authors' own 250 runs per level against the people: another file of the same model
    // reaches the paper's accuracy r of 0.86 and attempts r of 0.71 only about half the time,
    // and the interval's lower end about 97.5% of the time.
    let read = |n| std::fs::read_to_string(data(n)).unwrap();
    let (hp, mp) = (read("humans_original.csv"), read("ssup_full.csv"));
    let run = |reach| compare::compare_csv("h", &hp, "m", &mp, &Options { bootstrap: 400, seed: 1, reach }).unwrap().0;
    let c = run([Some(0.86), Some(0.71)]);
    let (acc, att) = (c.accuracy.r_runs_reach.unwrap(), c.attempts.r_runs_reach.unwrap());
    assert!((0.3..0.6).contains(&acc) && (0.3..0.6).contains(&att), "{acc} {att}");
    let [lo, _] = c.accuracy.r_ci_runs.unwrap();
    let low = run([Some(lo), Some(-1.0)]);
    assert!(low.accuracy.r_runs_reach.unwrap() >= 0.97, "{:?}", low.accuracy.r_runs_reach);
    assert_eq!(low.attempts.r_runs_reach, Some(1.0));
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vtools")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn cli_json_last_line_and_plots() {
    let dir = std::env::temp_dir().join(format!("vtools-compare-{}", std::process::id()));
    let (m, h) = (data("ssup_full.csv"), data("humans_original.csv"));
    let (ok, out, err) = cli(&[
        "compare",
        "--model",
        m.to_str().unwrap(),
        "--humans",
        h.to_str().unwrap(),
        "--json",
        "--bootstrap",
        "100",
        "--seed",
        "3",
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("Table_B") && out.contains("accuracy  r 0.861"), "{out}");
    assert!(err.contains("FridgeMagnet"), "{err}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    let keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
    assert_eq!(keys.len(), 4);
    for k in ["levels", "accuracy", "attempts", "mean_attempts"] {
        assert!(keys.iter().any(|x| x == k), "{keys:?}");
    }
    assert!(close(v["accuracy"]["r"].as_f64().unwrap(), 0.861, 0.0005));
    assert!(close(v["attempts"]["r"].as_f64().unwrap(), 0.710, 0.0005));
    assert!(v["accuracy"]["rmse"].as_f64().unwrap() > 0.0 && v["attempts"]["rmse"].as_f64().unwrap() > 0.0);
    assert!(close(v["mean_attempts"]["model"].as_f64().unwrap(), 4.24, 0.005));
    assert_eq!(v["levels"].as_object().unwrap().len(), 20);
    for f in ["accuracy.svg", "attempts.svg", "curves.svg"] {
        let svg = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(svg.contains("<svg") && svg.contains("Table_B"), "{f}");
    }
    assert!(std::fs::read_to_string(dir.join("accuracy.svg")).unwrap().contains("r = 0.86"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_reports_skipped_lines_and_errors() {
    let dir = std::env::temp_dir().join(format!("vtools-compare-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (h, m) = tiny();
    let (hp, mp, bad) = (dir.join("h.csv"), dir.join("m.csv"), dir.join("bad.csv"));
    std::fs::write(&hp, h).unwrap();
    std::fs::write(&mp, format!("{m}3,,,\n")).unwrap();
    std::fs::write(&bad, "Trial,Idx,AttemptNum,Tool,PosX,PosY\nA,0,0,obj1,1,2\n").unwrap();
    let (ok, out, err) = cli(&["compare", "--model", mp.to_str().unwrap(), "--humans", hp.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(err.contains("skipped 1 unreadable line"), "{err}");
    assert!(out.contains("accuracy  r 0.866"), "{out}");
    let (ok, _, err) = cli(&["compare", "--model", bad.to_str().unwrap(), "--humans", hp.to_str().unwrap()]);
    assert!(!ok && err.contains("TotalAttempts"), "{err}");
    // A target for r: its share printed after the runs-alone interval; a target that is no
    // correlation, or one without --humans, is refused.
    let (m, h) = (mp.to_str().unwrap(), hp.to_str().unwrap());
    let (ok, out, err) = cli(&["compare", "--model", m, "--humans", h, "--reach-accuracy", "0.5"]);
    assert!(ok, "{err}");
    let acc = out.lines().find(|l| l.starts_with("accuracy")).unwrap();
    assert!(acc.contains("% of them >= 0.500"), "{acc}");
    let att = out.lines().find(|l| l.starts_with("attempts  r")).unwrap();
    assert!(!att.contains("% of them"), "{att}");
    let (ok, _, err) = cli(&["compare", "--model", m, "--humans", h, "--reach-attempts", "1.5"]);
    assert!(!ok && err.contains("--reach-attempts") && err.contains("1.5 is not a correlation"), "{err}");
    let (ok, _, err) = cli(&["compare", "--model", m, "--reference", m, "--reach-accuracy", "0.5"]);
    assert!(!ok && err.contains("need --humans"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
