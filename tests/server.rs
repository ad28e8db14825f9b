//! `vtools serve` and `vtools export` against a real server: the binary on a free port of
//! 127.0.0.1, a fresh database per test, a blocking HTTP client. Covers the pages' headers,
//! idempotent storage (duplicates, replacements, late older copies), refusals of bad bodies,
//! concurrent sessions, a kill -9 in the middle of a burst (then a restart), the token, the log,
//! the exports that `vtools replay` and `vtools compare` read, and a bounded load test whose
//! throughput and p99 latency are written to target/tmp/server-load.json (reported, not
//! asserted: speed belongs in benchmarks).
// Native only (a server process, ureq); `wasm-pack test` builds every test target for wasm32.
#![cfg(not(target_arch = "wasm32"))]

use serde_json::{json, Value};
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_vtools");
const TOKEN: &str = "test-token-0123456789abcdef";

/// A number not handed out before in this process (for file names).
fn unique() -> usize {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

/// A fresh directory under target/tmp.
fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("server-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Stand-in pages: what the server checks for and a file of each type it must label.
fn site(dir: &Path) -> PathBuf {
    let web = dir.join("web");
    std::fs::create_dir_all(web.join("pkg")).unwrap();
    std::fs::write(web.join("index.html"), "<!doctype html><title>t</title>").unwrap();
    std::fs::write(web.join("pkg/vtools.js"), "export default 1;").unwrap();
    std::fs::write(web.join("pkg/vtools_bg.wasm"), b"\0asm\x01\0\0\0").unwrap();
    std::fs::write(web.join("x.mjs"), "export const x = 1;").unwrap();
    std::fs::write(web.join("experiment.json"), r#"{"levels": "protocol"}"#).unwrap();
    web
}

struct Server {
    child: Child,
    base: String,
    log: PathBuf,
}

impl Server {
    fn start(dir: &Path, args: &[&str]) -> Server {
        Server::start_env(dir, args, &[])
    }

    fn start_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Server {
        let web = dir.join("web");
        if !web.exists() {
            site(dir);
        }
        let log = dir.join(format!("server-{}.log", unique()));
        let mut cmd = Command::new(BIN);
        cmd.args(["serve", "--dir", web.to_str().unwrap(), "--db", dir.join("study.sqlite").to_str().unwrap()])
            .args(["--addr", "127.0.0.1:0"])
            .args(args)
            .env_remove("VTOOLS_TOKEN")
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log).unwrap());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let base = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("no listening line: {line:?}; log: {}", std::fs::read_to_string(&log).unwrap()))
            .trim_end_matches('/')
            .to_string();
        Server { child, base, log }
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// SIGTERM, and wait for the server to finish what it has.
    fn stop(mut self) -> String {
        let pid = self.child.id().to_string();
        // The shell's builtin kill: no procps needed.
        assert!(Command::new("sh").args(["-c", &format!("kill -TERM {pid}")]).status().unwrap().success());
        let st = self.child.wait().unwrap();
        assert!(st.success(), "the server exits cleanly on SIGTERM: {st}");
        std::fs::read_to_string(&self.log).unwrap()
    }

    /// SIGKILL: no chance to finish anything.
    fn kill9(mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(60)))
        .build()
        .into()
}

/// (status, body, headers) of a request.
struct Reply {
    status: u16,
    body: String,
    headers: HashMap<String, String>,
}

