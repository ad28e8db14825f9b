//! The results document the experiment page writes (README, "The data the page writes"):
//! `participant, studyId, sessionId, sessionKey, revision, startedAt, finishedAt, config,
//! sequence, rows, events`. [`parse`] checks a document as the study server receives it and
//! names the first problem (field and index); [`cell`] renders one value as the page's CSV does.
//!
//! Values are kept as the JSON text they arrived in ([`RawValue`]): a position is written to
//! the CSV with the digits the page sent, so `vtools replay` reads the number the page
//! simulated (serde_json's default float parsing may be one ulp off).

use serde_json::value::RawValue;
use sha2::{Digest, Sha256};
use std::borrow::Cow;
use std::collections::BTreeMap;

/// Placement rows: the authors' ten columns in their order, then the page's own.
pub const ROW_COLUMNS: [&str; 15] = [
    "ID",
    "Trial",
    "AttemptNum",
    "Tool",
    "PosX",
    "PosY",
    "Time",
    "SuccessTrial",
    "TrialOrder",
    "SuccessPlace",
    "RunEnd",
    "StudyID",
    "SessionID",
    "Mode",
    "Timestamp",
];

/// Event rows, in the page's column order.
pub const EVENT_COLUMNS: [&str; 11] =
    ["ID", "Trial", "TrialOrder", "Event", "Tool", "Detail", "Time", "Timestamp", "StudyID", "SessionID", "Mode"];

/// Longest participant, study or session id accepted.
const MAX_ID: usize = 256;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DocError {
    #[error("the body is not UTF-8 text")]
    NotUtf8,
    #[error("the body is not JSON: {0}")]
    NotJson(String),
    #[error("{field}: {message}")]
    Field { field: String, message: String },
}

fn bad(field: impl Into<String>, message: impl Into<String>) -> DocError {
    DocError::Field { field: field.into(), message: message.into() }
}

/// One row (placement or event): column name -> the value's JSON text.
pub type Row<'a> = BTreeMap<String, &'a RawValue>;

/// A checked document, borrowing the text it was parsed from.
#[derive(Debug)]
pub struct Document<'a> {
    pub text: &'a str,
    /// The idempotency key: `sessionKey`, or (documents without one) a hash of participant,
    /// study, session and start time.
    pub key: String,
    pub participant: String,
    pub study_id: Option<String>,
    pub session_id: Option<String>,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub revision: Option<u64>,
    pub rows: Vec<Row<'a>>,
    pub events: Vec<Row<'a>>,
}

impl Document<'_> {
    /// Which of two documents of a session is newer: `revision` (the page counts its saves),
    /// else the number of rows and events (the page only appends them).
    pub fn rank(&self) -> u64 {
        self.revision.unwrap_or((self.rows.len() + self.events.len()) as u64)
    }

    pub fn sha256(&self) -> String {
        hex(&Sha256::digest(self.text.as_bytes()))
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A JSON value seen by its kind; numbers stay text.
enum Value<'a> {
    Null,
    Bool(bool),
    Number(&'a str),
    Str(String),
    Object,
    Array,
}

fn classify(raw: &RawValue) -> Value<'_> {
    let t = raw.get().trim();
    match t.as_bytes().first() {
        Some(b'n') => Value::Null,
        Some(b't') => Value::Bool(true),
        Some(b'f') => Value::Bool(false),
        // Already valid JSON, so a string always decodes.
        Some(b'"') => Value::Str(serde_json::from_str(t).unwrap_or_default()),
        Some(b'{') => Value::Object,
        Some(b'[') => Value::Array,
        _ => Value::Number(t),
    }
}

fn describe(raw: &RawValue) -> String {
    let t = raw.get().trim();
    if t.len() > 40 {
        format!("{}…", &t[..t.char_indices().nth(40).map_or(t.len(), |(i, _)| i)])
    } else {
        t.to_string()
    }
}

/// The value of one CSV cell, as the page's `toCSV` writes it: True/False, empty for null or
/// a missing column, numbers as sent, strings decoded.
pub fn cell<'a>(raw: Option<&'a RawValue>) -> Cow<'a, str> {
    let Some(raw) = raw else { return Cow::Borrowed("") };
    match classify(raw) {
        Value::Null => Cow::Borrowed(""),
        Value::Bool(true) => Cow::Borrowed("True"),
        Value::Bool(false) => Cow::Borrowed("False"),
        Value::Number(t) => Cow::Borrowed(t),
        Value::Str(s) => Cow::Owned(s),
        Value::Object | Value::Array => Cow::Borrowed(raw.get().trim()),
    }
}

struct Fields<'a, 'm> {
    map: &'m BTreeMap<String, &'a RawValue>,
    at: String,
}

