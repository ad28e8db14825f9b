//! `vtools::fingerprint` and `vtools compare --reference`: hand-computed statistics on tiny
//! files, and the authors' own run files against the numbers measured from them (the SSUP v2
//! issue's oracle, cross-checked with `shared/tools/fingerprint.py`).

use std::path::{Path, PathBuf};
use std::process::Command;
use vtools::data::read_model_rows;
use vtools::fingerprint::{bootstrap, compare_models, fingerprint, is_f32_text, LevelPrint};

const HEADER: &str = "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n";

fn rows(text: &str) -> Vec<vtools::data::ModelRow> {
    read_model_rows("t.csv", text, false).unwrap().0
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn hand_computed_fingerprint() {
    // Run 0: solved at 3; its 3rd placement repeats the 1st exactly; the 2nd takes the 1st's
    // spot with another tool. Run 1: unsolved (11 placements), all at whole-number y, no
    // repeats (each placement differs in x). Run 2: solved at once.
    let mut t = String::from(HEADER);
    t += "A,0,0,3,obj1,10.5,20.0\nA,0,1,3,obj2,10.5,20.0\nA,0,2,3,obj1,10.5,20.0\n";
    for k in 0..11 {
        t += &format!("A,1,{k},11,obj3,{},48.0\n", 100 + k);
    }
    t += "A,2,0,1,obj2,300.25,400.5\n";
    let fp = fingerprint(&rows(&t));
    let a: &LevelPrint = &fp["A"];
    assert_eq!((a.runs, a.placements), (3, 15));
    assert!(close(a.solve, 2.0 / 3.0, 1e-12) && close(a.first, 1.0 / 3.0, 1e-12));
    // min(3, 10), min(11, 10), 1.
    assert!(close(a.attempts, 14.0 / 3.0, 1e-12));
    assert_eq!(a.curve[..4], [1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0]);
    assert!(close(a.repeat, 1.0 / 15.0, 1e-12) && close(a.repeat_runs, 1.0 / 3.0, 1e-12));
    // Whole-number y: 3 + 11 of 15 placements; first placements: runs 0 and 1.
    assert!(close(a.whole_y, 14.0 / 15.0, 1e-12) && close(a.whole_y_first, 2.0 / 3.0, 1e-12));
    // Runs with a second placement: 0 and 1; only run 0 stays on the spot with another tool.
    assert!(close(a.same_spot_second, 0.5, 1e-12));
    // The one repeat comes right after obj2 at its spot.
    assert!(close(a.repeat_after_spot, 1.0, 1e-12));
    let tools: Vec<(&str, f64)> = a.first_tools.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    assert_eq!(tools.len(), 3);
    assert!(tools.iter().all(|(_, v)| close(*v, 1.0 / 3.0, 1e-12)), "{tools:?}");
}

#[test]
fn repeats_are_told_apart_by_what_comes_just_before_them() {
    // Rows out of order within the run. By AttemptNum: obj1@(1,1), obj1@(2,2), obj1@(1,1)
    // (a repeat after another spot), obj2@(1,1), obj1@(1,1) (a repeat after another tool at
    // its spot), obj2@(1,1) (a repeat after another tool at its spot).
    let mut t = String::from(HEADER);
    t += "B,0,3,11,obj2,1.0,1.0\nB,0,0,11,obj1,1.0,1.0\nB,0,2,11,obj1,1.0,1.0\nB,0,1,11,obj1,2.0,2.0\n";
    t += "B,0,4,11,obj1,1.0,1.0\nB,0,5,11,obj2,1.0,1.0\n";
    let b = &fingerprint(&rows(&t))["B"];
    assert!(close(b.repeat, 3.0 / 6.0, 1e-12), "{}", b.repeat);
    assert!(close(b.repeat_after_spot, 2.0 / 3.0, 1e-12), "{}", b.repeat_after_spot);
    let c = compare_models(&rows(&t), &rows(&t));
    assert!(close(c.repeat_after_spot_pooled[0], 2.0 / 3.0, 1e-12));
}

#[test]
fn comparison_of_a_file_with_itself_is_perfect_and_levels_must_match() {
    let mut t = String::from(HEADER);
    for (lv, total) in [("A", 1), ("A", 4), ("B", 11), ("B", 2), ("C", 3)] {
        let idx = t.lines().filter(|l| l.starts_with(lv)).count();
        for k in 0..total.min(11) {
            t += &format!("{lv},{idx},{k},{total},obj1,{}.5,{}.25\n", k * 7 + idx, k * 3 + 1);
        }
    }
    let r = rows(&t);
    let c = compare_models(&r, &r);
    assert_eq!(c.levels.len(), 3);
    for (name, f) in &c.fits {
        assert_eq!(f.mad, 0.0, "{name}");
        assert_eq!(f.rmse, 0.0, "{name}");
    }
    assert!(close(c.fits["solve"].r.unwrap(), 1.0, 1e-12));
    let only_a: Vec<_> = r.iter().filter(|x| x.trial == "A").cloned().collect();
    let c = compare_models(&only_a, &r);
    assert_eq!(c.levels.keys().collect::<Vec<_>>(), ["A"]);
    assert_eq!(c.reference_only, ["B", "C"]);
    // One level: no correlation.
    assert_eq!(c.fits["solve"].r, None);
}

#[test]
fn bootstrap_intervals_measure_run_noise() {
    // Every run of a level alike: resampling changes nothing, so a file against itself has
    // intervals of exactly 0 difference and r 1.
    let mut t = String::from(HEADER);
    for (lv, total, runs) in [("A", 1, 4), ("B", 3, 3), ("C", 11, 5)] {
        for idx in 0..runs {
            for k in 0..total.min(11) {
                t += &format!("{lv},{idx},{k},{total},obj1,1.5,2.5\n");
            }
        }
    }
    let r = rows(&t);
    let mut c = compare_models(&r, &r);
    assert!(c.intervals.is_empty());
    bootstrap(&mut c, 0, 1);
    assert!(c.intervals.is_empty());
    bootstrap(&mut c, 200, 1);
    assert_eq!(c.intervals.keys().collect::<Vec<_>>(), ["attempts", "first", "solve"]);
    for (name, iv) in &c.intervals {
        assert_eq!(iv.mad, Some([0.0, 0.0]), "{name}");
        let [lo, hi] = iv.r.unwrap();
        assert!(close(lo, 1.0, 1e-12) && close(hi, 1.0, 1e-12), "{name} {lo} {hi}");
    }

    // The authors' full model against itself: the point difference is 0, but two files of
    // 250 runs per level of one model differ in first placements by 0.019-0.038 (two
    // binomial shares of 250: about 0.028 on average), which a target of 0.05 leaves room for.
    let a = authors("ssup_full.csv");
    let mut c = compare_models(&a, &a);
    bootstrap(&mut c, 300, 7);
    assert_eq!(c.fits["first"].mad, 0.0);
    let [lo, hi] = c.intervals["first"].mad.unwrap();
    assert!(0.012 < lo && lo < 0.025 && 0.03 < hi && hi < 0.045, "{lo} {hi}");
    let [lo, hi] = c.intervals["solve"].r.unwrap();
    assert!(0.97 < lo && hi < 1.0, "{lo} {hi}");
    // Seeded: the same seed gives the same intervals, another seed others.
    let mut again = compare_models(&a, &a);
    bootstrap(&mut again, 300, 7);
    assert_eq!(again.intervals, c.intervals);
    bootstrap(&mut again, 300, 8);
    assert_ne!(again.intervals, c.intervals);

    // The no-update ablation against the full model: far apart beyond the noise.
    let mut c = compare_models(&authors("ablations_pri_phys.csv"), &a);
    bootstrap(&mut c, 200, 7);
    let [lo, hi] = c.intervals["first"].mad.unwrap();
    assert!(lo < c.fits["first"].mad && c.fits["first"].mad < hi && lo > 0.15, "{lo} {hi}");
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn authors(name: &str) -> Vec<vtools::data::ModelRow> {
    let text = std::fs::read_to_string(data(name)).unwrap();
    read_model_rows(name, &text, false).unwrap().0
}

#[test]
fn the_authors_runs_as_the_issue_measured_them() {
    let (full, nosim, noupd, noprior) = (
        fingerprint(&authors("ssup_full.csv")),
        fingerprint(&authors("ablations_pri_mem.csv")),
        fingerprint(&authors("ablations_pri_phys.csv")),
        fingerprint(&authors("ablations_phys_mem.csv")),
    );
    for f in [&full, &nosim, &noupd, &noprior] {
        assert_eq!(f.len(), 20);
        // 250 runs per level; Bridge has 260 in every published file.
        assert!(f.iter().all(|(k, l)| l.runs == if k == "Bridge" { 260 } else { 250 }));
    }
    // First-placement solve rates, full / no-sim / no-update (two decimals, as the issue).
    let firsts = [
        ("Basic", 0.55, 0.64, 0.55),
        ("Bridge", 0.42, 0.41, 0.21),
        ("Catapult", 0.18, 0.11, 0.04),
        ("Chaining", 0.18, 0.14, 0.06),
        ("Falling_A", 0.98, 0.97, 0.29),
        ("Falling_B", 0.25, 0.21, 0.02),
        ("Gap", 0.74, 0.69, 0.39),
        ("Prevention_A", 0.24, 0.21, 0.06),
        ("Prevention_B", 0.29, 0.26, 0.06),
        ("SeeSaw", 0.17, 0.11, 0.07),
        ("Table_A", 0.42, 0.40, 0.25),
        ("Towers_A", 0.97, 0.96, 0.84),
        ("Unbox", 0.78, 0.65, 0.39),
        ("Unsupport", 0.40, 0.32, 0.12),
    ];
    for (lv, a, b, c) in firsts {
        for (f, want) in [(&full, a), (&nosim, b), (&noupd, c)] {
            assert!(close(f[lv].first, want, 0.005), "{lv}: {} vs {want}", f[lv].first);
        }
    }
    let mean = |f: &std::collections::BTreeMap<String, LevelPrint>, g: fn(&LevelPrint) -> f64| {
        f.values().map(g).sum::<f64>() / f.len() as f64
    };
    assert!(close(mean(&full, |l| l.first), 0.422, 0.0005));
    assert!(close(mean(&nosim, |l| l.first), 0.393, 0.0005));
    assert!(close(mean(&noupd, |l| l.first), 0.232, 0.0005));
    assert!(close(mean(&noprior, |l| l.first), 0.295, 0.0005));
    assert!(close(mean(&full, |l| l.attempts), 4.241, 0.0005));
    // Exact repeats: 16.2% of the full model's placements, 24.7% of its runs (mean over levels
    // 0.246); runs with one: Chaining 66%, Table_B 74%, Towers_B 59%, Bridge 37%.
    let c = compare_models(&authors("ssup_full.csv"), &authors("ablations_pri_phys.csv"));
    assert!(close(c.repeat_pooled[0], 0.162, 0.0005), "{:?}", c.repeat_pooled);
    assert_eq!(c.repeat_pooled[1], 0.0, "the no-update model never repeats");
    assert!(close(mean(&full, |l| l.repeat_runs), 0.246, 0.001));
    for (lv, want) in [("Chaining", 0.66), ("Table_B", 0.74), ("Towers_B", 0.59), ("Bridge", 0.37)] {
        assert!(close(full[lv].repeat_runs, want, 0.005), "{lv} {}", full[lv].repeat_runs);
    }
    let pooled = |n: &str| {
        let c = compare_models(&authors(n), &authors(n));
        c.repeat_pooled[0]
    };
    assert!(close(pooled("ablations_pri_mem.csv"), 0.360, 0.0005));
    assert!(close(pooled("ablations_phys_mem.csv"), 0.198, 0.0005));
    // Their repeats nearly always come right after another tool at their spot (full model
    // 3,084 of 3,619): a tried tool comes back once another tool has failed where it was.
    assert!(close(c.repeat_after_spot_pooled[0], 3084.0 / 3619.0, 1e-12), "{:?}", c.repeat_after_spot_pooled);
    let after = |n: &str| compare_models(&authors(n), &authors(n)).repeat_after_spot_pooled[0];
    assert!(close(after("ablations_pri_mem.csv"), 0.923, 0.0005));
    assert!(close(after("ablations_phys_mem.csv"), 0.866, 0.0005));
    // Whole-number y of first placements: Bridge, SeeSaw, Table_A.
    for (f, want) in [(&full, [0.82, 0.74, 0.60]), (&nosim, [0.77, 0.73, 0.56]), (&noupd, [0.46, 0.40, 0.33])] {
        for (lv, w) in ["Bridge", "SeeSaw", "Table_A"].iter().zip(want) {
            assert!(close(f[*lv].whole_y_first, w, 0.005), "{lv} {} vs {w}", f[*lv].whole_y_first);
        }
    }
    assert!(noprior.values().all(|l| l.whole_y_first == 0.0), "uniform proposals never land on whole numbers");
    // The second placement takes the first one's spot with another tool: Bridge, Chaining 46%.
    for lv in ["Bridge", "Chaining"] {
        assert!(close(full[lv].same_spot_second, 0.46, 0.01), "{lv} {}", full[lv].same_spot_second);
    }
}

#[test]
fn no_sim_against_full_agrees_with_the_independent_script() {
    // shared/tools/fingerprint.py ablations_pri_mem.csv ssup_full.csv: solve_r 0.90518,
    // first_r 0.98881, first_mad 0.041577, solve means 0.5873 / 0.77366.
    let c = compare_models(&authors("ablations_pri_mem.csv"), &authors("ssup_full.csv"));
    assert_eq!(c.levels.len(), 20);
    assert!(close(c.fits["solve"].r.unwrap(), 0.90518, 1e-5));
    assert!(close(c.fits["first"].r.unwrap(), 0.98881, 1e-5));
    assert!(close(c.fits["first"].mad, 0.041577, 1e-6));
    assert!(close(c.fits["solve"].model_mean, 0.5873, 1e-4) && close(c.fits["solve"].reference_mean, 0.77366, 1e-5));
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vtools")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn cli_reference_table_json_and_plot() {
    let dir = std::env::temp_dir().join(format!("vtools-fingerprint-{}", std::process::id()));
    let (m, r) = (data("ablations_pri_phys.csv"), data("ssup_full.csv"));
    let args = ["compare", "--model", m.to_str().unwrap(), "--reference", r.to_str().unwrap()];
    let (ok, out, err) = cli(&[&args[..], &["--json", "--plot", dir.to_str().unwrap()]].concat());
    assert!(ok, "{err}");
    // The table's Falling_A row: first placements 0.29 / 0.98.
    let row = out.lines().find(|l| l.starts_with("Falling_A")).unwrap();
    assert!(row.contains("0.29/0.98"), "{row}");
    assert!(out.contains("repeats among all placements: 0.000 / 0.162"), "{out}");
    assert!(out.contains("repeats right after another tool at their spot: 0.000 / 0.852"), "{out}");
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(v["levels"].as_object().unwrap().len(), 20);
    for k in [
        "solve",
        "first",
        "attempts",
        "curve",
        "repeat",
        "repeat_after_spot",
        "whole_y_first",
        "first_tools",
        "same_spot_second",
    ] {
        assert!(v["fits"][k]["rmse"].is_number(), "{k}");
    }
    assert!(close(v["fits"]["first"]["reference_mean"].as_f64().unwrap(), 0.422, 0.0005));
    // The default 1000 resamples: intervals in the table and the JSON; none with 0.
    assert!(out.contains("1000 bootstrap resamples of each file's runs (seed 0), 95% intervals:"), "{out}");
    let line = out.lines().find(|l| l.starts_with("first ") && l.contains("mean|d| [")).unwrap();
    assert!(line.contains(" r ["), "{line}");
    assert_eq!(v["intervals"]["first"]["mad"].as_array().unwrap().len(), 2);
    let (ok, out0, err) = cli(&[&args[..], &["--bootstrap", "0"]].concat());
    assert!(ok && !out0.contains("bootstrap resamples of each file"), "{err}");
    let svg = std::fs::read_to_string(dir.join("fingerprint.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("Falling_A") && svg.contains("first: r ="));
    std::fs::remove_dir_all(&dir).unwrap();
    // Neither --humans nor --reference: a usage error naming them.
    let (ok, _, err) = cli(&["compare", "--model", m.to_str().unwrap()]);
    assert!(!ok && err.contains("--humans") && err.contains("--reference"), "{err}");
}

#[test]
fn policy_spots_are_told_by_their_origin_or_by_float32_text() {
    // Without an Origin column: run 0 places a float32 spot (304.87534 is a float32's shortest
    // text), then another tool there, then a float64 spot; run 1 starts on a float64 spot with
    // whole-number y (a prior draw flush on a floor), then a whole-number spot (float32 too).
    let mut t = String::from(HEADER);
    t += "A,0,0,11,obj1,304.87534,396.44412\nA,0,1,11,obj2,304.87534,396.44412\n";
    t += "A,0,2,11,obj1,251.59011400529215,237.11958352830501\n";
    t += "A,1,0,2,obj3,498.41712345678912,567.0\nA,1,1,2,obj1,120.0,43.0\n";
    let a = &fingerprint(&rows(&t))["A"];
    assert!(close(a.policy, 3.0 / 5.0, 1e-12), "{}", a.policy);
    assert!(close(a.policy_first, 0.5, 1e-12), "{}", a.policy_first);
    // With an Origin column the column decides, and a spot keeps the source of its first use:
    // the counterfactual at the policy's spot counts, the float32-looking prior draw does not.
    let t = "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY,Origin\n\
             B,0,0,3,obj1,10.5,20.0,prior\nB,0,1,3,obj2,251.59011400529215,237.11958352830501,policy\n\
             B,0,2,3,obj3,251.59011400529215,237.11958352830501,counterfactual\n";
    let b = &fingerprint(&rows(t))["B"];
    assert!(close(b.policy, 2.0 / 3.0, 1e-12) && b.policy_first == 0.0, "{} {}", b.policy, b.policy_first);
}

#[test]
fn the_authors_policy_samples_are_their_float32_placements() {
    let mean = |f: &std::collections::BTreeMap<String, LevelPrint>, s: fn(&LevelPrint) -> f64| {
        f.values().map(s).sum::<f64>() / f.len() as f64
    };
    let full = fingerprint(&authors("ssup_full.csv"));
    // Means over the 20 levels: 0.129 of all placements, 0.047 of first placements.
    assert!(close(mean(&full, |p| p.policy), 0.129, 0.0005), "{}", mean(&full, |p| p.policy));
    assert!(close(mean(&full, |p| p.policy_first), 0.047, 0.0005), "{}", mean(&full, |p| p.policy_first));
    assert!(close(full["Catapult"].policy, 0.42, 0.005) && close(full["Table_B"].policy, 0.37, 0.005));
    assert!(close(full["Unbox"].policy_first, 0.35, 0.005) && full["Basic"].policy_first == 0.0);
    // Prior and physics without an update has no policy; with no prior, more of it.
    let no_update = fingerprint(&authors("ablations_pri_phys.csv"));
    assert!(no_update.values().all(|p| p.policy == 0.0), "no-update placements are all float64");
    let no_prior = fingerprint(&authors("ablations_phys_mem.csv"));
    assert!(mean(&no_prior, |p| p.policy) > mean(&full, |p| p.policy));
    // Without simulation nothing is scored, and the first placement is never the policy's.
    assert!(fingerprint(&authors("ablations_pri_mem.csv")).values().all(|p| p.policy_first == 0.0));
}

/// Every pair of the runs in `ids`.
fn pairs_of(ids: &std::collections::BTreeSet<i64>) -> Vec<(i64, i64)> {
    let ids: Vec<i64> = ids.iter().copied().collect();
    let mut pairs = Vec::new();
    for (k, a) in ids.iter().enumerate() {
        pairs.extend(ids[k + 1..].iter().map(|b| (*a, *b)));
    }
    pairs
}

/// Runs of one level that place a tool at the same float32 point (to 0.1 px), and among them
/// those that place at the bit-identical point, in the first / a later placement of both.
fn shared_policy_points(rows: &[vtools::data::ModelRow]) -> (Vec<(i64, i64)>, usize, usize) {
    use std::collections::{BTreeMap, BTreeSet};
    let mut near: BTreeMap<(&str, i64, i64), BTreeSet<i64>> = BTreeMap::new();
    // Per level and exact point: each run's first placement there.
    let mut exact: BTreeMap<(&str, u64, u64), BTreeMap<i64, i64>> = BTreeMap::new();
    for r in rows.iter().filter(|r| is_f32_text(r.x) && is_f32_text(r.y)) {
        let cell = ((r.x * 10.0).round() as i64, (r.y * 10.0).round() as i64);
        near.entry((&r.trial, cell.0, cell.1)).or_default().insert(r.idx);
        let first = exact.entry((&r.trial, r.x.to_bits(), r.y.to_bits())).or_default();
        first.entry(r.idx).or_insert(r.attempt);
    }
    let pairs = near.values().flat_map(pairs_of).collect();
    let (mut identical, mut later) = (0, 0);
    for firsts in exact.into_values() {
        let at: Vec<i64> = firsts.values().copied().collect();
        for (i, a) in at.iter().enumerate() {
            for b in &at[i + 1..] {
                identical += 1;
                later += usize::from(*a > 0 && *b > 0);
            }
        }
    }
    (pairs, identical, later)
}

#[test]
fn the_authors_runs_share_random_draws_within_blocks_of_ten() {
    // Runs of one level place at the same float32 (policy) point only within one block of ten
    // consecutive Idx (0-9, 10-19, ...): the runs of a block share random draws. A bit-identical
    // policy draw at a later placement of both runs means both policies were still the same
    // after their failures.
    for (name, want) in [
        ("ssup_full.csv", (138, 105, 63)),
        ("ablations_pri_mem.csv", (61, 60, 60)),
        ("ablations_phys_mem.csv", (352, 329, 207)),
    ] {
        let (pairs, identical, later) = shared_policy_points(&authors(name));
        assert_eq!((pairs.len(), identical, later), want, "{name}");
        assert!(pairs.iter().all(|(a, b)| a / 10 == b / 10), "{name}: a pair across blocks");
        assert!(pairs.iter().any(|(a, b)| a / 5 != b / 5), "{name}: the blocks are not of five");
    }
    // No policy, nothing shared.
    assert_eq!(shared_policy_points(&authors("ablations_pri_phys.csv")).0.len(), 0);
    // Their float64 (prior) placements coincide exactly, and again only within blocks.
    for (name, want) in [
        ("ssup_full.csv", 97),
        ("ablations_pri_mem.csv", 61),
        ("ablations_phys_mem.csv", 108),
        ("ablations_pri_phys.csv", 11),
    ] {
        let rows = authors(name);
        let mut at: std::collections::BTreeMap<(&str, u64, u64), std::collections::BTreeSet<i64>> = Default::default();
        for r in rows.iter().filter(|r| !(is_f32_text(r.x) && is_f32_text(r.y))) {
            at.entry((&r.trial, r.x.to_bits(), r.y.to_bits())).or_default().insert(r.idx);
        }
        let pairs: Vec<(i64, i64)> = at.values().flat_map(pairs_of).collect();
        assert_eq!(pairs.len(), want, "{name}");
        assert!(pairs.iter().all(|(a, b)| a / 10 == b / 10), "{name}: a float64 pair across blocks");
    }
}