fn reply(r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Reply {
    let mut r = r.unwrap();
    let headers =
        r.headers().iter().map(|(k, v)| (k.as_str().to_string(), v.to_str().unwrap_or("").to_string())).collect();
    Reply { status: r.status().as_u16(), body: r.body_mut().read_to_string().unwrap_or_default(), headers }
}

fn get(a: &ureq::Agent, url: &str, token: Option<&str>) -> Reply {
    let mut req = a.get(url);
    if let Some(t) = token {
        req = req.header("Authorization", &format!("Bearer {t}"));
    }
    reply(req.call())
}

fn post(a: &ureq::Agent, url: &str, body: impl ureq::AsSendBody) -> Reply {
    reply(a.post(url).header("Content-Type", "application/json").send(body))
}

/// A placement row as the page writes it.
fn row(pid: &str, study: &str, trial: &str, attempt: u32, tool: &str, x: f64, y: f64, success: bool) -> Value {
    json!({
        "ID": pid, "Trial": trial, "AttemptNum": attempt, "Tool": tool, "PosX": x, "PosY": y,
        "Time": 1000 * (attempt + 1), "SuccessTrial": success, "TrialOrder": 1, "SuccessPlace": success,
        "RunEnd": if success { "solved" } else { "failed" }, "StudyID": study, "SessionID": "sess",
        "Mode": "experiment", "Timestamp": "2026-01-01T00:00:00.000Z",
    })
}

/// A results document as the page sends it: `n` rows (cheap stand-ins) after `rows`.
fn doc(pid: &str, study: &str, key: &str, revision: u64, rows: Vec<Value>, finished: bool) -> String {
    let events: Vec<Value> = (0..revision)
        .map(|i| {
            json!({"ID": pid, "Trial": "Basic", "TrialOrder": 1, "Event": "tool_select", "Tool": "obj1",
                        "Detail": format!("e{i}"), "Time": i, "Timestamp": "t", "StudyID": study, "SessionID": "sess",
                        "Mode": "experiment"})
        })
        .collect();
    json!({
        "participant": pid, "studyId": study, "sessionId": "sess", "sessionKey": key, "revision": revision,
        "startedAt": "2026-01-01T00:00:00.000Z", "finishedAt": if finished { json!("2026-01-01T00:20:00.000Z") } else { Value::Null },
        "config": {"levels": ["Basic"]}, "sequence": ["Basic"], "rows": rows, "events": events,
    })
    .to_string()
}

/// `n` rows that need no simulation to be plausible (for the storage tests).
fn filler(pid: &str, n: usize) -> Vec<Value> {
    (0..n).map(|i| row(pid, "S", "Basic", i as u32, "obj1", 100.0 + i as f64, 300.5, false)).collect()
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (out.status.success(), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

/// The stored documents (documents.jsonl of a fresh export), by session key.
fn stored_docs(dir: &Path) -> Vec<Value> {
    let out = dir.join(format!("export-{}", unique()));
    let (ok, _, err) =
        cli(&["export", "--db", dir.join("study.sqlite").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(out.join("documents.jsonl")).unwrap();
    text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn summary(dir: &Path) -> String {
    let (ok, out, err) = cli(&["export", "--db", dir.join("study.sqlite").to_str().unwrap(), "--summary"]);
    assert!(ok, "{err}");
    out.trim().to_string()
}

fn history(dir: &Path) -> Vec<(String, String, i64)> {
    let c = rusqlite::Connection::open(dir.join("study.sqlite")).unwrap();
    let mut st = c.prepare("SELECT session_key, action, revision FROM history ORDER BY id").unwrap();
    st.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?))).unwrap().map(|r| r.unwrap()).collect()
}

#[test]
fn pages_are_served_with_their_types_the_policy_and_the_results_header() {
    let dir = tmp("pages");
    let cfg = dir.join("study-config.json");
    std::fs::write(&cfg, r#"{"levels": ["Basic"], "timeLimitS": 60}"#).unwrap();
    let s = Server::start(&dir, &["--config", cfg.to_str().unwrap()]);
    let a = agent();
    let index = get(&a, &s.url("/"), None);
    assert_eq!(index.status, 200);
    assert!(index.headers["content-type"].starts_with("text/html"), "{:?}", index.headers);
    let csp = &index.headers["content-security-policy"];
    for part in
        ["default-src 'self'", "script-src 'self' 'wasm-unsafe-eval'", "connect-src 'self';", "object-src 'none'"]
    {
        assert!(csp.contains(part), "{part} in {csp}");
    }
    assert_eq!(index.headers["vtools-results"], "api/results");
    assert_eq!(index.headers["x-content-type-options"], "nosniff");
    assert_eq!(index.headers["referrer-policy"], "no-referrer");
    assert_eq!(get(&a, &s.url("/pkg/vtools_bg.wasm"), None).headers["content-type"], "application/wasm");
    for js in ["/pkg/vtools.js", "/x.mjs"] {
        let ct = &get(&a, &s.url(js), None).headers["content-type"];
        assert!(ct.starts_with("text/javascript") || ct.starts_with("application/javascript"), "{js}: {ct}");
    }
    // --config replaces the directory's experiment.json.
    let e = get(&a, &s.url("/experiment.json"), None);
    assert_eq!((e.status, e.body.as_str()), (200, r#"{"levels": ["Basic"], "timeLimitS": 60}"#));
    assert_eq!(get(&a, &s.url("/nothing.js"), None).status, 404);
    // study-config.json is in the directory above --dir.
    let outside = get(&a, &s.url("/%2e%2e/study-config.json"), None);
    assert_ne!(outside.status, 200, "nothing outside --dir is served: {}", outside.body);
    assert_eq!(get(&a, &s.url("/api/results"), None).status, 405);
}

#[test]
fn a_results_url_elsewhere_is_allowed_by_the_policy_and_startup_errors_say_what_is_missing() {
    let dir = tmp("startup");
    let cfg = dir.join("elsewhere.json");
    std::fs::write(&cfg, r#"{"resultsUrl": "https://results.example.org:8443/collect"}"#).unwrap();
    let s = Server::start(&dir, &["--config", cfg.to_str().unwrap()]);
    let csp = get(&agent(), &s.url("/"), None).headers["content-security-policy"].clone();
    assert!(csp.contains("connect-src 'self' https://results.example.org:8443;"), "{csp}");
    let log = s.stop();
    assert!(log.contains("sets resultsUrl https://results.example.org:8443/collect"), "warns: {log}");

    let db = dir.join("x.sqlite");
    let serve = |web: &Path, extra: &[&str]| {
        let mut args =
            vec!["serve", "--dir", web.to_str().unwrap(), "--db", db.to_str().unwrap(), "--addr", "127.0.0.1:0"];
        args.extend_from_slice(extra);
        cli(&args)
    };
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("index.html"), "x").unwrap();
    let (ok, _, err) = serve(&empty, &[]);
    assert!(!ok && err.contains("pkg/vtools.js is missing") && err.contains("bash web/build.sh"), "{err}");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"levels\": [}").unwrap();
    let (ok, _, err) = serve(&dir.join("web"), &["--config", bad.to_str().unwrap()]);
    assert!(!ok && err.contains("bad.json: not valid JSON"), "{err}");
    // A database inside the served directory could be downloaded: refused.
    let web = dir.join("web");
    std::fs::create_dir_all(web.join("data")).unwrap();
    for inside in [web.join("data/study.sqlite"), web.join("study.sqlite")] {
        let (ok, _, err) = cli(&["serve", "--dir", web.to_str().unwrap(), "--db", inside.to_str().unwrap()]);
        assert!(!ok && err.contains("is inside") && err.contains("served to anyone"), "{err}");
        assert!(!inside.exists());
    }
    let out = Command::new(BIN)
        .args([
            "serve",
            "--dir",
            dir.join("web").to_str().unwrap(),
            "--db",
            db.to_str().unwrap(),
            "--addr",
            "127.0.0.1:0",
        ])
        .env("VTOOLS_TOKEN", "short")
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("at least 16 characters"));
}

#[test]
fn a_session_is_one_row_a_retry_changes_nothing_and_a_newer_document_replaces_it() {
    let dir = tmp("idempotent");
    let s = Server::start(&dir, &[]);
    let a = agent();
    let url = s.url("/api/results");
    let v1 = doc("p1", "S", "key-aaaaaaaa", 1, filler("p1", 1), false);
    let v3 = doc("p1", "S", "key-aaaaaaaa", 3, filler("p1", 3), true);
    let v2 = doc("p1", "S", "key-aaaaaaaa", 2, filler("p1", 2), false);
    let action = |r: Reply| {
        assert_eq!(r.status, 200, "{}", r.body);
        let v: Value = serde_json::from_str(&r.body).unwrap();
        (v["action"].as_str().unwrap().to_string(), v["revision"].as_u64().unwrap())
    };
    assert_eq!(action(post(&a, &url, &v1)), ("inserted".into(), 1));
    assert_eq!(action(post(&a, &url, &v1)), ("duplicate".into(), 1), "a retry");
    assert_eq!(action(post(&a, &url, &v3)), ("replaced".into(), 3));
    assert_eq!(action(post(&a, &url, &v2)), ("stale".into(), 3), "an older copy arriving late");
    assert_eq!(action(post(&a, &url, &v3)), ("duplicate".into(), 3));
    // Another session of the same participant is another row.
    let other = doc("p1", "S", "key-bbbbbbbb", 1, filler("p1", 2), false);
    assert_eq!(action(post(&a, &url, &other)), ("inserted".into(), 1));

    let docs = stored_docs(&dir);
    assert_eq!(docs.len(), 2);
    assert_eq!(docs[0], serde_json::from_str::<Value>(&v3).unwrap(), "the newest document, as sent");
    assert_eq!(summary(&dir), "participants 1, sessions 2, completed 1, partial 1, placements 5, events 4");
    let h = history(&dir);
    let a_hist: Vec<_> = h.iter().filter(|r| r.0 == "key-aaaaaaaa").map(|r| (r.1.as_str(), r.2)).collect();
    assert_eq!(a_hist, [("inserted", 1), ("replaced", 3), ("stale", 2)], "the replacement is recorded");
    // Every POST counted on the one row; the replacement keeps the participant and when it first came.
    let c = rusqlite::Connection::open(dir.join("study.sqlite")).unwrap();
    let (participant, revision, posts, first, last): (String, i64, i64, String, String) = c
        .query_row(
            "SELECT participant, revision, posts, first_received, last_received FROM sessions WHERE session_key = ?1",
            ["key-aaaaaaaa"],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
        )
        .unwrap();
    assert_eq!((participant.as_str(), revision, posts), ("p1", 3, 5));
    assert!(first <= last, "first_received {first} after last_received {last}");
    let st: Value = serde_json::from_str(&get(&a, &s.url("/api/status"), None).body).unwrap();
    assert_eq!((st["sessions"].as_u64(), st["replacements"].as_u64()), (Some(2), Some(1)));

    // Without a sessionKey, participant + study + session + start time are the key.
    let plain = |rows: usize| {
        json!({"participant": "p2", "studyId": "S", "sessionId": "x", "startedAt": "t0", "rows": filler("p2", rows)})
            .to_string()
    };
    assert_eq!(action(post(&a, &url, &plain(1))).0, "inserted");
    assert_eq!(action(post(&a, &url, &plain(1))).0, "duplicate");
    assert_eq!(action(post(&a, &url, &plain(2))).0, "replaced");
    assert_eq!(stored_docs(&dir).len(), 3);
}

#[test]
fn malformed_and_oversized_bodies_get_a_clear_4xx_and_store_nothing() {
    let dir = tmp("malformed");
    let s = Server::start(&dir, &["--max-body-kib", "64"]);
    let a = agent();
    let url = s.url("/api/results");
    let refused = |r: Reply, status: u16, text: &str| {
        assert_eq!(r.status, status, "{}", r.body);
        let msg = serde_json::from_str::<Value>(&r.body).unwrap()["error"].as_str().unwrap().to_string();
        assert!(msg.contains(text), "'{text}' in '{msg}'");
    };
    refused(
        post(&a, &url, "{\"participant\": \"p\", "),
        400,
        "not JSON: EOF while parsing an object at line 1 column 21",
    );
    refused(post(&a, &url, ""), 400, "not JSON");
    refused(post(&a, &url, "[1, 2]"), 400, "the document: expected a JSON object");
    refused(post(&a, &url, &b"{\"participant\": \"\xff\"}"[..]), 400, "not UTF-8");
    refused(post(&a, &url, "{\"rows\": []}"), 400, "participant: missing");
    let mut rows = filler("p", 3);
    rows[1]["PosX"] = json!("left");
    refused(post(&a, &url, &doc("p", "S", "key-cccccccc", 1, rows, false)), 400, "rows[1].PosX: expected a number");
    refused(post(&a, &url, &doc("p", "S", "bad key!", 1, vec![], false)), 400, "sessionKey:");
    let big = doc("p", "S", "key-dddddddd", 1, filler("p", 400), false);
    assert!(big.len() > 64 * 1024);
    refused(post(&a, &url, &big), 413, "larger than this server's limit of 65536 bytes");
    assert_eq!(summary(&dir), "participants 0, sessions 0, completed 0, partial 0, placements 0, events 0");

    // A key that belongs to another participant is refused without naming that participant.
    assert_eq!(post(&a, &url, &doc("alice", "S", "key-eeeeeeee", 1, vec![], false)).status, 200);
    let r = post(&a, &url, &doc("mallory", "S", "key-eeeeeeee", 2, vec![], false));
    assert_eq!(r.status, 409);
    assert!(!r.body.contains("alice"), "{}", r.body);
    assert_eq!(stored_docs(&dir)[0]["participant"], "alice");
}

#[test]
fn concurrent_sessions_are_each_stored_once_with_their_last_revision() {
    let dir = tmp("concurrent");
    let s = Server::start(&dir, &[]);
    let url = s.url("/api/results");
    let threads: Vec<_> = (0..16)
        .map(|t| {
            let url = url.clone();
            std::thread::spawn(move || {
                let a = agent();
                for k in 0..8 {
                    let pid = format!("c{t}-{k}");
                    for rev in 1..=3u64 {
                        let d =
                            doc(&pid, "S", &format!("key-c{t}-{k}-xxxx"), rev, filler(&pid, rev as usize), rev == 3);
                        assert_eq!(post(&a, &url, &d).status, 200);
                    }
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
    let docs = stored_docs(&dir);
    assert_eq!(docs.len(), 128);
    assert!(docs.iter().all(|d| d["revision"] == 3 && d["rows"].as_array().unwrap().len() == 3));
    assert_eq!(summary(&dir), "participants 128, sessions 128, completed 128, partial 0, placements 384, events 384");
}

#[test]
fn kill_9_during_a_burst_loses_no_acknowledged_document() {
    let dir = tmp("kill");
    // What the server acknowledged: session key -> (highest revision, its document).
    let acked: Arc<Mutex<BTreeMap<String, (u64, String)>>> = Arc::default();
    let mut report = Vec::new();
    for round in 0..3u64 {
        let s = Server::start(&dir, &[]);
        let url = s.url("/api/results");
        let stop = Arc::new(AtomicBool::new(false));
        let count = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let workers: Vec<_> = (0..8)
            .map(|t| {
                let (url, stop, count, acked) = (url.clone(), stop.clone(), count.clone(), acked.clone());
                std::thread::spawn(move || {
                    let a = agent();
                    let mut sent = 0u64;
                    for i in 0u64.. {
                        if stop.load(Ordering::Relaxed) {
                            break;
                        }
                        // Each worker cycles over 4 sessions of its own, each document newer.
                        let (k, rev) = (i % 4, round * 1000 + i / 4 + 1);
                        let pid = format!("k{t}-{k}");
                        let d =
                            doc(&pid, "S", &format!("key-k{t}-{k}-xxxx"), rev, filler(&pid, (rev % 7) as usize), false);
                        sent += 1;
                        let ok = a.post(&url).header("Content-Type", "application/json").send(&d).map(|r| r.status());
                        match ok {
                            Ok(st) if st.as_u16() == 200 => {
                                count.fetch_add(1, Ordering::Relaxed);
                                let mut m = acked.lock().unwrap();
                                let e = m.entry(format!("key-k{t}-{k}-xxxx")).or_insert((0, String::new()));
                                if rev > e.0 {
                                    *e = (rev, d);
                                }
                            }
                            Ok(st) => panic!("unexpected status {st}"),
                            Err(_) => break, // the server is gone
                        }
                    }
                    sent
                })
            })
            .collect();
        let t0 = Instant::now();
        // A different moment in each round, with the writer busy all the time.
        let kill_at = 300 + 150 * round;
        while count.load(Ordering::Relaxed) < kill_at && t0.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(2));
        }
        s.kill9();
        stop.store(true, Ordering::Relaxed);
        let sent: u64 = workers.into_iter().map(|w| w.join().unwrap()).sum();
        let acks = count.load(Ordering::Relaxed);
        assert!(acks >= kill_at, "the burst ran: {acks} acknowledged");

        // Restart on the same database: every acknowledged document is there, as sent.
        let s = Server::start(&dir, &[]);
        let docs = stored_docs(&dir);
        let mut by_key: BTreeMap<String, Value> = BTreeMap::new();
        for d in docs {
            let k = d["sessionKey"].as_str().unwrap().to_string();
            assert!(by_key.insert(k.clone(), d).is_none(), "session {k} stored twice");
        }
        let acked_now = acked.lock().unwrap();
        let mut newer_unacked = 0;
        for (k, (rev, text)) in acked_now.iter() {
            let d = by_key.get(k).unwrap_or_else(|| panic!("acknowledged session {k} lost"));
            let stored = d["revision"].as_u64().unwrap();
            assert!(stored >= *rev, "{k}: acknowledged revision {rev}, stored {stored}");
            if stored == *rev {
                assert_eq!(d, &serde_json::from_str::<Value>(text).unwrap(), "{k}: the acknowledged document");
            } else {
                newer_unacked += 1; // written, but the kill came before the answer
            }
        }
        let c = rusqlite::Connection::open(dir.join("study.sqlite")).unwrap();
        let check: String = c.query_row("PRAGMA integrity_check", [], |r| r.get(0)).unwrap();
        assert_eq!(check, "ok");
        // It takes documents again after the restart.
        let d = doc("after", "S", &format!("key-after-{round}"), 1, vec![], false);
        assert_eq!(post(&agent(), &s.url("/api/results"), &d).status, 200);
        report.push(json!({"round": round, "sent": sent, "acknowledged": acks, "sessions_checked": acked_now.len(),
                           "stored_newer_than_acknowledged": newer_unacked}));
        drop(acked_now);
        drop(s);
    }
    let report = json!({"kill_rounds": report});
    eprintln!("kill -9 test: {report}");
    std::fs::write(Path::new(env!("CARGO_TARGET_TMPDIR")).join("server-kill.json"), report.to_string()).unwrap();
}

#[test]
fn the_status_page_counts_and_the_token_guards_the_data() {
    let dir = tmp("token");
    let s = Server::start_env(&dir, &[], &[("VTOOLS_TOKEN", TOKEN)]);
    let a = agent();
    let rows = filler("secret-pid-1", 2);
    assert_eq!(post(&a, &s.url("/api/results"), &doc("secret-pid-1", "S", "key-tttttttt", 2, rows, true)).status, 200);

    let admin = get(&a, &s.url("/admin"), None);
    assert_eq!(admin.status, 200);
    assert!(
        admin.body.contains("<th>participants</th><td>1</td>") && admin.body.contains("<th>placements</th><td>2</td>")
    );
    let open = get(&a, &s.url("/api/status"), None);
    let v: Value = serde_json::from_str(&open.body).unwrap();
    assert_eq!(
        (v["participants"].as_u64(), v["completed"].as_u64(), v["placements"].as_u64()),
        (Some(1), Some(1), Some(2))
    );
    assert!(v.get("list").is_none());
    for body in [&admin.body, &open.body] {
        assert!(!body.contains("secret-pid-1"), "no participant data without the token: {body}");
    }
    let with = get(&a, &s.url("/api/status"), Some(TOKEN));
    let v: Value = serde_json::from_str(&with.body).unwrap();
    assert_eq!(v["list"][0]["participant"], "secret-pid-1");
    assert_eq!(get(&a, &s.url("/api/status"), Some("wrong-token-0123456789")).status, 401);

    let csv = s.url("/api/export/placements.csv");
    let none = get(&a, &csv, None);
    assert_eq!((none.status, none.headers.get("www-authenticate").map(|s| s.as_str())), (401, Some("Bearer")));
    assert_eq!(get(&a, &csv, Some("wrong-token-0123456789")).status, 401);
    let ok = get(&a, &csv, Some(TOKEN));
    assert_eq!(ok.status, 200);
    assert!(ok.headers["content-type"].starts_with("text/csv"));
    assert_eq!(ok.body.lines().count(), 3, "header and two rows: {}", ok.body);
    assert!(ok.body.lines().nth(1).unwrap().starts_with("secret-pid-1,Basic,0,obj1,100.0,300.5,"));
    let filtered = get(&a, &s.url("/api/export/placements.csv?participant=nobody"), Some(TOKEN));
    assert_eq!(filtered.body.lines().count(), 1);
    let jsonl = get(&a, &s.url("/api/export/documents.jsonl"), Some(TOKEN));
    assert_eq!(serde_json::from_str::<Value>(jsonl.body.trim()).unwrap()["sessionKey"], "key-tttttttt");
    assert_eq!(get(&a, &s.url("/api/export/passwords.txt"), Some(TOKEN)).status, 404);
    drop(s);

    // Without a token the HTTP export is off altogether.
    let s = Server::start(&dir, &[]);
    let r = get(&a, &s.url("/api/export/placements.csv"), None);
    assert_eq!(r.status, 404);
    assert!(r.body.contains("export over HTTP is off"), "{}", r.body);
}

#[test]
fn the_log_has_one_line_per_request_and_no_participant_data() {
    let dir = tmp("log");
    let s = Server::start(&dir, &[]);
    let a = agent();
    assert_eq!(get(&a, &s.url("/?experiment=1&PROLIFIC_PID=pid-in-the-url&STUDY_ID=st"), None).status, 200);
    let d = doc("pid-in-the-body", "st", "key-llllllll", 1, filler("pid-in-the-body", 1), false);
    assert_eq!(post(&a, &s.url("/api/results"), &d).status, 200);
    assert_eq!(post(&a, &s.url("/api/results"), "{").status, 400);
    assert_eq!(get(&a, &s.url("/api/status"), None).status, 200);
    assert_eq!(get(&a, &s.url("/missing.png"), None).status, 404);
    let log = s.stop();
    let requests: Vec<&str> = log.lines().filter(|l| l.contains("Z GET ") || l.contains("Z POST ")).collect();
    assert_eq!(requests.len(), 5, "one line per request: {log}");
    for (line, want) in requests.iter().zip([
        "GET / 200",
        "POST /api/results 200",
        "POST /api/results 400",
        "GET /api/status 200",
        "GET /missing.png 404",
    ]) {
        assert!(line.contains(want), "{line} ~ {want}");
    }
    assert!(!log.contains("pid-in-the"), "no participant id in the log: {log}");
    assert!(log.contains("vtools serve: stopped"));
    // Stopped with SIGTERM after the answer: the document is there.
    assert_eq!(stored_docs(&dir).len(), 1);
}

#[test]
fn export_writes_the_published_schemas_that_replay_and_compare_read() {
    use vtools::simulate::{simulate, Action, Status};
    let dir = tmp("export");
    let s = Server::start(&dir, &[]);
    let a = agent();
    let level = vtools::catalog::load("Basic").unwrap();
    let cfg = vtools::PhysicsConfig::default();
    // Positions with all the digits a click on a scaled canvas gives; outcomes from the game.
    let placements = [
        ("obj2", 82.0, 416.0),
        ("obj1", 85.0, 252.0),
        ("obj3", 312.345678912345, 401.9876543210123),
        ("obj2", 90.5, 430.25),
    ];
    let rows_of = |pid: &str, study: &str| -> Vec<Value> {
        placements
            .iter()
            .enumerate()
            .map(|(i, (tool, x, y))| {
                let solved = simulate(&level, Some(&Action::new(*tool, *x, *y)), &cfg).status == Status::Solved;
                row(pid, study, "Basic", i as u32, tool, *x, *y, solved)
            })
            .collect()
    };
    let d1 = doc("p1", "S1", "key-p1-aaaa", 5, rows_of("p1", "S1"), true);
    let d2 = doc("p2", "S2", "key-p2-aaaa", 3, rows_of("p2", "S2"), false);
    for d in [&d1, &d2] {
        assert_eq!(post(&a, &s.url("/api/results"), d).status, 200);
    }
    let db = dir.join("study.sqlite");
    let out = dir.join("out");
    let (ok, _, err) = cli(&["export", "--db", db.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(out.join("placements.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace,RunEnd,StudyID,SessionID,Mode,Timestamp"
    );
    assert_eq!(csv.lines().count(), 1 + 2 * placements.len());
    assert!(csv.contains(",obj3,312.345678912345,401.9876543210123,"), "the digits as sent: {csv}");
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    assert_eq!(
        events.lines().next().unwrap(),
        "ID,Trial,TrialOrder,Event,Tool,Detail,Time,Timestamp,StudyID,SessionID,Mode"
    );
    assert_eq!(events.lines().count(), 1 + 5 + 3);
    let jsonl = std::fs::read_to_string(out.join("documents.jsonl")).unwrap();
    let docs: Vec<Value> = jsonl.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(docs, [serde_json::from_str::<Value>(&d1).unwrap(), serde_json::from_str(&d2).unwrap()]);
    let sessions = std::fs::read_to_string(out.join("sessions.csv")).unwrap();
    assert!(sessions
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("key-p1-aaaa,p1,S1,sess,2026-01-01T00:00:00.000Z,2026-01-01T00:20:00.000Z,5,4,5,1,"));

    // `vtools replay` reads the export unchanged and agrees with every outcome.
    let p = out.join("placements.csv");
    let (ok, stdout, err) = cli(&["replay", "--placements", p.to_str().unwrap(), "--json"]);
    assert!(ok, "{err}");
    let rep: Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!((rep["total"].as_u64(), rep["agree"].as_u64()), (Some(8), Some(8)), "{stdout}");
    // ... and `vtools compare` takes it as the human data.
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ssup_full.csv");
    let (ok, stdout, err) =
        cli(&["compare", "--humans", p.to_str().unwrap(), "--model", model.to_str().unwrap(), "--bootstrap", "0"]);
    assert!(ok, "{err}");
    assert!(stdout.lines().any(|l| l.starts_with("Basic ") && l.split_whitespace().nth(1) == Some("2")), "{stdout}");

    // Filters.
    let only = |flag: &str, value: &str| {
        let o = dir.join(format!("only-{value}"));
        let (ok, _, err) = cli(&["export", "--db", db.to_str().unwrap(), "--out", o.to_str().unwrap(), flag, value]);
        assert!(ok, "{err}");
        let text = std::fs::read_to_string(o.join("placements.csv")).unwrap();
        text.lines().skip(1).map(|l| l.split(',').next().unwrap().to_string()).collect::<Vec<_>>()
    };
    assert_eq!(only("--participant", "p1"), ["p1"; 4]);
    assert_eq!(only("--study", "S2"), ["p2"; 4]);
    assert!(only("--study", "S9").is_empty());
    assert_eq!(summary(&dir), "participants 2, sessions 2, completed 1, partial 1, placements 8, events 8");
    let (ok, stdout, _) = cli(&["export", "--db", db.to_str().unwrap(), "--summary", "--study", "S2"]);
    assert!(ok);
    assert_eq!(stdout.trim(), "participants 1, sessions 1, completed 0, partial 1, placements 4, events 3");

    // An online backup while the server runs is a database export reads the same way.
    let backup = dir.join("backup.sqlite");
    let (ok, _, err) = cli(&["export", "--db", db.to_str().unwrap(), "--backup", backup.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, stdout, _) = cli(&["export", "--db", backup.to_str().unwrap(), "--summary"]);
    assert!(ok);
    assert_eq!(stdout.trim(), "participants 2, sessions 2, completed 1, partial 1, placements 8, events 8");

    // Mistakes say what is wrong.
    let (ok, _, err) = cli(&["export", "--db", dir.join("nope.sqlite").to_str().unwrap(), "--summary"]);
    assert!(!ok && err.contains("nope.sqlite: no such database"), "{err}");
    let (ok, _, err) = cli(&["export", "--db", db.to_str().unwrap()]);
    assert!(!ok && err.contains("give --out DIR, --summary or --backup FILE"), "{err}");
    let not_db = dir.join("web/index.html");
    let (ok, _, err) = cli(&["export", "--db", not_db.to_str().unwrap(), "--summary"]);
    assert!(!ok && err.contains("index.html"), "{err}");
}

/// The load test: 200 sessions at once, 20 growing documents each (every fifth sent twice, as
/// a retry would), from 200 threads on 127.0.0.1. Asserts that nothing is lost or duplicated;
/// throughput and latency go to target/tmp/server-load.json (a benchmark, not a timed test).
#[test]
fn load_200_concurrent_sessions_of_20_posts_lose_and_duplicate_nothing() {
    const SESSIONS: usize = 200;
    const POSTS: u64 = 20;
    let dir = tmp("load");
    let s = Server::start(&dir, &[]);
    let url = s.url("/api/results");
    let start = Arc::new(std::sync::Barrier::new(SESSIONS + 1));
    let threads: Vec<_> = (0..SESSIONS)
        .map(|t| {
            let (url, start) = (url.clone(), start.clone());
            std::thread::spawn(move || {
                let a = agent();
                let pid = format!("load-{t}");
                let key = format!("key-load-{t:04}");
                let docs: Vec<String> = (1..=POSTS)
                    .map(|rev| doc(&pid, "S", &key, rev, filler(&pid, rev as usize), rev == POSTS))
                    .collect();
                let mut lat = Vec::new();
                let mut actions = Vec::new();
                start.wait();
                for (i, d) in docs.iter().enumerate() {
                    let copies = if i % 5 == 4 { 2 } else { 1 };
                    for _ in 0..copies {
                        let t0 = Instant::now();
                        let r = post(&a, &url, d);
                        lat.push(t0.elapsed().as_secs_f64() * 1e3);
                        assert_eq!(r.status, 200, "{}", r.body);
                        actions.push(
                            serde_json::from_str::<Value>(&r.body).unwrap()["action"].as_str().unwrap().to_string(),
                        );
                    }
                }
                (lat, actions)
            })
        })
        .collect();
    start.wait();
    let t0 = Instant::now();
    let results: Vec<_> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    let secs = t0.elapsed().as_secs_f64();
    let mut lat: Vec<f64> = results.iter().flat_map(|r| r.0.iter().copied()).collect();
    let count = |a: &str| results.iter().flat_map(|r| r.1.iter()).filter(|x| *x == a).count();
    let (inserted, replaced, duplicate) = (count("inserted"), count("replaced"), count("duplicate"));
    assert_eq!((inserted, replaced, duplicate), (SESSIONS, SESSIONS * 19, SESSIONS * 4));

    let docs = stored_docs(&dir);
    assert_eq!(docs.len(), SESSIONS, "one row per session");
    let keys: std::collections::BTreeSet<_> =
        docs.iter().map(|d| d["sessionKey"].as_str().unwrap().to_string()).collect();
    assert_eq!(keys.len(), SESSIONS);
    assert!(docs.iter().all(|d| d["revision"] == POSTS && d["rows"].as_array().unwrap().len() == POSTS as usize));
    assert_eq!(
        summary(&dir),
        format!(
            "participants {SESSIONS}, sessions {SESSIONS}, completed {SESSIONS}, partial 0, placements {}, events {}",
            SESSIONS * POSTS as usize,
            SESSIONS * POSTS as usize
        )
    );

    lat.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let pct = |p: f64| lat[((p / 100.0 * lat.len() as f64).ceil() as usize).clamp(1, lat.len()) - 1];
    let report = json!({
        "sessions": SESSIONS, "posts": lat.len(), "seconds": secs, "posts_per_s": lat.len() as f64 / secs,
        "latency_ms": {"p50": pct(50.0), "p90": pct(90.0), "p99": pct(99.0), "max": pct(100.0)},
        "lost": 0, "duplicated": 0,
    });
    eprintln!("server load: {report}");
    std::fs::write(Path::new(env!("CARGO_TARGET_TMPDIR")).join("server-load.json"), report.to_string()).unwrap();
}
