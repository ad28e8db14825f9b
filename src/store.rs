//! The study database of `vtools serve` (SQLite, one file): one row per session in `sessions`
//! (its latest document, as received), and in `history` every insert, replacement and late
//! older copy. WAL journal with `synchronous = FULL`, so a document is on disk when its
//! transaction commits, and the server acknowledges a POST only after that.

use crate::results::Document;
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, TransactionBehavior};
use serde::Serialize;
use std::path::Path;
use std::time::Duration;

/// Bumped when the tables change; a database of a newer version is refused.
const SCHEMA_VERSION: i64 = 1;

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS sessions (
  session_key    TEXT PRIMARY KEY,
  participant    TEXT NOT NULL,
  study_id       TEXT,
  session_id     TEXT,
  started_at     TEXT,
  finished_at    TEXT,
  revision       INTEGER NOT NULL,
  n_rows         INTEGER NOT NULL,
  n_events       INTEGER NOT NULL,
  sha256         TEXT NOT NULL,
  bytes          INTEGER NOT NULL,
  posts          INTEGER NOT NULL,
  first_received TEXT NOT NULL,
  last_received  TEXT NOT NULL,
  doc            TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS sessions_participant ON sessions (participant);
CREATE INDEX IF NOT EXISTS sessions_study ON sessions (study_id);
CREATE TABLE IF NOT EXISTS history (
  id          INTEGER PRIMARY KEY,
  session_key TEXT NOT NULL,
  received    TEXT NOT NULL,
  action      TEXT NOT NULL,
  revision    INTEGER NOT NULL,
  n_rows      INTEGER NOT NULL,
  n_events    INTEGER NOT NULL,
  sha256      TEXT NOT NULL,
  bytes       INTEGER NOT NULL
);
CREATE INDEX IF NOT EXISTS history_key ON history (session_key);
";

const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Sqlite { path: String, source: rusqlite::Error },
    #[error("{path}: no such database (start `vtools serve --db {path}` first)")]
    Missing { path: String },
    #[error("{path}: not a vtools study database (no sessions table)")]
    NotAStudy { path: String },
    #[error("{path}: made by a newer vtools (schema {found}, this one knows {SCHEMA_VERSION})")]
    NewerSchema { path: String, found: i64 },
    #[error("session {key} belongs to participant '{stored}', not '{incoming}'")]
    Conflict { key: String, stored: String, incoming: String },
}

/// What a POST did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Action {
    /// The session's first document.
    Inserted,
    /// A newer document replaced the stored one (recorded in `history`).
    Replaced,
    /// The same document again (a retry): nothing changes but the post count.
    Duplicate,
    /// An older document than the stored one (a late retry): kept out, recorded in `history`.
    Stale,
}

/// A document ready to store: what the tables index, and its text.
#[derive(Debug, Clone)]
pub struct Entry {
    pub key: String,
    pub participant: String,
    pub study_id: Option<String>,
    pub session_id: Option<String>,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub rank: u64,
    pub n_rows: usize,
    pub n_events: usize,
    pub sha256: String,
    pub text: String,
}

