//! The CSV schemas of the published data: human placements
//! (`ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace[,Robust]`)
//! and model runs (`Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY[,Origin]`).
//!
//! The readers stream: [`placements`] and [`model_rows`] wrap any `Read` (a file is read through
//! the `csv` crate's own buffer, a record at a time) and yield one row at a time, so a caller
//! that aggregates as it goes needs memory for one record, not for the file. They accept a UTF-8
//! BOM, CRLF or LF line ends and quoted fields (RFC 4180: quoted commas, quotes and newlines);
//! columns are found by header name in any order and extra columns are ignored (files written by
//! the game add columns). Every problem names the file and the line it starts on (1 = the
//! header) and, for a row, the field: `humans.csv: line 1234: PosX = "abc" is not a number`. A
//! row with more or fewer fields than the header (a truncated or garbage line), a value that does
//! not parse and bytes that are not UTF-8 are errors; with [`Reader::skip_bad`] such rows are left
//! out and counted in [`Reader::skipped`] instead. A read error of the file itself always stops.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::io::Read;
use std::path::Path;

/// A row that cannot be read, with its line number (1 = the header; 0 = the file as a whole).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct DataError {
    pub file: String,
    pub line: u64,
    pub message: String,
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}: line {}: {}", self.file, self.line, self.message)
        }
    }
}

/// One recorded placement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlacementRow {
    /// Line in the file (1 = header).
    pub line: u64,
    pub id: String,
    pub trial: String,
    pub attempt: i64,
    pub tool: String,
    pub x: f64,
    pub y: f64,
    /// ms since the level started.
    pub time_ms: f64,
    pub success_trial: Option<bool>,
    pub trial_order: Option<i64>,
    pub success_place: bool,
    /// Same outcome in the original engine for every legal 1 px shift (when the file says).
    pub robust: Option<bool>,
}

/// One placement of a model run (authors' schema).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRow {
    pub line: u64,
    pub trial: String,
    pub idx: i64,
    pub attempt: i64,
    pub total_attempts: i64,
    pub tool: String,
    pub x: f64,
    pub y: f64,
    /// Where the model took the placement from (`initial`, `policy`, `prior`, `counterfactual`),
    /// when the file has an `Origin` column (`vtools eval --origins`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<String>,
}

fn parse_bool(s: &str) -> Option<bool> {
    match s.trim() {
        "True" | "true" | "TRUE" | "1" => Some(true),
        "False" | "false" | "FALSE" | "0" => Some(false),
        _ => None,
    }
}

/// Integers may be written "3" or "3.0" (one published file does the latter).
fn parse_int(s: &str) -> Option<i64> {
    let t = s.trim();
    t.parse::<i64>()
        .ok()
        .or_else(|| t.parse::<f64>().ok().filter(|f| f.fract() == 0.0 && f.abs() < 9.0e15).map(|f| f as i64))
}

/// Rows left out by a reader in [`Reader::skip_bad`] mode: how many, and the first
/// [`Skipped::KEPT`] reasons (a file of garbage must not fill memory with messages).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skipped {
    pub count: u64,
    pub first: Vec<DataError>,
}

impl Skipped {
    pub const KEPT: usize = 20;

    pub fn push(&mut self, e: DataError) {
        self.count += 1;
        if self.first.len() < Self::KEPT {
            self.first.push(e);
        }
    }

    /// Prints each kept reason and the count on stderr (nothing if none), e.g.
    /// `replay: skipped humans.csv: line 3: PosX = "x" is not a number`.
    pub fn report(&self, command: &str, file: &str) {
        if self.count == 0 {
            return;
        }
        for e in &self.first {
            eprintln!("{command}: skipped {e}");
        }
        if self.count > self.first.len() as u64 {
            eprintln!("{command}: ... and {} more", self.count - self.first.len() as u64);
        }
        eprintln!("{command}: skipped {} unreadable line(s) of {file}", self.count);
    }
}

