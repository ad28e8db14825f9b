//! The data files as people and tools really write them: a UTF-8 BOM, CRLF, quoted fields
//! (quoted commas), columns in another order or added, and the broken ones: a missing column, a
//! bad number, a truncated last line, a garbage line, non-UTF-8 bytes. Each good variant reads
//! as the plain file does (rows, comparisons, fingerprints, `replay` and `merge` output); each
//! broken one gives an error with the file, the exact line and the field, or with `--skip-bad`
//! is left out and counted. Generated mutations of the published files and generated lines
//! never panic and give rows or an error naming a line at or after the mutation. Large files
//! stream: `replay`, `compare` and `merge` of a file many times the size of the published ones
//! use about the memory they use on those (peak RSS: the child's `VmHWM` in `/proc`).
//!
//! `VTOOLS_FUZZ_CASES` sets the number of generated cases per property (default 200 and 300);
//! `VTOOLS_BIG_CSV_MB` the size of each large input (default 32; e.g. 1024 for the 1 GB run).
#![cfg(not(target_arch = "wasm32"))]

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use vtools::compare::{self, HumanUnits, ModelUnitsBuilder, Options};
use vtools::data::{self, read_model_rows, read_placements, DataError, ModelRow, PlacementRow};
use vtools::fingerprint::{fingerprint, FingerprintError, Fingerprinter};