impl Entry {
    pub fn new(doc: &Document) -> Entry {
        Entry {
            key: doc.key.clone(),
            participant: doc.participant.clone(),
            study_id: doc.study_id.clone(),
            session_id: doc.session_id.clone(),
            started_at: doc.started_at.clone(),
            finished_at: doc.finished_at.clone(),
            rank: doc.rank(),
            n_rows: doc.rows.len(),
            n_events: doc.events.len(),
            sha256: doc.sha256(),
            text: doc.text.to_string(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stored {
    pub action: Action,
    #[serde(rename = "sessionKey")]
    pub key: String,
    /// The revision now stored for the session.
    pub revision: u64,
}

/// Which sessions an export or a summary covers.
#[derive(Debug, Clone, Default)]
pub struct Filter {
    pub participant: Option<String>,
    pub study: Option<String>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Summary {
    pub participants: u64,
    pub sessions: u64,
    /// Sessions with `finishedAt`.
    pub completed: u64,
    pub partial: u64,
    pub placements: u64,
    pub events: u64,
    /// Documents that replaced an older one of their session.
    pub replacements: u64,
    #[serde(rename = "lastReceived")]
    pub last_received: Option<String>,
}

/// One stored session, as exports and the status list read it.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Session {
    pub session_key: String,
    pub participant: String,
    pub study_id: Option<String>,
    pub session_id: Option<String>,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub revision: u64,
    pub rows: u64,
    pub events: u64,
    pub posts: u64,
    pub first_received: String,
    pub last_received: String,
    #[serde(skip)]
    pub doc: String,
}

pub struct Store {
    conn: Connection,
    path: String,
}

impl Store {
    /// Opens (creating if needed) the database the server writes.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let name = path.display().to_string();
        let conn = Connection::open(path).map_err(|source| StoreError::Sqlite { path: name.clone(), source })?;
        let s = Store { conn, path: name };
        s.configure()?;
        s.check_version()?;
        s.sql(|c| {
            c.execute_batch(SCHEMA)?;
            c.pragma_update(None, "user_version", SCHEMA_VERSION)
        })?;
        Ok(s)
    }

    /// Opens an existing study database without creating or changing its tables (exports,
    /// also while the server runs).
    pub fn open_existing(path: &Path) -> Result<Store, StoreError> {
        let name = path.display().to_string();
        if !path.is_file() {
            return Err(StoreError::Missing { path: name });
        }
        // Read-write without CREATE: a reader of a WAL database may need to write its -shm.
        let flags = OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(path, flags)
            .map_err(|source| StoreError::Sqlite { path: name.clone(), source })?;
        let s = Store { conn, path: name };
        s.configure()?;
        s.check_version()?;
        let has: Option<String> = s.sql(|c| {
            c.query_row("SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'sessions'", [], |r| r.get(0))
                .optional()
        })?;
        if has.is_none() {
            return Err(StoreError::NotAStudy { path: s.path });
        }
        Ok(s)
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    fn sql<T>(&self, f: impl FnOnce(&Connection) -> rusqlite::Result<T>) -> Result<T, StoreError> {
        f(&self.conn).map_err(|source| StoreError::Sqlite { path: self.path.clone(), source })
    }

    fn configure(&self) -> Result<(), StoreError> {
        self.sql(|c| {
            c.busy_timeout(Duration::from_secs(10))?;
            // WAL: readers (exports, the status page) never block the writer. FULL: the WAL is
            // synced at every commit, so an acknowledged document survives a crash of the
            // machine, not only of the server.
            let mode: String = c.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
            if !mode.eq_ignore_ascii_case("wal") {
                return Err(rusqlite::Error::InvalidParameterName(format!("journal_mode WAL refused ({mode})")));
            }
            c.pragma_update(None, "synchronous", "FULL")
        })
    }

    fn check_version(&self) -> Result<(), StoreError> {
        let v: i64 = self.sql(|c| c.query_row("PRAGMA user_version", [], |r| r.get(0)))?;
        if v > SCHEMA_VERSION {
            return Err(StoreError::NewerSchema { path: self.path.clone(), found: v });
        }
        Ok(())
    }

    /// Stores one document in its own transaction.
    pub fn put(&mut self, e: &Entry) -> Result<Stored, StoreError> {
        self.put_batch(std::slice::from_ref(e)).pop().expect("one result per entry")
    }

    /// Stores several documents in one transaction (one sync of the WAL for all), each in its
    /// own savepoint, so one refused document leaves the others. If the commit fails, every
    /// document of the batch fails.
    pub fn put_batch(&mut self, entries: &[Entry]) -> Vec<Result<Stored, StoreError>> {
        let path = self.path.clone();
        let sqlite = |source| StoreError::Sqlite { path: path.clone(), source };
        let mut tx = match self.conn.transaction_with_behavior(TransactionBehavior::Immediate) {
            Ok(tx) => tx,
            Err(e) => return entries.iter().map(|_| Err(sqlite(e.clone_lossy()))).collect(),
        };
        let mut out = Vec::with_capacity(entries.len());
        for e in entries {
            let r = tx.savepoint().map_err(sqlite).and_then(|sp| {
                let r = apply(&sp, e).map_err(|err| match err {
                    Applied::Sqlite(source) => sqlite(source),
                    Applied::Conflict(stored) => {
                        StoreError::Conflict { key: e.key.clone(), stored, incoming: e.participant.clone() }
                    }
                });
                match r {
                    Ok(s) => sp.commit().map(|_| s).map_err(sqlite),
                    Err(err) => Err(err), // the savepoint rolls back on drop
                }
            });
            out.push(r);
        }
        match tx.commit() {
            Ok(()) => out,
            Err(e) => out.into_iter().map(|_| Err(sqlite(e.clone_lossy()))).collect(),
        }
    }

    pub fn summary(&self, f: &Filter) -> Result<Summary, StoreError> {
        self.sql(|c| {
            let (w, p) = where_clause(f);
            let mut s = c.query_row(
                &format!(
                    "SELECT COUNT(DISTINCT participant), COUNT(*), COALESCE(SUM(finished_at IS NOT NULL), 0), \
                     COALESCE(SUM(n_rows), 0), COALESCE(SUM(n_events), 0), MAX(last_received) FROM sessions{w}"
                ),
                rusqlite::params_from_iter(p.iter()),
                |r| {
                    Ok(Summary {
                        participants: r.get(0)?,
                        sessions: r.get(1)?,
                        completed: r.get(2)?,
                        partial: 0,
                        placements: r.get(3)?,
                        events: r.get(4)?,
                        replacements: 0,
                        last_received: r.get(5)?,
                    })
                },
            )?;
            s.partial = s.sessions - s.completed;
            s.replacements = c.query_row(
                &format!(
                    "SELECT COUNT(*) FROM history WHERE action = 'replaced' AND session_key IN \
                     (SELECT session_key FROM sessions{w})"
                ),
                rusqlite::params_from_iter(p.iter()),
                |r| r.get(0),
            )?;
            Ok(s)
        })
    }

    /// Calls `each` for every session of the filter, in the order they first arrived.
    pub fn sessions<E>(
        &self,
        f: &Filter,
        mut each: impl FnMut(Session) -> Result<(), E>,
    ) -> Result<Result<(), E>, StoreError> {
        self.sql(|c| {
            let (w, p) = where_clause(f);
            let mut st = c.prepare(&format!(
                "SELECT session_key, participant, study_id, session_id, started_at, finished_at, revision, n_rows, \
                 n_events, posts, first_received, last_received, doc FROM sessions{w} ORDER BY rowid"
            ))?;
            let mut rows = st.query(rusqlite::params_from_iter(p.iter()))?;
            while let Some(r) = rows.next()? {
                let s = Session {
                    session_key: r.get(0)?,
                    participant: r.get(1)?,
                    study_id: r.get(2)?,
                    session_id: r.get(3)?,
                    started_at: r.get(4)?,
                    finished_at: r.get(5)?,
                    revision: r.get(6)?,
                    rows: r.get(7)?,
                    events: r.get(8)?,
                    posts: r.get(9)?,
                    first_received: r.get(10)?,
                    last_received: r.get(11)?,
                    doc: r.get(12)?,
                };
                if let Err(e) = each(s) {
                    return Ok(Err(e));
                }
            }
            Ok(Ok(()))
        })
    }

    /// A consistent copy of the database while the server keeps writing (SQLite's online
    /// backup).
    pub fn backup(&self, to: &Path) -> Result<(), StoreError> {
        let name = to.display().to_string();
        let mut dst = Connection::open(to).map_err(|source| StoreError::Sqlite { path: name.clone(), source })?;
        let b = rusqlite::backup::Backup::new(&self.conn, &mut dst)
            .map_err(|source| StoreError::Sqlite { path: name.clone(), source })?;
        b.run_to_completion(256, Duration::from_millis(5), None)
            .map_err(|source| StoreError::Sqlite { path: name, source })
    }
}

fn where_clause(f: &Filter) -> (String, Vec<String>) {
    let mut conds = Vec::new();
    let mut p = Vec::new();
    if let Some(x) = &f.participant {
        conds.push("participant = ?");
        p.push(x.clone());
    }
    if let Some(x) = &f.study {
        conds.push("study_id = ?");
        p.push(x.clone());
    }
    if conds.is_empty() {
        (String::new(), p)
    } else {
        (format!(" WHERE {}", conds.join(" AND ")), p)
    }
}

enum Applied {
    Sqlite(rusqlite::Error),
    Conflict(String),
}

impl From<rusqlite::Error> for Applied {
    fn from(e: rusqlite::Error) -> Applied {
        Applied::Sqlite(e)
    }
}

/// One more POST of a stored session that leaves its document as it is (a duplicate or a stale copy).
fn count_post(c: &Connection, key: &str) -> rusqlite::Result<()> {
    c.prepare_cached(&format!("UPDATE sessions SET posts = posts + 1, last_received = {NOW} WHERE session_key = ?1"))?
        .execute([key])?;
    Ok(())
}

fn record(c: &Connection, e: &Entry, action: Action) -> rusqlite::Result<()> {
    let action = match action {
        Action::Inserted => "inserted",
        Action::Replaced => "replaced",
        Action::Duplicate => "duplicate",
        Action::Stale => "stale",
    };
    c.prepare_cached(&format!(
        "INSERT INTO history (session_key, received, action, revision, n_rows, n_events, sha256, bytes) \
         VALUES (?1, {NOW}, ?2, ?3, ?4, ?5, ?6, ?7)"
    ))?
    .execute(params![e.key, action, e.rank, e.n_rows, e.n_events, e.sha256, e.text.len()])?;
    Ok(())
}

fn apply(c: &Connection, e: &Entry) -> Result<Stored, Applied> {
    let stored: Option<(String, u64, String)> = c
        .prepare_cached("SELECT participant, revision, sha256 FROM sessions WHERE session_key = ?1")?
        .query_row([&e.key], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .optional()?;
    let done = |action, revision| Ok(Stored { action, key: e.key.clone(), revision });
    let Some((participant, revision, sha)) = stored else {
        write_session(c, e)?;
        record(c, e, Action::Inserted)?;
        return done(Action::Inserted, e.rank);
    };
    if participant != e.participant {
        return Err(Applied::Conflict(participant));
    }
    if sha == e.sha256 {
        count_post(c, &e.key)?;
        return done(Action::Duplicate, revision);
    }
    // Equal rank, other content (a client without revisions): the later one wins.
    if e.rank < revision {
        count_post(c, &e.key)?;
        record(c, e, Action::Stale)?;
        return done(Action::Stale, revision);
    }
    write_session(c, e)?;
    record(c, e, Action::Replaced)?;
    done(Action::Replaced, e.rank)
}

/// Writes `e` as its session's stored copy: a new row (its first POST), or the newer copy of
/// an existing one (participant and first_received kept, one more POST counted).
fn write_session(c: &Connection, e: &Entry) -> rusqlite::Result<()> {
    c.prepare_cached(&format!(
        "INSERT INTO sessions (session_key, participant, study_id, session_id, started_at, finished_at, revision, \
         n_rows, n_events, sha256, bytes, posts, first_received, last_received, doc) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, 1, {NOW}, {NOW}, ?12) \
         ON CONFLICT (session_key) DO UPDATE SET study_id = excluded.study_id, session_id = excluded.session_id, \
         started_at = excluded.started_at, finished_at = excluded.finished_at, revision = excluded.revision, \
         n_rows = excluded.n_rows, n_events = excluded.n_events, sha256 = excluded.sha256, bytes = excluded.bytes, \
         posts = posts + 1, last_received = excluded.last_received, doc = excluded.doc"
    ))?
    .execute(params![
        e.key,
        e.participant,
        e.study_id,
        e.session_id,
        e.started_at,
        e.finished_at,
        e.rank,
        e.n_rows,
        e.n_events,
        e.sha256,
        e.text.len(),
        e.text
    ])?;
    Ok(())
}

/// rusqlite's error is not Clone; a batch reports one failure to every document in it.
trait CloneLossy {
    fn clone_lossy(&self) -> rusqlite::Error;
}

impl CloneLossy for rusqlite::Error {
    fn clone_lossy(&self) -> rusqlite::Error {
        match self {
            rusqlite::Error::SqliteFailure(e, m) => rusqlite::Error::SqliteFailure(*e, m.clone()),
            other => rusqlite::Error::SqliteFailure(
                rusqlite::ffi::Error::new(rusqlite::ffi::SQLITE_ERROR),
                Some(other.to_string()),
            ),
        }
    }
}