/// The header of a file and the fields of one record, with what errors need.
pub struct Fields<'a> {
    file: &'a str,
    line: u64,
    headers: &'a [String],
    rec: &'a csv::ByteRecord,
}

impl Fields<'_> {
    fn err(&self, message: String) -> DataError {
        DataError { file: self.file.to_string(), line: self.line, message }
    }
    fn text(&self, col: usize) -> Result<&str, DataError> {
        let name = &self.headers[col];
        let mut bytes = self.rec.get(col).ok_or_else(|| self.err(format!("{name} is missing")))?;
        if col + 1 == self.rec.len() {
            // Records end at LF (see `Tail`), so a CRLF line's CR ends its last field.
            bytes = bytes.strip_suffix(b"\r").unwrap_or(bytes);
        }
        std::str::from_utf8(bytes).map_err(|e| {
            let ok = String::from_utf8_lossy(&bytes[..e.valid_up_to()]);
            self.err(format!("{name} is not UTF-8 text (byte {} after \"{ok}\")", e.valid_up_to() + 1))
        })
    }
    fn num(&self, col: usize) -> Result<f64, DataError> {
        let s = self.text(col)?;
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(format!("{} = \"{s}\" is not a number", self.headers[col])))
    }
    fn int(&self, col: usize) -> Result<i64, DataError> {
        let s = self.text(col)?;
        parse_int(s).ok_or_else(|| self.err(format!("{} = \"{s}\" is not an integer", self.headers[col])))
    }
    fn boolean(&self, col: usize) -> Result<bool, DataError> {
        let s = self.text(col)?;
        parse_bool(s).ok_or_else(|| self.err(format!("{} = \"{s}\" is not True or False", self.headers[col])))
    }
}

/// A file's columns, found by name.
pub trait Schema: Sized {
    type Row;
    /// Finds the columns in the header (trimmed names); a missing one is an error.
    fn columns(find: &dyn Fn(&str) -> Option<usize>) -> Result<Self, String>;
    fn parse(&self, f: &Fields) -> Result<Self::Row, DataError>;
}

/// Columns of the human schema.
pub struct PlacementColumns {
    id: usize,
    trial: usize,
    attempt: usize,
    tool: usize,
    x: usize,
    y: usize,
    time: usize,
    success_place: usize,
    success_trial: Option<usize>,
    trial_order: Option<usize>,
    robust: Option<usize>,
}

fn need(find: &dyn Fn(&str) -> Option<usize>, name: &str) -> Result<usize, String> {
    find(name).ok_or_else(|| format!("missing column '{name}'"))
}

impl Schema for PlacementColumns {
    type Row = PlacementRow;
    fn columns(find: &dyn Fn(&str) -> Option<usize>) -> Result<Self, String> {
        let c = |n| need(find, n);
        Ok(PlacementColumns {
            id: c("ID")?,
            trial: c("Trial")?,
            attempt: c("AttemptNum")?,
            tool: c("Tool")?,
            x: c("PosX")?,
            y: c("PosY")?,
            time: c("Time")?,
            success_place: c("SuccessPlace")?,
            success_trial: find("SuccessTrial"),
            trial_order: find("TrialOrder"),
            robust: find("Robust"),
        })
    }
    fn parse(&self, f: &Fields) -> Result<PlacementRow, DataError> {
        Ok(PlacementRow {
            line: f.line,
            id: f.text(self.id)?.to_string(),
            trial: f.text(self.trial)?.to_string(),
            attempt: f.int(self.attempt)?,
            tool: f.text(self.tool)?.to_string(),
            x: f.num(self.x)?,
            y: f.num(self.y)?,
            time_ms: f.num(self.time)?,
            success_trial: self.success_trial.map(|c| f.boolean(c)).transpose()?,
            trial_order: self.trial_order.map(|c| f.int(c)).transpose()?,
            success_place: f.boolean(self.success_place)?,
            robust: self.robust.map(|c| f.boolean(c)).transpose()?,
        })
    }
}