fn runner(default_cases: u32) -> TestRunner {
    let cases = std::env::var("VTOOLS_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default_cases);
    TestRunner::new(Config { cases, failure_persistence: None, ..Config::default() })
}

fn data_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn published(name: &str) -> String {
    std::fs::read_to_string(data_path(name)).unwrap()
}

fn humans() -> String {
    published("humans_original.csv")
}

fn ssup() -> String {
    published("ssup_full.csv")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vtools-data-files-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vtools")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn humans_rows(file: &str, bytes: &[u8]) -> Result<Vec<PlacementRow>, DataError> {
    data::placements(file, bytes)?.collect()
}

fn model_rows(file: &str, bytes: &[u8]) -> Result<Vec<ModelRow>, DataError> {
    data::model_rows(file, bytes)?.collect()
}

/// Each line's fields (the published files have no quotes), rebuilt by `f`.
fn map_fields(text: &str, f: impl Fn(usize, Vec<String>) -> Vec<String>) -> String {
    let mut s = String::new();
    for (i, line) in text.lines().enumerate() {
        let fields = line.split(',').map(str::to_string).collect();
        s.push_str(&f(i + 1, fields).join(","));
        s.push('\n');
    }
    s
}

/// Replaces line `n` (1 = header).
fn with_line(text: &str, n: usize, new: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[n - 1] = new;
    lines.join("\n") + "\n"
}

fn bom(text: &str) -> String {
    format!("\u{feff}{text}")
}

fn crlf(text: &str) -> String {
    text.replace('\n', "\r\n")
}

fn quoted(text: &str) -> String {
    map_fields(text, |_, f| f.into_iter().map(|x| format!("\"{x}\"")).collect())
}

fn reversed(text: &str) -> String {
    map_fields(text, |_, mut f| {
        f.reverse();
        f
    })
}

/// A `Notes` column third from the left whose values hold commas, quotes and (line 10) nothing.
fn extra_column(text: &str) -> String {
    map_fields(text, |i, mut f| {
        let v = match i {
            1 => "Notes".to_string(),
            10 => String::new(),
            _ => format!("\"note {i}, with a comma and \"\"quotes\"\"\""),
        };
        f.insert(2, v);
        f
    })
}

/// Every good variant of a file, by name.
fn variants(text: &str) -> Vec<(&'static str, String)> {
    vec![
        ("bom", bom(text)),
        ("crlf", crlf(text)),
        ("bom+crlf", bom(&crlf(text))),
        ("quoted", quoted(text)),
        ("reversed columns", reversed(text)),
        ("extra column", extra_column(text)),
        ("all", bom(&crlf(&extra_column(&quoted(&reversed(text)))))),
    ]
}

#[test]
fn every_good_variant_reads_as_the_plain_file() {
    let (h, m) = (humans(), ssup());
    let plain_h = read_placements("humans.csv", &h).unwrap();
    let plain_m = read_model_rows("ssup.csv", &m, false).unwrap().0;
    assert_eq!((plain_h.len(), plain_m.len()), (6547, 22386));
    for (name, v) in variants(&h) {
        assert_eq!(read_placements("humans.csv", &v).unwrap(), plain_h, "humans, {name}");
    }
    for (name, v) in variants(&m) {
        let (rows, broken) = read_model_rows("ssup.csv", &v, false).unwrap();
        assert!(broken.is_empty());
        assert_eq!(rows, plain_m, "ssup, {name}");
    }
}

#[test]
fn a_quoted_comma_quote_and_newline_belong_to_the_field_and_lines_count_physical_lines() {
    let text = "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace\r\n\
                \"Subj,1\",Basic,0,obj1,94.0,558.0,16669,True,10,False\r\n\
                \"Subj \"\"2\"\"\nsecond line\",Basic,0,obj1,94.0,558.0,16669,True,10,False\n\
                S3,Basic,0,obj1,x,558.0,16669,True,10,False\n";
    let e = read_placements("q.csv", text).unwrap_err();
    assert_eq!(e.to_string(), "q.csv: line 5: PosX = \"x\" is not a number");
    let rows = read_placements("q.csv", &text.replace(",x,", ",1,")).unwrap();
    assert_eq!(rows[0].id, "Subj,1");
    assert_eq!(rows[1].id, "Subj \"2\"\nsecond line");
    assert_eq!(rows.iter().map(|r| r.line).collect::<Vec<_>>(), [2, 3, 5]);
    // Blank lines (LF or CRLF) are skipped and still counted.
    let blank = text.replace("S3,", "\r\n\n\nS3,");
    assert_eq!(read_placements("q.csv", &blank).unwrap_err().line, 8);
    let rows = read_placements("q.csv", &format!("\n\n{}", blank.replace(",x,", ",1,"))).unwrap();
    assert_eq!(rows.iter().map(|r| r.line).collect::<Vec<_>>(), [4, 5, 10]);
}

#[test]
fn a_missing_column_is_named_with_the_file() {
    let no_posx = map_fields(&humans(), |_, mut f| {
        f.remove(4);
        f
    });
    let e = read_placements("humans.csv", &no_posx).unwrap_err();
    assert_eq!(e.to_string(), "humans.csv: line 1: missing column 'PosX'");
    let no_total = map_fields(&ssup(), |_, mut f| {
        f.remove(3);
        f
    });
    let e = read_model_rows("ssup.csv", &no_total, true).unwrap_err();
    assert_eq!(e.to_string(), "ssup.csv: line 1: missing column 'TotalAttempts'");
    // An empty file has no header.
    assert_eq!(read_placements("e.csv", "").unwrap_err().to_string(), "e.csv: line 1: empty file: no header");
}

#[test]
fn a_bad_value_names_the_line_and_the_field_in_any_column_order() {
    let bad = map_fields(&humans(), |i, mut f| {
        if i == 1234 {
            f[4] = "abc".into();
        }
        f
    });
    let want = "humans.csv: line 1234: PosX = \"abc\" is not a number";
    assert_eq!(read_placements("humans.csv", &bad).unwrap_err().to_string(), want);
    assert_eq!(read_placements("humans.csv", &bom(&crlf(&reversed(&bad)))).unwrap_err().to_string(), want);
    let bad = with_line(&humans(), 40, "Subj_9,Basic,0,obj1,1,2,3,True,4,Maybe,True");
    let want = "humans.csv: line 40: SuccessPlace = \"Maybe\" is not True or False";
    assert_eq!(read_placements("humans.csv", &bad).unwrap_err().to_string(), want);
    let bad = map_fields(&ssup(), |i, mut f| {
        if i == 999 {
            f[2] = "x".into();
        }
        f
    });
    let e = read_model_rows("ssup.csv", &bad, false).unwrap_err();
    assert_eq!(e.to_string(), "ssup.csv: line 999: AttemptNum = \"x\" is not an integer");
    // Infinite and NaN positions are not numbers either.
    let bad = with_line(&ssup(), 5, "Basic,0,0,1,obj1,inf,2");
    let e = read_model_rows("ssup.csv", &bad, false).unwrap_err();
    assert_eq!(e.to_string(), "ssup.csv: line 5: PosX = \"inf\" is not a number");
}

#[test]
fn a_truncated_last_line_is_an_error_with_its_line() {
    let h = humans();
    let last = h.lines().count();
    // Cut in the middle of the 5th field: 4 fields and a piece remain.
    let t = h.trim_end();
    let start = t.rfind('\n').unwrap() + 1;
    let fourth_comma = t[start..].match_indices(',').nth(3).unwrap().0;
    let cut = &t[..start + fourth_comma + 3];
    let e = read_placements("humans.csv", cut).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("humans.csv: line {last}: 5 field(s) where the header has 11 (truncated or broken line?)")
    );
    // Cut inside the last field: the field count holds, the value does not.
    let cut = &h.trim_end()[..h.trim_end().len() - 2];
    let e = read_placements("humans.csv", cut).unwrap_err();
    assert_eq!(e.line, last as u64);
    assert!(e.message.starts_with("Robust = \"Tr\"") || e.message.starts_with("Robust = \"Fal\""), "{e}");
    // A model file cut after a comma.
    let m = ssup();
    let cut = &m[..m.trim_end().rfind(',').unwrap() + 1];
    let e = read_model_rows("ssup.csv", cut, false).unwrap_err();
    assert_eq!(e.line, m.lines().count() as u64);
    assert_eq!(e.message, "PosY = \"\" is not a number");
}