impl<'a> Fields<'a, '_> {
    fn name(&self, k: &str) -> String {
        if self.at.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.at)
        }
    }
    fn get(&self, k: &str) -> Option<&'a RawValue> {
        self.map.get(k).copied()
    }
    fn opt_str(&self, k: &str, max: usize) -> Result<Option<String>, DocError> {
        match self.get(k).map(classify) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::Str(s)) if s.chars().count() <= max => Ok(Some(s)),
            Some(Value::Str(_)) => Err(bad(self.name(k), format!("longer than {max} characters"))),
            Some(_) => Err(bad(self.name(k), format!("expected a string, got {}", describe(self.get(k).unwrap())))),
        }
    }
    fn str(&self, k: &str, max: usize) -> Result<String, DocError> {
        match self.opt_str(k, max)? {
            Some(s) if !s.is_empty() => Ok(s),
            _ => Err(bad(self.name(k), "missing (expected a non-empty string)")),
        }
    }
    fn number(&self, k: &str) -> Result<f64, DocError> {
        let raw = self.get(k).ok_or_else(|| bad(self.name(k), "missing (expected a number)"))?;
        match classify(raw) {
            Value::Number(t) => t
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(self.name(k), format!("{t} is not a finite number"))),
            _ => Err(bad(self.name(k), format!("expected a number, got {}", describe(raw)))),
        }
    }
    fn integer(&self, k: &str, min: f64) -> Result<i64, DocError> {
        let x = self.number(k)?;
        if x.fract() != 0.0 || x < min || x.abs() > 9.0e15 {
            return Err(bad(self.name(k), format!("expected a whole number >= {min}, got {x}")));
        }
        Ok(x as i64)
    }
    fn boolean(&self, k: &str, nullable: bool) -> Result<(), DocError> {
        match self.get(k).map(classify) {
            Some(Value::Bool(_)) => Ok(()),
            None | Some(Value::Null) if nullable => Ok(()),
            _ => Err(bad(self.name(k), "expected true or false")),
        }
    }
    /// Every other column must fit in a CSV cell.
    fn scalars(&self) -> Result<(), DocError> {
        for (k, raw) in self.map {
            if matches!(classify(raw), Value::Object | Value::Array) {
                return Err(bad(self.name(k), "expected a string, number, boolean or null"));
            }
        }
        Ok(())
    }
}

fn list<'a>(
    top: &BTreeMap<String, &'a RawValue>,
    name: &str,
    check: impl Fn(&Fields<'a, '_>) -> Result<(), DocError>,
) -> Result<Vec<Row<'a>>, DocError> {
    let Some(raw) = top.get(name) else { return Ok(Vec::new()) };
    let items: Vec<&RawValue> = serde_json::from_str(raw.get()).map_err(|_| bad(name, "expected a list of objects"))?;
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.into_iter().enumerate() {
        let at = format!("{name}[{i}]");
        let map: Row = serde_json::from_str(item.get()).map_err(|_| bad(&at, "expected an object"))?;
        let f = Fields { map: &map, at };
        f.scalars()?;
        check(&f)?;
        out.push(map);
    }
    Ok(out)
}