/// Columns of the model-run schema.
pub struct ModelColumns {
    trial: usize,
    idx: usize,
    attempt: usize,
    total: usize,
    tool: usize,
    x: usize,
    y: usize,
    origin: Option<usize>,
}

impl Schema for ModelColumns {
    type Row = ModelRow;
    fn columns(find: &dyn Fn(&str) -> Option<usize>) -> Result<Self, String> {
        let c = |n| need(find, n);
        Ok(ModelColumns {
            trial: c("Trial")?,
            idx: c("Idx")?,
            attempt: c("AttemptNum")?,
            total: c("TotalAttempts")?,
            tool: c("Tool")?,
            x: c("PosX")?,
            y: c("PosY")?,
            origin: find("Origin"),
        })
    }
    fn parse(&self, f: &Fields) -> Result<ModelRow, DataError> {
        Ok(ModelRow {
            line: f.line,
            trial: f.text(self.trial)?.to_string(),
            idx: f.int(self.idx)?,
            attempt: f.int(self.attempt)?,
            total_attempts: f.int(self.total)?,
            tool: f.text(self.tool)?.to_string(),
            x: f.num(self.x)?,
            y: f.num(self.y)?,
            origin: self.origin.map(|c| f.text(c).map(str::to_string)).transpose()?,
        })
    }
}

/// The input as the csv crate reads it, with the last [`Tail::KEEP`] bytes kept so that a
/// record's true first line can be found: the csv crate gives a record's position as where it
/// started reading (after the previous record's terminator), before the blank lines it skips,
/// so the line of a record after blank lines would be too small. Records end at LF only (a CR
/// before it stays in the last field and is stripped there), so every skipped byte is one LF,
/// one line.
struct Tail<R> {
    inner: R,
    ring: Vec<u8>,
    total: u64,
}

impl<R> Tail<R> {
    const KEEP: usize = 1 << 18;

    fn new(inner: R) -> Self {
        Tail { inner, ring: vec![0; Self::KEEP], total: 0 }
    }

    /// Blank lines (LF bytes) from byte `start` up to `end`; 0 if `start` is no longer kept
    /// (a record over ~250 kB: then blank lines right before it are not counted).
    fn blank_lines(&self, start: u64, end: u64) -> u64 {
        if self.total.saturating_sub(start) > Self::KEEP as u64 {
            return 0;
        }
        (start..end.min(self.total)).take_while(|&o| self.ring[(o % Self::KEEP as u64) as usize] == b'\n').count()
            as u64
    }
}

impl<R: Read> Read for Tail<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let mut done = 0;
        while done < n {
            let at = ((self.total + done as u64) % Self::KEEP as u64) as usize;
            let k = (n - done).min(Self::KEEP - at);
            self.ring[at..at + k].copy_from_slice(&buf[done..done + k]);
            done += k;
        }
        self.total += n as u64;
        Ok(n)
    }
}

/// A streaming reader of one schema: an iterator of rows, one record in memory at a time.
pub struct Reader<R: Read, S: Schema> {
    file: String,
    rdr: csv::Reader<Tail<R>>,
    headers: Vec<String>,
    cols: S,
    rec: csv::ByteRecord,
    skip: bool,
    skipped: Skipped,
    done: bool,
    rows: u64,
}

/// Human placements from any reader.
pub type PlacementReader<R> = Reader<R, PlacementColumns>;
/// Model runs from any reader.
pub type ModelReader<R> = Reader<R, ModelColumns>;

