//! `vtools serve`: hosts a study. Serves the built pages (`web/`), the experiment's settings
//! at `/experiment.json`, and stores every results document the page POSTs to
//! [`RESULTS_PATH`] in SQLite ([`crate::store`]). Every response names that endpoint in the
//! [`RESULTS_HEADER`] header, which is how the experiment page knows to send its data here
//! (after each level and at the end) when the settings give no `resultsUrl`.
//!
//! Also: `/admin` and `/api/status` (counts only; with the bearer token also the list of
//! sessions), `/api/export/{placements.csv,events.csv,documents.jsonl,sessions.csv}` (only with
//! the token). One log line per request on stderr: time, method, path (never the query, which
//! carries participant ids), status, size, duration.

use crate::export::{self, Kind};
use crate::results;
use crate::store::{Entry, Filter, Store, StoreError, Stored};
use axum::body::{Bytes, HttpBody as _};
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Path as UrlPath, Query, Request, State};
use axum::http::{header, HeaderMap, HeaderName, HeaderValue, StatusCode, Uri};
use axum::middleware::{self, Next};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime};
use tokio::sync::{mpsc, oneshot};
use tower_http::services::ServeDir;

/// Where the page POSTs its documents.
pub const RESULTS_PATH: &str = "/api/results";
/// [`RESULTS_PATH`] relative to the pages (so a proxy may serve them under a prefix).
const RESULTS_RELATIVE: &str = "api/results";
/// The response header that announces [`RESULTS_PATH`] to the page.
pub const RESULTS_HEADER: &str = "vtools-results";
/// The pages' Content-Security-Policy (as in web/jspsych-example.html); `{connect}` is
/// `'self'` and the origin of a `resultsUrl` in the settings.
const CSP: &str = "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; style-src 'self' 'unsafe-inline'; \
img-src 'self' data:; font-src 'self' data:; connect-src {connect}; object-src 'none'; base-uri 'self'; \
form-action 'self'";
/// Documents written in one transaction at most (one WAL sync for all of them).
const BATCH_DOCS: usize = 256;
const BATCH_BYTES: usize = 32 << 20;

pub struct Options {
    /// The built pages (index.html, pkg/vtools.js, ...).
    pub dir: PathBuf,
    pub db: PathBuf,
    pub addr: String,
    /// The experiment settings served as /experiment.json (default: DIR/experiment.json).
    pub config: Option<PathBuf>,
    /// Bearer token for the HTTP export and the session list; None: those are off.
    pub token: Option<String>,
    /// Largest accepted document (bytes).
    pub max_body: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("{path} is missing: build the pages first (`bash web/build.sh`), or give --dir")]
    MissingPage { path: String },
    #[error("{path}: {message}")]
    Config { path: String, message: String },
    #[error("the database {db} is inside {dir}, which is served to anyone: put it elsewhere")]
    DbServed { db: String, dir: String },
    #[error("VTOOLS_TOKEN must be at least 16 characters (it guards the participants' data)")]
    WeakToken,
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: String, source: std::io::Error },
    #[error("server: {0}")]
    Io(#[from] std::io::Error),
}

struct Job {
    entry: Entry,
    reply: oneshot::Sender<Result<Stored, StoreError>>,
}

struct App {
    writer: mpsc::Sender<Job>,
    reader: Mutex<Store>,
    token: Option<[u8; 32]>,
    config: Bytes,
    csp: HeaderValue,
    max_body: usize,
}

fn digest(s: &str) -> [u8; 32] {
    Sha256::digest(s.as_bytes()).into()
}

/// The experiment settings: must be a JSON object (the page checks the rest); returns the
/// text and the origin of its `resultsUrl`, if it names another server.
fn read_config(path: &Path) -> Result<(Bytes, Option<String>), ServerError> {
    let name = path.display().to_string();
    let err = |message: String| ServerError::Config { path: name.clone(), message };
    let text = std::fs::read(path).map_err(|e| err(format!("cannot read it: {e}")))?;
    let v: serde_json::Value = serde_json::from_slice(&text).map_err(|e| err(format!("not valid JSON: {e}")))?;
    let obj = v.as_object().ok_or_else(|| err("expected a JSON object (see README, Experiment mode)".into()))?;
    let origin = match obj.get("resultsUrl") {
        Some(serde_json::Value::String(u)) => {
            eprintln!(
                "vtools serve: note: {name} sets resultsUrl {u}: the page sends its results there, not to this server"
            );
            u.parse::<Uri>().ok().and_then(|u| Some(format!("{}://{}", u.scheme_str()?, u.authority()?)))
        }
        _ => None,
    };
    Ok((Bytes::from(text), origin))
}