/// Checks a document and returns its view. Errors name the field (`rows[3].PosX`) and what
/// is wrong with it.
pub fn parse(text: &str) -> Result<Document<'_>, DocError> {
    let whole: &RawValue = serde_json::from_str(text).map_err(|e| DocError::NotJson(e.to_string()))?;
    let top: BTreeMap<String, &RawValue> =
        serde_json::from_str(whole.get()).map_err(|_| bad("the document", "expected a JSON object"))?;
    let f = Fields { map: &top, at: String::new() };
    let participant = f.str("participant", MAX_ID)?;
    let study_id = f.opt_str("studyId", MAX_ID)?;
    let session_id = f.opt_str("sessionId", MAX_ID)?;
    let started_at = f.opt_str("startedAt", MAX_ID)?;
    let finished_at = f.opt_str("finishedAt", MAX_ID)?;
    let session_key = f.opt_str("sessionKey", 128)?;
    if let Some(k) = &session_key {
        if k.len() < 8 || !k.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_') {
            return Err(bad("sessionKey", "expected 8 to 128 letters, digits, '-' or '_'"));
        }
    }
    let revision = match f.get("revision").map(classify) {
        None | Some(Value::Null) => None,
        _ => Some(f.integer("revision", 0.0)? as u64),
    };
    match f.get("config").map(classify) {
        None | Some(Value::Null) | Some(Value::Object) => {}
        _ => return Err(bad("config", "expected an object")),
    }
    if let Some(raw) = f.get("sequence") {
        serde_json::from_str::<Vec<String>>(raw.get()).map_err(|_| bad("sequence", "expected a list of level ids"))?;
    }
    let same_id = |f: &Fields, required: bool| -> Result<(), DocError> {
        match f.opt_str("ID", MAX_ID)? {
            Some(id) if id == participant => Ok(()),
            None if !required => Ok(()),
            Some(id) => Err(bad(f.name("ID"), format!("'{id}' is not the document's participant '{participant}'"))),
            None => Err(bad(f.name("ID"), "missing (expected the participant id)")),
        }
    };
    let rows = list(&top, "rows", |r| {
        same_id(r, true)?;
        r.str("Trial", MAX_ID)?;
        r.integer("AttemptNum", 0.0)?;
        r.str("Tool", MAX_ID)?;
        r.number("PosX")?;
        r.number("PosY")?;
        r.number("Time")?;
        r.boolean("SuccessTrial", false)?;
        r.integer("TrialOrder", 0.0)?;
        // null: the outcome of a level file that could not be loaded again (log.js).
        r.boolean("SuccessPlace", true)?;
        Ok(())
    })?;
    let events = list(&top, "events", |e| {
        same_id(e, false)?;
        e.str("Event", MAX_ID)?;
        Ok(())
    })?;
    let key = match session_key {
        Some(k) => k,
        None => {
            let mut h = Sha256::new();
            for part in [Some(&participant), study_id.as_ref(), session_id.as_ref(), started_at.as_ref()] {
                h.update(part.map_or("", |s| s.as_str()).as_bytes());
                h.update([0]);
            }
            format!("derived-{}", hex(&h.finalize()[..16]))
        }
    };
    Ok(Document { text, key, participant, study_id, session_id, started_at, finished_at, revision, rows, events })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(rows: &str) -> String {
        format!(
            r#"{{"participant":"p1","studyId":"s","sessionId":null,"sessionKey":"k-12345678","revision":3,"rows":{rows},"events":[{{"ID":"p1","Event":"consent"}}]}}"#
        )
    }
    const ROW: &str = r#"{"ID":"p1","Trial":"Basic","AttemptNum":0,"Tool":"obj1","PosX":312.34567891234567,"PosY":400,"Time":10,"SuccessTrial":false,"TrialOrder":1,"SuccessPlace":true,"RunEnd":"solved"}"#;

    #[test]
    fn a_page_document_parses_and_keeps_the_digits() {
        let text = doc(&format!("[{ROW}]"));
        let d = parse(&text).unwrap();
        assert_eq!((d.key.as_str(), d.participant.as_str(), d.rank()), ("k-12345678", "p1", 3));
        assert_eq!(cell(d.rows[0].get("PosX").copied()), "312.34567891234567");
        assert_eq!(cell(d.rows[0].get("SuccessPlace").copied()), "True");
        assert_eq!(cell(d.rows[0].get("StudyID").copied()), "");
        assert_eq!(d.events.len(), 1);
    }

    #[test]
    fn errors_name_the_field_and_index() {
        let bad_x = ROW.replace("312.34567891234567", "\"left\"");
        let e = parse(&doc(&format!("[{ROW},{bad_x}]"))).unwrap_err();
        assert_eq!(e.to_string(), "rows[1].PosX: expected a number, got \"left\"");
        let other = ROW.replace("\"ID\":\"p1\"", "\"ID\":\"p2\"");
        let e = parse(&doc(&format!("[{other}]"))).unwrap_err();
        assert_eq!(e.to_string(), "rows[0].ID: 'p2' is not the document's participant 'p1'");
        assert!(matches!(parse("{\"participant\":"), Err(DocError::NotJson(_))));
        assert_eq!(parse("[1]").unwrap_err().to_string(), "the document: expected a JSON object");
        assert_eq!(parse("{}").unwrap_err().to_string(), "participant: missing (expected a non-empty string)");
        let e = parse(&doc(&format!("[{}]", ROW.replace("\"AttemptNum\":0", "\"AttemptNum\":1.5")))).unwrap_err();
        assert_eq!(e.to_string(), "rows[0].AttemptNum: expected a whole number >= 0, got 1.5");
        let e = parse(&doc(&format!(
            "[{}]",
            ROW.replace("\"Mode\"", "\"x\"").replace("\"RunEnd\":\"solved\"", "\"RunEnd\":{}")
        )))
        .unwrap_err();
        assert_eq!(e.to_string(), "rows[0].RunEnd: expected a string, number, boolean or null");
    }

    #[test]
    fn without_a_session_key_the_key_comes_from_the_ids() {
        let a = r#"{"participant":"p1","studyId":"s","sessionId":"x","startedAt":"t0"}"#;
        let b = r#"{"participant":"p1","studyId":"s","sessionId":"x","startedAt":"t0","rows":[]}"#;
        let c = r#"{"participant":"p1","studyId":"s","sessionId":"x","startedAt":"t1"}"#;
        let (ka, kb, kc) = (parse(a).unwrap().key, parse(b).unwrap().key, parse(c).unwrap().key);
        assert_eq!(ka, kb);
        assert_ne!(ka, kc);
        assert!(ka.starts_with("derived-"));
    }
}