impl<R: Read, S: Schema> Reader<R, S> {
    /// Reads the header. `file` names the source in errors.
    pub fn new(file: &str, input: R) -> Result<Self, DataError> {
        // Headers are read by hand (as a record) so that a non-UTF-8 header is our error with
        // its line; the csv crate strips a UTF-8 BOM before the first field.
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .terminator(csv::Terminator::Any(b'\n'))
            .from_reader(Tail::new(input));
        let err = |message: String| DataError { file: file.to_string(), line: 1, message };
        let mut head = csv::ByteRecord::new();
        match rdr.read_byte_record(&mut head) {
            Ok(true) => {}
            Ok(false) => return Err(err("empty file: no header".to_string())),
            Err(e) => return Err(err(format!("unreadable header: {e}"))),
        }
        let line = line_of(&rdr, &head);
        let err = |message: String| DataError { file: file.to_string(), line, message };
        let mut headers = Vec::with_capacity(head.len());
        for (i, h) in head.iter().enumerate() {
            let h = std::str::from_utf8(h).map_err(|_| err(format!("header field {} is not UTF-8 text", i + 1)))?;
            // A BOM the csv crate left (e.g. after a blank first line) is not part of a name.
            headers.push(h.trim_start_matches('\u{feff}').trim().to_string());
        }
        let find = |name: &str| headers.iter().position(|h| h == name);
        let cols = S::columns(&find).map_err(err)?;
        Ok(Reader {
            file: file.to_string(),
            rdr,
            headers,
            cols,
            rec: csv::ByteRecord::new(),
            skip: false,
            skipped: Skipped::default(),
            done: false,
            rows: 0,
        })
    }

    /// Leave out unreadable rows (counted in [`Self::skipped`]) instead of yielding an error.
    pub fn skip_bad(mut self, skip: bool) -> Self {
        self.skip = skip;
        self
    }

    pub fn skipped(&self) -> &Skipped {
        &self.skipped
    }

    /// Rows yielded so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    pub fn file(&self) -> &str {
        &self.file
    }

    /// The next record as a row: `Ok(None)` for an all-blank record.
    fn parse_current(&self) -> Result<Option<S::Row>, DataError> {
        let line = line_of(&self.rdr, &self.rec);
        if self.rec.iter().all(|f| f.iter().all(u8::is_ascii_whitespace)) {
            return Ok(None);
        }
        let f = Fields { file: &self.file, line, headers: &self.headers, rec: &self.rec };
        let (n, m) = (self.rec.len(), self.headers.len());
        if n != m {
            let what = if n < m { "truncated or broken line?" } else { "an unquoted comma?" };
            return Err(f.err(format!("{n} field(s) where the header has {m} ({what})")));
        }
        self.cols.parse(&f).map(Some)
    }
}

/// The line a record just read starts on.
fn line_of<R: Read>(rdr: &csv::Reader<Tail<R>>, rec: &csv::ByteRecord) -> u64 {
    let Some(p) = rec.position() else { return 0 };
    p.line() + rdr.get_ref().blank_lines(p.byte(), rdr.position().byte())
}

impl<S: Schema> Reader<std::fs::File, S> {
    /// Opens a file (read through the csv crate's buffer, never whole).
    pub fn open(path: &Path) -> Result<Self, DataError> {
        let name = path.display().to_string();
        let f = std::fs::File::open(path).map_err(|e| DataError {
            file: name.clone(),
            line: 0,
            message: format!("cannot read: {e}"),
        })?;
        Self::new(&name, f)
    }
}

impl<R: Read, S: Schema> Iterator for Reader<R, S> {
    type Item = Result<S::Row, DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            match self.rdr.read_byte_record(&mut self.rec) {
                Ok(false) => self.done = true,
                Err(e) => {
                    // An I/O error: the rest of the file cannot be read, so this is never skipped.
                    self.done = true;
                    let line = e.position().map_or(0, |p| p.line());
                    return Some(Err(DataError { file: self.file.clone(), line, message: format!("read error: {e}") }));
                }
                Ok(true) => match self.parse_current() {
                    Ok(None) => {}
                    Ok(Some(row)) => {
                        self.rows += 1;
                        return Some(Ok(row));
                    }
                    Err(e) if self.skip => self.skipped.push(e),
                    Err(e) => return Some(Err(e)),
                },
            }
        }
        None
    }
}

/// Human placements from `input` (streaming).
pub fn placements<R: Read>(file: &str, input: R) -> Result<PlacementReader<R>, DataError> {
    Reader::new(file, input)
}

