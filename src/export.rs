//! `vtools export`: the study database as files. `placements.csv` and `events.csv` in the
//! page's columns (README, "The data the page writes"; readable by `vtools replay` and
//! `vtools compare`), `documents.jsonl` (each session's latest document, one per line, as the
//! page sent it) and `sessions.csv` (what the server knows of each session).

use crate::results::{self, DocError, EVENT_COLUMNS, ROW_COLUMNS};
use crate::store::{Filter, Session, Store, StoreError};
use std::io::Write;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("writing {what}: {source}")]
    Csv { what: &'static str, source: csv::Error },
    /// The server checked every document it stored, so this means the file was edited.
    #[error("stored session {key}: {source}")]
    Doc { key: String, source: DocError },
}

/// What one export file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Placements,
    Events,
    Documents,
    Sessions,
}

impl Kind {
    pub const ALL: [Kind; 4] = [Kind::Placements, Kind::Events, Kind::Documents, Kind::Sessions];

    pub fn file_name(self) -> &'static str {
        match self {
            Kind::Placements => "placements.csv",
            Kind::Events => "events.csv",
            Kind::Documents => "documents.jsonl",
            Kind::Sessions => "sessions.csv",
        }
    }

    pub fn from_file_name(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.file_name() == name)
    }

    pub fn content_type(self) -> &'static str {
        match self {
            Kind::Documents => "application/x-ndjson; charset=utf-8",
            _ => "text/csv; charset=utf-8",
        }
    }
}

/// Writes one kind of file for the sessions of `filter`; returns the number of records.
pub fn write<W: Write>(store: &Store, filter: &Filter, kind: Kind, out: W) -> Result<u64, ExportError> {
    let what = kind.file_name();
    let csv_err = |source| ExportError::Csv { what, source };
    let mut n = 0u64;
    match kind {
        Kind::Documents => {
            let mut out = out;
            store.sessions(filter, |s: Session| {
                // A raw line break in JSON text is whitespace (in strings it is escaped), so
                // this keeps the document's value and puts it on one line.
                let line = s.doc.replace(['\n', '\r'], " ");
                n += 1;
                writeln!(out, "{line}").map_err(|source| ExportError::Io { path: what.into(), source })
            })??;
            out.flush().map_err(|source| ExportError::Io { path: what.into(), source })?;
        }
        Kind::Sessions => {
            let mut w = csv::Writer::from_writer(out);
            w.write_record([
                "SessionKey",
                "ID",
                "StudyID",
                "SessionID",
                "StartedAt",
                "FinishedAt",
                "Revision",
                "Placements",
                "Events",
                "Posts",
                "FirstReceived",
                "LastReceived",
            ])
            .map_err(csv_err)?;
            store.sessions(filter, |s: Session| {
                n += 1;
                let o = |x: &Option<String>| x.clone().unwrap_or_default();
                w.write_record([
                    s.session_key,
                    s.participant,
                    o(&s.study_id),
                    o(&s.session_id),
                    o(&s.started_at),
                    o(&s.finished_at),
                    s.revision.to_string(),
                    s.rows.to_string(),
                    s.events.to_string(),
                    s.posts.to_string(),
                    s.first_received,
                    s.last_received,
                ])
                .map_err(csv_err)
            })??;
            w.flush().map_err(|source| ExportError::Io { path: what.into(), source })?;
        }
        Kind::Placements | Kind::Events => {
            let columns: &[&str] = if kind == Kind::Placements { &ROW_COLUMNS } else { &EVENT_COLUMNS };
            let mut w = csv::Writer::from_writer(out);
            w.write_record(columns).map_err(csv_err)?;
            store.sessions(filter, |s: Session| {
                let doc =
                    results::parse(&s.doc).map_err(|source| ExportError::Doc { key: s.session_key.clone(), source })?;
                let rows = if kind == Kind::Placements { &doc.rows } else { &doc.events };
                for r in rows {
                    n += 1;
                    w.write_record(columns.iter().map(|c| results::cell(r.get(*c).copied()).into_owned()))
                        .map_err(csv_err)?;
                }
                Ok::<(), ExportError>(())
            })??;
            w.flush().map_err(|source| ExportError::Io { path: what.into(), source })?;
        }
    }
    Ok(n)
}

/// Writes every kind of file into `dir` (created if needed); returns (file name, records).
pub fn write_dir(store: &Store, filter: &Filter, dir: &Path) -> Result<Vec<(&'static str, u64)>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io { path: dir.display().to_string(), source })?;
    let mut done = Vec::new();
    for kind in Kind::ALL {
        let path = dir.join(kind.file_name());
        let io = |source| ExportError::Io { path: path.display().to_string(), source };
        let file = std::fs::File::create(&path).map_err(io)?;
        let mut buf = std::io::BufWriter::new(file);
        let n = write(store, filter, kind, &mut buf)?;
        buf.into_inner().map_err(|e| io(e.into_error()))?.sync_all().map_err(io)?;
        done.push((kind.file_name(), n));
    }
    Ok(done)
}