#[test]
fn a_garbage_line_is_an_error_with_its_line_or_skipped_and_counted() {
    let h = humans();
    let mut lines: Vec<&str> = h.lines().collect();
    lines.insert(500, "#!@ garbage ; not a row");
    lines.insert(3000, "1,2,3,4,5,6,7,8,9,10,11,12,13");
    let text = lines.join("\n") + "\n";
    let e = read_placements("humans.csv", &text).unwrap_err();
    assert_eq!(e.to_string(), "humans.csv: line 501: 1 field(s) where the header has 11 (truncated or broken line?)");
    let mut rd = data::placements("humans.csv", text.as_bytes()).unwrap().skip_bad(true);
    let rows: Vec<PlacementRow> = rd.by_ref().collect::<Result<_, _>>().unwrap();
    assert_eq!(rd.skipped().count, 2);
    let lines: Vec<u64> = rd.skipped().first.iter().map(|e| e.line).collect();
    assert_eq!(lines, [501, 3001]);
    assert_eq!(rd.skipped().first[1].message, "13 field(s) where the header has 11 (an unquoted comma?)");
    // The good rows are all there, each with its (shifted) line.
    let plain = read_placements("humans.csv", &h).unwrap();
    assert_eq!(rows.len(), plain.len());
    let shift = |l: u64| l + (l > 500) as u64 + (l > 2999) as u64;
    assert!(rows.iter().zip(&plain).all(|(a, b)| a.line == shift(b.line) && a.x == b.x && a.id == b.id));
}

#[test]
fn non_utf8_bytes_are_an_error_with_the_line_and_field() {
    let h = humans();
    let mut bytes = Vec::new();
    for (i, line) in h.lines().enumerate() {
        if i + 1 == 77 {
            bytes.extend_from_slice(b"Subj\xff\xfe");
            bytes.extend_from_slice(&line.as_bytes()[line.find(',').unwrap()..]);
        } else {
            bytes.extend_from_slice(line.as_bytes());
        }
        bytes.push(b'\n');
    }
    let e = humans_rows("humans.csv", &bytes).unwrap_err();
    assert_eq!(e.to_string(), "humans.csv: line 77: ID is not UTF-8 text (byte 5 after \"Subj\")");
    let mut rd = data::placements("humans.csv", &bytes[..]).unwrap().skip_bad(true);
    assert_eq!(rd.by_ref().filter(|r| r.is_ok()).count(), 6546);
    assert_eq!(rd.skipped().count, 1);
    // In the header.
    let e = humans_rows("h.csv", b"ID,Tr\xc3ial,X\n1,2,3\n").unwrap_err();
    assert_eq!(e.to_string(), "h.csv: line 1: header field 2 is not UTF-8 text");
    // In a column the reader ignores: no error; in the Origin column it reads: named.
    let mut b = b"Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY,Note\nBasic,0,0,1,obj1,1,2,".to_vec();
    b.extend_from_slice(b"\xff\n");
    assert_eq!(model_rows("m.csv", &b).unwrap().len(), 1);
    let mut b = b"Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY,Origin\nBasic,0,0,1,obj1,1,2,".to_vec();
    b.extend_from_slice(b"\xff\n");
    let e = model_rows("m.csv", &b).unwrap_err();
    assert!(e.to_string().starts_with("m.csv: line 2: Origin is not UTF-8 text"), "{e}");
}

#[test]
fn an_unclosed_quote_is_an_error_at_its_line() {
    let h = humans();
    let text = with_line(&h, 300, "\"Subj_1,Basic,0,obj1,94.0,558.0,16669,True,10,False,True");
    let e = read_placements("humans.csv", &text).unwrap_err();
    assert_eq!(e.line, 300, "{e}");
    assert!(e.message.contains("field(s) where the header has 11"), "{e}");
}

#[test]
fn compare_and_fingerprint_of_every_variant_equal_the_plain_files() {
    let (h, m) = (humans(), ssup());
    let opts = Options { bootstrap: 20, seed: 4, ..Options::default() };
    let (plain, skipped) = compare::compare_csv("h", &h, "m", &m, &opts).unwrap();
    assert!(skipped.is_empty());
    let plain_prints = fingerprint(&read_model_rows("m", &m, false).unwrap().0);
    for ((name, hv), (_, mv)) in variants(&h).into_iter().zip(variants(&m)) {
        let hr = data::placements("h", hv.as_bytes()).unwrap();
        let mr = data::model_rows("m", mv.as_bytes()).unwrap();
        let (c, hs, ms) = compare::compare_readers(hr, mr, false, &opts).unwrap();
        assert_eq!(c, plain, "{name}");
        assert_eq!((hs.count, ms.count), (0, 0));
        let mut fp = Fingerprinter::new("m");
        for r in data::model_rows("m", mv.as_bytes()).unwrap() {
            fp.add(&r.unwrap()).unwrap();
        }
        assert_eq!(fp.finish(), plain_prints, "{name}");
    }
}