/// Model runs from `input` (streaming).
pub fn model_rows<R: Read>(file: &str, input: R) -> Result<ModelReader<R>, DataError> {
    Reader::new(file, input)
}

/// Reads human placements from text, stopping at the first unreadable row. `file` names the
/// source in errors.
pub fn read_placements(file: &str, text: &str) -> Result<Vec<PlacementRow>, DataError> {
    placements(file, text.as_bytes())?.collect()
}

/// Reads model runs from text. Rows that cannot be read are errors unless `skip_broken`, in
/// which case they are counted and returned separately (one published file has a few broken
/// lines).
pub fn read_model_rows(
    file: &str,
    text: &str,
    skip_broken: bool,
) -> Result<(Vec<ModelRow>, Vec<DataError>), DataError> {
    let mut out = Vec::new();
    let mut broken = Vec::new();
    // Not `skip_bad`: every broken line is returned here, not only the first few.
    for r in model_rows(file, text.as_bytes())? {
        match r {
            Ok(r) => out.push(r),
            Err(e) if skip_broken && !e.message.starts_with("read error") => broken.push(e),
            Err(e) => return Err(e),
        }
    }
    Ok((out, broken))
}

const MODEL_HEADER: &str = "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n";

fn model_line(r: &ModelRow) -> String {
    format!("{},{},{},{},{},{},{}\n", r.trial, r.idx, r.attempt, r.total_attempts, r.tool, r.x, r.y)
}

/// Writes model rows in the authors' schema.
pub fn write_model_rows(rows: &[ModelRow]) -> String {
    let mut s = String::from(MODEL_HEADER);
    for r in rows {
        s.push_str(&model_line(r));
    }
    s
}

/// Why [`merge_model_files`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error(transparent)]
    Data(#[from] DataError),
    /// The same (Trial, Idx, AttemptNum) twice.
    #[error("run {idx} of {trial} (AttemptNum {attempt}) appears twice: {first} and {second}")]
    Duplicate { trial: String, idx: i64, attempt: i64, first: String, second: String },
    /// A shard whose rows are not in the order `vtools eval` writes (level, Idx, AttemptNum):
    /// streaming needs it; the caller may fall back to sorting in memory.
    #[error("{file}: line {line}: rows are not in (level, Idx, AttemptNum) order")]
    Unsorted { file: String, line: u64 },
    #[error("writing the output: {0}")]
    Write(String),
}

/// One input of [`merge_model_files`]: its name and its rows.
pub type MergeInput<'a> = (String, Box<dyn Iterator<Item = Result<ModelRow, DataError>> + 'a>);

/// The order of merged rows: level (by `key`, then name), Idx, AttemptNum.
pub fn merge_key(key: &dyn Fn(&str) -> usize, r: &ModelRow) -> (usize, String, i64, i64) {
    (key(&r.trial), r.trial.clone(), r.idx, r.attempt)
}