/// Runs the server until Ctrl-C or SIGTERM. Prints `listening on http://ADDR/` on stdout once
/// the socket is bound (`--addr 127.0.0.1:0` picks a free port).
pub fn run(opts: Options) -> Result<(), ServerError> {
    for page in ["index.html", "pkg/vtools.js"] {
        let p = opts.dir.join(page);
        if !p.is_file() {
            return Err(ServerError::MissingPage { path: p.display().to_string() });
        }
    }
    // The pages' directory is public: a database in it could be downloaded.
    let parent = match opts.db.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let (Ok(d), Ok(p)) = (opts.dir.canonicalize(), parent.canonicalize()) {
        if p.starts_with(&d) {
            return Err(ServerError::DbServed {
                db: opts.db.display().to_string(),
                dir: opts.dir.display().to_string(),
            });
        }
    }
    let config_path = opts.config.clone().unwrap_or_else(|| opts.dir.join("experiment.json"));
    let (config, results_origin) = read_config(&config_path)?;
    let token = match &opts.token {
        Some(t) if t.chars().count() < 16 => return Err(ServerError::WeakToken),
        Some(t) => Some(digest(t)),
        None => None,
    };
    let store = Store::open(&opts.db)?;
    let reader = Store::open_existing(&opts.db)?;
    let connect = match results_origin {
        Some(o) => format!("'self' {o}"),
        None => "'self'".to_string(),
    };
    let csp = HeaderValue::from_str(&CSP.replace("{connect}", &connect)).map_err(|_| ServerError::Config {
        path: config_path.display().to_string(),
        message: "bad resultsUrl".into(),
    })?;

    let (tx, rx) = mpsc::channel::<Job>(1024);
    let writer = std::thread::Builder::new().name("vtools-db-writer".into()).spawn(move || write_loop(store, rx))?;
    let app = Arc::new(App { writer: tx, reader: Mutex::new(reader), token, config, csp, max_body: opts.max_body });

    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let served = rt.block_on(async {
        let listener = tokio::net::TcpListener::bind(&opts.addr)
            .await
            .map_err(|source| ServerError::Bind { addr: opts.addr.clone(), source })?;
        let local = listener.local_addr()?;
        println!("listening on http://{local}/");
        eprintln!(
            "vtools serve: pages from {}, settings {}, results in {} (SQLite, WAL); the study: http://{local}/?experiment=1; \
             status: http://{local}/admin; HTTP export {}",
            opts.dir.display(),
            config_path.display(),
            opts.db.display(),
            if app.token.is_some() { "on (bearer token)" } else { "off (no VTOOLS_TOKEN)" }
        );
        axum::serve(listener, router(app, &opts.dir)).with_graceful_shutdown(shutdown()).await?;
        Ok::<(), ServerError>(())
    });
    drop(rt);
    // The router (and with it the channel's sender) is gone: the writer finishes its batch,
    // closes the database, and ends.
    let _ = writer.join();
    eprintln!("vtools serve: stopped");
    served
}

async fn shutdown() {
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term => {}
    }
}

/// The one writer: takes what has queued up (group commit), stores it in one transaction,
/// then answers every request of the batch. A POST is answered only after its commit.
fn write_loop(mut store: Store, mut rx: mpsc::Receiver<Job>) {
    while let Some(first) = rx.blocking_recv() {
        let mut bytes = first.entry.text.len();
        let mut jobs = vec![first];
        while jobs.len() < BATCH_DOCS && bytes < BATCH_BYTES {
            match rx.try_recv() {
                Ok(j) => {
                    bytes += j.entry.text.len();
                    jobs.push(j);
                }
                Err(_) => break,
            }
        }
        let (entries, replies): (Vec<_>, Vec<_>) = jobs.into_iter().map(|j| (j.entry, j.reply)).unzip();
        for (reply, r) in replies.into_iter().zip(store.put_batch(&entries)) {
            let _ = reply.send(r); // the client may have gone; its document is stored anyway
        }
    }
}

fn router(app: Arc<App>, dir: &Path) -> Router {
    let max_body = app.max_body;
    Router::new()
        .route(RESULTS_PATH, post(post_results))
        .route("/api/status", get(status))
        .route("/api/export/{file}", get(export_file))
        .route("/admin", get(admin))
        .route("/experiment.json", get(experiment_json))
        .fallback_service(ServeDir::new(dir))
        .layer(DefaultBodyLimit::max(max_body))
        .layer(middleware::from_fn_with_state(app.clone(), around))
        .with_state(app)
}