#[test]
fn the_streaming_fingerprint_refuses_a_run_split_across_the_file_and_bad_totals() {
    let m = "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\nA,0,0,2,obj1,1,2\nA,1,0,1,obj1,1,2\n\
             A,0,1,2,obj2,1,2\n";
    let mut fp = Fingerprinter::new("m.csv");
    let rows = read_model_rows("m.csv", m, false).unwrap().0;
    fp.add(&rows[0]).unwrap();
    fp.add(&rows[1]).unwrap();
    let e = fp.add(&rows[2]).unwrap_err();
    assert!(matches!(e, FingerprintError::RunSplit { line: 4, .. }), "{e}");
    assert_eq!(e.to_string(), "m.csv: line 4: run 0 of A continues after other runs' rows");
    // In memory the split run is one run, as before.
    assert_eq!(fingerprint(&rows)["A"].runs, 2);
    let mut fp = Fingerprinter::new("m.csv");
    let bad = read_model_rows("m.csv", &m.replace("A,1,0,1", "A,1,0,0"), false).unwrap().0;
    fp.add(&bad[0]).unwrap();
    assert_eq!(fp.add(&bad[1]).unwrap_err().to_string(), "m.csv: line 3: TotalAttempts 0 is outside 1..=11");
}

/// The JSON line `replay --json` prints last.
fn replay_json(path: &Path, extra: &[&str]) -> (bool, serde_json::Value, String) {
    let mut args = vec!["replay", "--placements", path.to_str().unwrap(), "--json"];
    args.extend(extra);
    let (ok, out, err) = cli(&args);
    (ok, out.lines().last().and_then(|l| serde_json::from_str(l).ok()).unwrap_or_default(), err)
}