/// Merges shards, each in the order `vtools eval` writes (see [`merge_key`]; `key` orders
/// levels, e.g. by catalog position), into `out` as one sorted file in the authors' schema,
/// streaming: one row per input in memory. A duplicate (Trial, Idx, AttemptNum) is an error
/// naming both lines; a shard out of order is [`MergeError::Unsorted`] (sort it first).
/// Returns the number of rows written.
pub fn merge_model_files(
    inputs: Vec<MergeInput<'_>>,
    out: &mut dyn std::io::Write,
    key: &dyn Fn(&str) -> usize,
) -> Result<u64, MergeError> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    type Key = (usize, String, i64, i64);
    let wr = |e: std::io::Error| MergeError::Write(e.to_string());
    let (names, mut inputs): (Vec<String>, Vec<_>) = inputs.into_iter().unzip();
    let mut heads: Vec<Option<ModelRow>> = Vec::with_capacity(inputs.len());
    let mut heap: BinaryHeap<Reverse<(Key, usize)>> = BinaryHeap::new();
    for (i, rows) in inputs.iter_mut().enumerate() {
        let row = rows.next().transpose()?;
        if let Some(r) = &row {
            heap.push(Reverse((merge_key(key, r), i)));
        }
        heads.push(row);
    }
    out.write_all(MODEL_HEADER.as_bytes()).map_err(wr)?;
    let mut rows = 0u64;
    let mut last: Option<(Key, usize, u64)> = None;
    while let Some(Reverse((now, i))) = heap.pop() {
        let row = heads[i].take().expect("a queued input has a row");
        if let Some((prev, j, line)) = &last {
            if *prev == now {
                return Err(MergeError::Duplicate {
                    trial: row.trial.clone(),
                    idx: row.idx,
                    attempt: row.attempt,
                    first: format!("{} line {line}", names[*j]),
                    second: format!("{} line {}", names[i], row.line),
                });
            }
        }
        out.write_all(model_line(&row).as_bytes()).map_err(wr)?;
        rows += 1;
        if let Some(next) = inputs[i].next().transpose()? {
            let nk = merge_key(key, &next);
            if nk < now {
                return Err(MergeError::Unsorted { file: names[i].clone(), line: next.line });
            }
            heap.push(Reverse((nk, i)));
            heads[i] = Some(next);
        }
        last = Some((now, i, row.line));
    }
    out.flush().map_err(wr)?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_human_rows_and_reports_bad_lines() {
        let ok = "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace,Robust\n\
                  S1,Basic,0,obj1,94.0,558.0,16669,True,10,False,True\n";
        let rows = read_placements("h.csv", ok).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!((rows[0].x, rows[0].robust, rows[0].line), (94.0, Some(true), 2));
        let bad = "ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace\n\
                   S1,Basic,0,obj1,94.0,558.0,1,True,1,False\n\
                   S1,Basic,1,obj1,abc,558.0,1,True,1,False\n";
        let e = read_placements("h.csv", bad).unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(e.to_string(), "h.csv: line 3: PosX = \"abc\" is not a number");
        let missing = "ID,Trial,Tool\nS1,Basic,obj1\n";
        assert!(read_placements("h.csv", missing).unwrap_err().message.contains("AttemptNum"));
    }

    #[test]
    fn model_rows_accept_float_integers() {
        let text = "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\nBasic,0.0,1.0,2.0,obj1,1.5,2\n";
        let (rows, broken) = read_model_rows("m.csv", text, false).unwrap();
        assert!(broken.is_empty());
        assert_eq!((rows[0].idx, rows[0].attempt, rows[0].total_attempts), (0, 1, 2));
    }

    #[test]
    fn merge_streams_sorted_shards_and_refuses_duplicates() {
        let a = format!("{MODEL_HEADER}A,0,0,1,obj1,1,2\nA,2,0,1,obj1,1,2\n");
        let b = format!("{MODEL_HEADER}A,1,0,2,obj1,1,2\nA,1,1,2,obj2,1,2\n");
        let unsorted = format!("{MODEL_HEADER}A,2,0,1,o,1,2\nA,1,0,1,o,1,2\n");
        let input = |n: &str, t: &str| -> MergeInput<'static> {
            (n.to_string(), Box::new(model_rows(n, std::io::Cursor::new(t.to_string())).unwrap()))
        };
        let mut out = Vec::new();
        assert_eq!(merge_model_files(vec![input("a", &a), input("b", &b)], &mut out, &|_| 0).unwrap(), 4);
        let text = String::from_utf8(out).unwrap();
        let idx: Vec<&str> = text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
        assert_eq!(idx, ["0", "1", "1", "2"]);
        let e = merge_model_files(vec![input("a", &a), input("a2", &a)], &mut Vec::new(), &|_| 0).unwrap_err();
        assert!(e.to_string().contains("a line 2") && e.to_string().contains("a2 line 2"), "{e}");
        let e = merge_model_files(vec![input("u", &unsorted)], &mut Vec::new(), &|_| 0).unwrap_err();
        assert!(matches!(e, MergeError::Unsorted { line: 3, .. }), "{e}");
    }
}