/// Security headers, the results header and the request log line, for every response.
async fn around(State(app): State<Arc<App>>, req: Request, next: Next) -> Response {
    let start = Instant::now();
    let method = req.method().clone();
    let path: String = req.uri().path().chars().take(200).collect();
    let mut res = next.run(req).await;
    let h = res.headers_mut();
    h.insert(header::CONTENT_SECURITY_POLICY, app.csp.clone());
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    // Page URLs carry participant ids (PROLIFIC_PID): never send them on.
    h.insert(header::REFERRER_POLICY, HeaderValue::from_static("no-referrer"));
    h.insert(HeaderName::from_static(RESULTS_HEADER), HeaderValue::from_static(RESULTS_RELATIVE));
    // Revalidate, so a changed page reaches the next participant.
    h.entry(header::CACHE_CONTROL).or_insert(HeaderValue::from_static("no-cache"));
    let size = res.body().size_hint().exact().map_or("-".to_string(), |n| n.to_string());
    eprintln!(
        "{} {method} {path} {} {size} {:.1}ms",
        humantime::format_rfc3339_millis(SystemTime::now()),
        res.status().as_u16(),
        start.elapsed().as_secs_f64() * 1e3
    );
    res
}

fn error(status: StatusCode, message: impl Into<String>) -> Response {
    let mut r = (status, Json(serde_json::json!({ "error": message.into() }))).into_response();
    r.headers_mut().insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

async fn post_results(State(app): State<Arc<App>>, body: Result<Bytes, BytesRejection>) -> Response {
    let body = match body {
        Ok(b) => b,
        Err(rej) if rej.status() == StatusCode::PAYLOAD_TOO_LARGE => {
            return error(
                StatusCode::PAYLOAD_TOO_LARGE,
                format!("the document is larger than this server's limit of {} bytes (--max-body-kib)", app.max_body),
            )
        }
        Err(rej) => return error(rej.status(), format!("the body could not be read: {}", rej.body_text())),
    };
    let Ok(text) = std::str::from_utf8(&body) else {
        return error(StatusCode::BAD_REQUEST, results::DocError::NotUtf8.to_string());
    };
    let entry = match results::parse(text) {
        Ok(doc) => Entry::new(&doc),
        Err(e) => return error(StatusCode::BAD_REQUEST, e.to_string()),
    };
    let (reply, answer) = oneshot::channel();
    if app.writer.send(Job { entry, reply }).await.is_err() {
        return error(StatusCode::SERVICE_UNAVAILABLE, "the database writer has stopped");
    }
    match answer.await {
        Ok(Ok(stored)) => {
            let mut r = Json(stored).into_response();
            r.headers_mut().insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
            r
        }
        // The stored participant is not told to the poster.
        Ok(Err(StoreError::Conflict { key, .. })) => {
            error(StatusCode::CONFLICT, format!("sessionKey {key} belongs to another participant's session"))
        }
        Ok(Err(e)) => {
            eprintln!("vtools serve: storing a document failed: {e}");
            error(StatusCode::INTERNAL_SERVER_ERROR, "the document could not be stored; please try again")
        }
        Err(_) => error(StatusCode::SERVICE_UNAVAILABLE, "the database writer has stopped"),
    }
}

async fn experiment_json(State(app): State<Arc<App>>) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], app.config.clone()).into_response()
}

/// None: no token was given; Some(Ok): the right one; Some(Err): a response refusing it.
fn check_token(app: &App, headers: &HeaderMap) -> Option<Result<(), Response>> {
    let given = headers.get(header::AUTHORIZATION)?;
    let Some(expected) = app.token else {
        return Some(Err(error(StatusCode::NOT_FOUND, "this server has no token (start it with VTOOLS_TOKEN set)")));
    };
    let given = given.to_str().ok().and_then(|v| v.strip_prefix("Bearer ")).map(digest);
    // Compared as digests, so the comparison's time says nothing about the token.
    if given == Some(expected) {
        Some(Ok(()))
    } else {
        let mut r = error(StatusCode::UNAUTHORIZED, "wrong token");
        r.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        Some(Err(r))
    }
}