#[test]
fn cli_replay_reads_every_variant_and_names_bad_lines() {
    let dir = temp_dir("replay");
    let h = humans();
    let head: String = h.lines().take(121).map(|l| format!("{l}\n")).collect();
    let plain = dir.join("plain.csv");
    std::fs::write(&plain, &head).unwrap();
    let (ok, want, err) = replay_json(&plain, &[]);
    assert!(ok, "{err}");
    assert_eq!(want["total"], 120);
    let v = dir.join("variant.csv");
    std::fs::write(&v, bom(&crlf(&extra_column(&quoted(&reversed(&head)))))).unwrap();
    let (ok, got, err) = replay_json(&v, &[]);
    assert!(ok, "{err}");
    assert_eq!(got, want);
    // A bad value stops the replay with the file, line and field.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, with_line(&head, 57, "Subj_1,Basic,0,obj1,9x,558.0,1,True,10,False,True")).unwrap();
    let (ok, _, err) = replay_json(&bad, &[]);
    assert!(!ok);
    assert!(err.contains(&format!("{}: line 57: PosX = \"9x\" is not a number", bad.display())), "{err}");
    // With --skip-bad it is left out and counted, with the other kinds of skipped rows.
    let (ok, got, err) = replay_json(&bad, &["--skip-bad"]);
    assert!(ok, "{err}");
    assert_eq!(
        (got["total"].as_u64(), got["skipped"].as_u64(), got["unreadable"].as_u64()),
        (Some(119), Some(1), Some(1))
    );
    assert!(err.contains("skipped") && err.contains("line 57: PosX") && err.contains("1 row(s) skipped"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_compare_reads_variants_and_skip_bad_extends_to_the_human_file() {
    let dir = temp_dir("compare");
    let (h, m) = (humans(), ssup());
    let (hp, mp) = (dir.join("h.csv"), dir.join("m.csv"));
    std::fs::write(&hp, bom(&crlf(&reversed(&h)))).unwrap();
    std::fs::write(&mp, extra_column(&quoted(&m))).unwrap();
    let args = |h: &Path, extra: &[&str]| {
        let mut a: Vec<String> = ["compare", "--model", mp.to_str().unwrap(), "--humans", h.to_str().unwrap()]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(["--bootstrap", "0", "--reference", data_path("ssup_full.csv").to_str().unwrap()].map(String::from));
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |a: Vec<String>| cli(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    let (ok, out, err) = run(args(&hp, &[]));
    assert!(ok, "{err}");
    assert!(out.contains("accuracy  r 0.861") && out.contains("attempts  r 0.710"), "{out}");
    let solve = out.lines().find(|l| l.starts_with("solve ")).unwrap_or_default();
    assert_eq!(solve.split_whitespace().nth(1), Some("1.000"), "the file against itself: {out}");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, with_line(&h, 4321, "garbage")).unwrap();
    let (ok, _, err) = run(args(&bad, &[]));
    assert!(!ok && err.contains("bad.csv: line 4321: 1 field(s) where the header has 11"), "{err}");
    let (ok, out, err) = run(args(&bad, &["--skip-bad"]));
    assert!(ok, "{err}");
    assert!(err.contains("skipped 1 unreadable line(s) of") && err.contains("line 4321"), "{err}");
    assert!(out.contains("accuracy  r 0.8"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_merge_streams_sorted_shards_sorts_others_and_reports_bad_rows() {
    use vtools::agent::eval;
    let dir = temp_dir("merge");
    let m = ssup();
    let header = m.lines().next().unwrap();
    // Shards by run parity, as published (not catalog order) and as `vtools eval` writes them.
    let shard = |k: i64| -> String {
        let mut s = format!("{header}\n");
        for l in m.lines().skip(1).filter(|l| l.split(',').nth(1).unwrap().parse::<i64>().unwrap() % 2 == k) {
            s.push_str(l);
            s.push('\n');
        }
        s
    };
    let raw = [shard(0), shard(1)];
    let want = eval::merge(&[("a".into(), raw[0].clone()), ("b".into(), raw[1].clone())]).unwrap();
    let sorted: Vec<String> = raw.iter().map(|s| eval::merge(&[("s".into(), s.clone())]).unwrap()).collect();
    let out = dir.join("out.csv");
    let paths: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("s{i}.csv"))).collect();
    let merge = |extra: &[&str]| {
        let mut a: Vec<&str> = vec!["merge"];
        a.extend(paths.iter().map(|p| p.to_str().unwrap()));
        a.extend(["--out", out.to_str().unwrap()]);
        a.extend(extra);
        cli(&a)
    };
    for (i, s) in sorted.iter().enumerate() {
        std::fs::write(&paths[i], crlf(s)).unwrap();
    }
    let (ok, _, err) = merge(&[]);
    assert!(ok, "{err}");
    assert!(!err.contains("sorting in memory"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), want);
    // A BOM, quoted fields, columns in another order and an extra column: the same output.
    for (i, s) in sorted.iter().enumerate() {
        std::fs::write(&paths[i], bom(&extra_column(&quoted(&reversed(s))))).unwrap();
    }
    std::fs::remove_file(&out).unwrap();
    let (ok, _, err) = merge(&[]);
    assert!(ok, "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), want);
    // Shards in another order are sorted in memory, to the same file.
    for (i, s) in raw.iter().enumerate() {
        std::fs::write(&paths[i], s).unwrap();
    }
    std::fs::remove_file(&out).unwrap();
    let (ok, _, err) = merge(&[]);
    assert!(ok && err.contains("sorting in memory"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), want);
    // A duplicate names both files and lines; the output is left as it was.
    std::fs::write(&paths[1], &sorted[0]).unwrap();
    let (ok, _, err) = merge(&[]);
    assert!(!ok && err.contains("s0.csv line 2") && err.contains("s1.csv line 2"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), want);
    // A bad row stops the merge with its line, or with --skip-bad is left out and counted.
    std::fs::write(&paths[0], with_line(&sorted[0], 10, "Basic,x,0,1,obj1,1,2")).unwrap();
    std::fs::write(&paths[1], &sorted[1]).unwrap();
    let (ok, _, err) = merge(&[]);
    assert!(!ok && err.contains("s0.csv: line 10: Idx = \"x\" is not an integer"), "{err}");
    let (ok, _, err) = merge(&["--skip-bad"]);
    assert!(ok && err.contains("skipped 1 unreadable line(s) of"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), want.lines().count() - 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Lines in `bytes` as the reader counts them, at most.
fn max_lines(bytes: &[u8]) -> u64 {
    bytes.iter().filter(|&&b| b == b'\n' || b == b'\r').count() as u64 + 1
}

/// Line (1-based) of byte offset `pos`.
fn line_of(bytes: &[u8], pos: usize) -> u64 {
    bytes[..pos.min(bytes.len())].iter().filter(|&&b| b == b'\n').count() as u64 + 1
}

/// Reads `bytes` both ways (stopping and skipping) and through the aggregators: no panic; an
/// error names a line in `lo..=` the file's last line and the file.
fn check_file(humans: bool, bytes: &[u8], lo: u64) -> Result<(), TestCaseError> {
    let file = if humans { "humans.csv" } else { "ssup.csv" };
    let hi = max_lines(bytes);
    let check = |e: &DataError| -> Result<(), TestCaseError> {
        prop_assert!(e.line >= lo.max(1) && e.line <= hi, "line {} outside {lo}..={hi}: {e}", e.line);
        let text = e.to_string();
        prop_assert!(text.starts_with(&format!("{file}: line {}: ", e.line)), "{text}");
        Ok(())
    };
    if humans {
        match humans_rows(file, bytes) {
            Ok(rows) => {
                let mut u = HumanUnits::default();
                rows.iter().for_each(|r| u.add(r));
                let _ = u.finish();
            }
            Err(e) => check(&e)?,
        }
        match data::placements(file, bytes) {
            Ok(rd) => {
                let mut rd = rd.skip_bad(true);
                let n = rd.by_ref().filter(|r| r.is_ok()).count() as u64;
                prop_assert!(n + rd.skipped().count <= hi);
                for e in &rd.skipped().first {
                    check(e)?;
                }
            }
            Err(e) => check(&e)?,
        }
    } else {
        match model_rows(file, bytes) {
            Ok(rows) => {
                let mut u = ModelUnitsBuilder::default();
                let mut fp = Fingerprinter::new(file);
                for r in &rows {
                    let _ = u.add(file, r);
                    let _ = fp.add(r);
                }
                let _ = (u.finish(), fp.finish(), fingerprint(&rows));
            }
            Err(e) => check(&e)?,
        }
        match data::model_rows(file, bytes) {
            Ok(rd) => {
                let mut rd = rd.skip_bad(true);
                let n = rd.by_ref().filter(|r| r.is_ok()).count() as u64;
                prop_assert!(n + rd.skipped().count <= hi);
            }
            Err(e) => check(&e)?,
        }
    }
    Ok(())
}

#[derive(Clone, Debug)]
enum Mutation {
    Insert(Vec<u8>),
    Delete(usize),
    Replace(u8),
    Truncate,
    DuplicateLine,
    Quote,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let bytes = prop::collection::vec(
        prop_oneof![4 => any::<u8>(), 2 => Just(b','), 1 => Just(b'"'), 1 => Just(b'\n'), 1 => Just(b'\r')],
        1..12,
    );
    prop_oneof![
        bytes.prop_map(Mutation::Insert),
        (1usize..60).prop_map(Mutation::Delete),
        any::<u8>().prop_map(Mutation::Replace),
        Just(Mutation::Truncate),
        Just(Mutation::DuplicateLine),
        Just(Mutation::Quote),
    ]
}

#[test]
fn mutations_of_the_published_files_give_rows_or_an_error_at_or_after_the_mutated_line() {
    let files = [humans().into_bytes(), ssup().into_bytes()];
    let counts = std::cell::Cell::new([0usize; 2]);
    let r = runner(200).run(
        &(0..2usize, any::<prop::sample::Index>(), prop::collection::vec(mutation(), 1..4)),
        |(which, at, muts)| {
            let mut b = files[which].clone();
            let mut lo = u64::MAX;
            for m in muts {
                let pos = at.index(b.len());
                lo = lo.min(line_of(&b, pos));
                match m {
                    Mutation::Insert(x) => drop(b.splice(pos..pos, x)),
                    Mutation::Delete(n) => drop(b.drain(pos..(pos + n).min(b.len()))),
                    Mutation::Replace(x) => b[pos] = x,
                    Mutation::Truncate => b.truncate(pos),
                    Mutation::DuplicateLine => {
                        let start = b[..pos].iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1);
                        let end = b[pos..].iter().position(|&c| c == b'\n').map_or(b.len(), |i| pos + i + 1);
                        let line = b[start..end].to_vec();
                        b.splice(end..end, line);
                    }
                    Mutation::Quote => b.insert(pos, b'"'),
                }
                if b.is_empty() {
                    break;
                }
            }
            let ok =
                if which == 0 { humans_rows("humans.csv", &b).is_ok() } else { model_rows("ssup.csv", &b).is_ok() };
            let mut c = counts.get();
            c[ok as usize] += 1;
            counts.set(c);
            check_file(which == 0, &b, lo)
        },
    );
    let [errors, oks] = counts.get();
    eprintln!("mutated files: {oks} read, {errors} refused with a line");
    r.unwrap();
}

/// A line of a generated file: a near-valid row, printable noise, or any bytes.
fn line(humans: bool) -> impl Strategy<Value = Vec<u8>> {
    let field = prop_oneof![
        "[0-9]{1,4}(\\.[0-9]{1,3})?",
        Just("obj1".to_string()),
        Just("Basic".to_string()),
        Just("True".to_string()),
        Just("NaN".to_string()),
        Just(String::new()),
        "\"[ -~]{0,8}\"",
        "[ -~]{0,6}",
    ];
    let n = if humans { 11 } else { 7 };
    prop_oneof![
        3 => prop::collection::vec(field, n - 1..n + 2).prop_map(|f| f.join(",").into_bytes()),
        1 => "[ -~]{0,60}".prop_map(String::into_bytes),
        1 => prop::collection::vec(any::<u8>(), 0..40),
    ]
}

#[test]
fn generated_lines_give_rows_or_an_error_naming_a_line() {
    let header = |h: bool| {
        if h {
            "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace,Robust\n"
        } else {
            "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n"
        }
    };
    let strategy = any::<bool>()
        .prop_flat_map(move |h| (Just(h), prop::collection::vec(line(h), 0..30), any::<bool>(), any::<bool>()));
    let r = runner(300).run(&strategy, |(h, lines, crlf, bom)| {
        let mut b = Vec::new();
        if bom {
            b.extend_from_slice("\u{feff}".as_bytes());
        }
        b.extend_from_slice(header(h).as_bytes());
        for l in lines {
            b.extend_from_slice(&l);
            b.extend_from_slice(if crlf { b"\r\n" } else { b"\n" });
        }
        check_file(h, &b, 2)
    });
    r.unwrap();
}

// ---- large inputs ----

fn big_mb() -> u64 {
    std::env::var("VTOOLS_BIG_CSV_MB").ok().and_then(|s| s.parse().ok()).unwrap_or(32)
}

/// Writes `header` and then `row(i)` for i = 0.. until the file reaches `bytes` and the number
/// of rows is a multiple of `whole`; returns the number of rows.
fn write_big(path: &Path, header: &str, bytes: u64, whole: u64, mut row: impl FnMut(u64) -> String) -> u64 {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap());
    w.write_all(header.as_bytes()).unwrap();
    let (mut n, mut size) = (0u64, header.len() as u64);
    while size < bytes || n % whole != 0 {
        let r = row(n);
        size += r.len() as u64;
        w.write_all(r.as_bytes()).unwrap();
        n += 1;
    }
    w.flush().unwrap();
    n
}

/// Runs the CLI: success, stdout, stderr, peak RSS in kB, seconds. The peak is the child's
/// `VmHWM` (its own high-water mark since exec), read every 2 ms while it runs: the rusage of a
/// spawned child also counts this test process's memory from before the exec.
fn timed(args: &[&str]) -> (bool, String, String, u64, f64) {
    // A command that ends before the first read leaves a zombie without VmHWM (on a loaded
    // machine the reading thread may not run at all meanwhile): run it again.
    for _ in 0..5 {
        let r = timed_once(args);
        if r.3 > 0 {
            return r;
        }
    }
    panic!("no VmHWM read for {args:?} in 5 runs (is /proc mounted?)");
}

fn timed_once(args: &[&str]) -> (bool, String, String, u64, f64) {
    use std::io::Read;
    let start = std::time::Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_vtools"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            r.read_to_end(&mut v).unwrap();
            String::from_utf8_lossy(&v).into_owned()
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak_kb = 0u64;
    let status = loop {
        // The high-water mark only grows, so the last read is at most 2 ms behind the end.
        if let Ok(text) = std::fs::read_to_string(&status_file) {
            let hwm = text.lines().find_map(|l| l.strip_prefix("VmHWM:")).map(|v| v.trim().trim_end_matches(" kB"));
            peak_kb = peak_kb.max(hwm.and_then(|v| v.parse().ok()).unwrap_or(0));
        }
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    (status.success(), out.join().unwrap(), err.join().unwrap(), peak_kb, start.elapsed().as_secs_f64())
}

/// The rows of a published file (no header), as a repeating source.
fn body(text: &str) -> Vec<String> {
    text.lines().skip(1).map(|l| format!("{l}\n")).collect()
}

#[test]
fn large_files_stream_in_bounded_memory() {
    let mb = big_mb();
    let bytes = mb << 20;
    // Growth allowed over the same command on the published files: at most half the file, and
    // never 100 MB (the bound for the 1 GB case).
    let limit_kb = (bytes / 2 / 1024).min(100 * 1024);
    let dir = temp_dir("big");
    let (h, m) = (humans(), ssup());
    let (hb, mb_rows) = (body(&h), body(&m));
    let (hh, mh) = (h.lines().next().unwrap().to_string() + "\n", m.lines().next().unwrap().to_string() + "\n");
    let (hp, mp) = (data_path("humans_original.csv"), data_path("ssup_full.csv"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let mut report = Vec::new();
    let mut check = |what: &str, small: Vec<String>, big: Vec<String>, path: &Path| -> (String, String) {
        let a: Vec<&str> = small.iter().map(|s| s.as_str()).collect();
        let (ok, _, err, base, _) = timed(&a);
        assert!(ok, "{what} on the published files: {err}");
        let a: Vec<&str> = big.iter().map(|s| s.as_str()).collect();
        let (ok, out, err, peak, secs) = timed(&a);
        assert!(ok, "{what}: {err}");
        let size = std::fs::metadata(path).unwrap().len();
        let line = format!(
            "{what}: {:.0} MB in {secs:.1} s, peak RSS {:.1} MB (published files: {:.1} MB)",
            size as f64 / 1048576.0,
            peak as f64 / 1024.0,
            base as f64 / 1024.0
        );
        eprintln!("{line}");
        report.push(line);
        assert!(peak < base + limit_kb, "{what}: peak RSS {peak} kB against {base} kB on the published files");
        (out, err)
    };

    // compare --humans: the published rows over and over (the same participants and runs, so the
    // per-participant and per-run state stays the same size while the rows grow).
    let (bh, bm) = (dir.join("humans.csv"), dir.join("model.csv"));
    write_big(&bh, &hh, bytes, 1, |i| hb[i as usize % hb.len()].clone());
    write_big(&bm, &mh, bytes, 1, |i| mb_rows[i as usize % mb_rows.len()].clone());
    let args = |h: &Path, m: &Path| {
        ["compare", "--bootstrap", "0", "--humans", &s(h), "--model", &s(m)].map(String::from).to_vec()
    };
    let (out, _) = check("compare --humans", args(&hp, &mp), args(&bh, &bm), &bh);
    assert!(out.contains("20 levels"), "{out}");
    std::fs::remove_file(&bh).unwrap();
    std::fs::remove_file(&bm).unwrap();

    // compare --reference: copies of the published runs under new Idx values give exactly the
    // published fingerprint (every share is the same ratio).
    let per_copy = 100_000i64;
    let rows = mb_rows.len() as u64;
    write_big(&bm, &mh, bytes, rows, |i| {
        let (copy, r) = ((i / rows) as i64, &mb_rows[(i % rows) as usize]);
        let mut f = r.splitn(3, ',');
        let (t, idx, rest) = (f.next().unwrap(), f.next().unwrap().parse::<i64>().unwrap(), f.next().unwrap());
        format!("{t},{},{rest}", idx + copy * per_copy)
    });
    let args = |m: &Path| ["compare", "--json", "--model", &s(m), "--reference", &s(&mp)].map(String::from).to_vec();
    let (out, _) = check("compare --reference", args(&mp), args(&bm), &bm);
    let (_, small, _) = cli(&["compare", "--json", "--model", &s(&mp), "--reference", &s(&mp)]);
    let json = |o: &str| -> serde_json::Value { serde_json::from_str(o.lines().last().unwrap()).unwrap() };
    let (big, small) = (json(&out), json(&small));
    assert_eq!(big["fits"], small["fits"]);
    assert_eq!(big["levels"]["Basic"][0]["solve"], small["levels"]["Basic"][0]["solve"]);
    std::fs::remove_file(&bm).unwrap();

    // replay --skip-bad: 100 real placements, then rows naming a tool the level does not have
    // (left out without a simulation, so the test stays quick at any size).
    let br = dir.join("replay.csv");
    let n = write_big(&br, &hh, bytes, 1, |i| {
        if (i as usize) < 100 {
            hb[i as usize].clone()
        } else {
            format!("Subj_{i},Basic,0,obj9,82.0,416.0,100,True,1,True,True\n")
        }
    });
    let head = dir.join("replay-head.csv");
    std::fs::write(&head, format!("{hh}{}", hb[..100].concat())).unwrap();
    let args = |p: &Path| ["replay", "--skip-bad", "--json", "--placements", &s(p)].map(String::from).to_vec();
    let (out, _) = check("replay --skip-bad", args(&head), args(&br), &br);
    let v = json(&out);
    assert_eq!((v["total"].as_u64(), v["skipped"].as_u64()), (Some(100), Some(n - 100)), "{v}");
    std::fs::remove_file(&br).unwrap();

    // merge: two shards of runs on Basic, in eval order, into one sorted file.
    let shards = [dir.join("s0.csv"), dir.join("s1.csv")];
    let mut written = 0;
    for (k, p) in shards.iter().enumerate() {
        written += write_big(p, &mh, bytes / 2, 3, |i| {
            let (idx, a) = ((i / 3) * 2 + k as u64, i % 3);
            format!("Basic,{idx},{a},3,obj{},{}.5,{}.25\n", a + 1, 100 + idx % 400, 200 + a)
        });
    }
    let small_shards = [dir.join("t0.csv"), dir.join("t1.csv")];
    for (k, p) in small_shards.iter().enumerate() {
        std::fs::write(p, format!("{mh}Basic,{k},0,1,obj1,1,2\n")).unwrap();
    }
    let out_path = dir.join("merged.csv");
    let args = |a: &Path, b: &Path| ["merge", &s(a), &s(b), "--out", &s(&out_path)].map(String::from).to_vec();
    check("merge", args(&small_shards[0], &small_shards[1]), args(&shards[0], &shards[1]), &shards[0]);
    let f = std::io::BufReader::new(std::fs::File::open(&out_path).unwrap());
    assert_eq!(std::io::BufRead::lines(f).count() as u64, written + 1);
    std::fs::remove_dir_all(&dir).unwrap();
    eprintln!("large inputs ({mb} MB each):\n  {}", report.join("\n  "));
}