async fn blocking<T: Send + 'static>(
    app: &Arc<App>,
    f: impl FnOnce(&Store) -> Result<T, String> + Send + 'static,
) -> Result<T, Response> {
    let app = app.clone();
    tokio::task::spawn_blocking(move || {
        let store = app.reader.lock().unwrap_or_else(|p| p.into_inner());
        f(&store)
    })
    .await
    .map_err(|e| e.to_string())
    .and_then(|r| r)
    .map_err(|e| {
        eprintln!("vtools serve: reading the database failed: {e}");
        error(StatusCode::INTERNAL_SERVER_ERROR, "the database could not be read")
    })
}

async fn status(State(app): State<Arc<App>>, headers: HeaderMap) -> Response {
    let with_list = match check_token(&app, &headers) {
        None => false,
        Some(Ok(())) => true,
        Some(Err(r)) => return r,
    };
    let r = blocking(&app, move |s| {
        let all = Filter::default();
        let mut v = serde_json::to_value(s.summary(&all).map_err(|e| e.to_string())?).map_err(|e| e.to_string())?;
        if with_list {
            let mut list = Vec::new();
            s.sessions(&all, |x| {
                list.push(x);
                Ok::<(), String>(())
            })
            .map_err(|e| e.to_string())??;
            v["list"] = serde_json::to_value(list).map_err(|e| e.to_string())?;
        }
        Ok(v)
    })
    .await;
    match r {
        Ok(v) => {
            let mut r = Json(v).into_response();
            r.headers_mut().insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
            r
        }
        Err(r) => r,
    }
}

async fn admin(State(app): State<Arc<App>>) -> Response {
    let r = blocking(&app, |s| s.summary(&Filter::default()).map_err(|e| e.to_string())).await;
    let s = match r {
        Ok(s) => s,
        Err(r) => return r,
    };
    let row = |k: &str, v: String| format!("<tr><th>{k}</th><td>{v}</td></tr>");
    let page = format!(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>vtools serve: status</title>\
         <style>body{{font:15px system-ui,sans-serif;margin:2em}}th{{text-align:left;padding-right:2em}}</style></head>\
         <body><h1>Study status</h1><table>{}{}{}{}{}{}{}{}</table>\
         <p>Counts only. The data: <code>vtools export --db DB --out DIR</code> on this machine, or \
         <code>/api/export/placements.csv</code> with the bearer token.</p></body></html>",
        row("participants", s.participants.to_string()),
        row("sessions", s.sessions.to_string()),
        row("completed", s.completed.to_string()),
        row("partial", s.partial.to_string()),
        row("placements", s.placements.to_string()),
        row("events", s.events.to_string()),
        row("replaced documents", s.replacements.to_string()),
        row("last received (UTC)", s.last_received.unwrap_or_else(|| "-".into())),
    );
    let mut r = Html(page).into_response();
    r.headers_mut().insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

#[derive(serde::Deserialize)]
struct ExportQuery {
    participant: Option<String>,
    study: Option<String>,
}

async fn export_file(
    State(app): State<Arc<App>>,
    UrlPath(file): UrlPath<String>,
    Query(q): Query<ExportQuery>,
    headers: HeaderMap,
) -> Response {
    match check_token(&app, &headers) {
        Some(Ok(())) => {}
        Some(Err(r)) => return r,
        None if app.token.is_none() => {
            return error(StatusCode::NOT_FOUND, "export over HTTP is off (start vtools serve with VTOOLS_TOKEN set)")
        }
        None => {
            let mut r = error(StatusCode::UNAUTHORIZED, "this needs the bearer token (Authorization: Bearer ...)");
            r.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            return r;
        }
    }
    let Some(kind) = Kind::from_file_name(&file) else {
        let names: Vec<_> = Kind::ALL.iter().map(|k| k.file_name()).collect();
        return error(StatusCode::NOT_FOUND, format!("no export '{file}' (there are {})", names.join(", ")));
    };
    let filter = Filter { participant: q.participant, study: q.study };
    let r = blocking(&app, move |s| {
        let mut buf = Vec::new();
        export::write(s, &filter, kind, &mut buf).map_err(|e| e.to_string())?;
        Ok(buf)
    })
    .await;
    match r {
        Ok(buf) => (
            [
                (header::CONTENT_TYPE, kind.content_type().to_string()),
                (header::CONTENT_DISPOSITION, format!("attachment; filename=\"{}\"", kind.file_name())),
                (header::CACHE_CONTROL, "no-store".to_string()),
            ],
            buf,
        )
            .into_response(),
        Err(r) => r,
    }
}
