//! The CSV schemas of the published data: human placements
//! (`ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace[,Robust]`)
//! and model runs (`Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY`). Columns are found by
//! name; extra columns are ignored, so files written by the game (which adds columns) load.

use serde::{Deserialize, Serialize};

/// A row that cannot be read, with its line number (1 = the header).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: line {line}: {message}")]
pub struct DataError {
    pub file: String,
    pub line: u64,
    pub message: String,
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
    t.parse::<i64>().ok().or_else(|| t.parse::<f64>().ok().filter(|f| f.fract() == 0.0).map(|f| f as i64))
}

struct Table<'a> {
    file: &'a str,
    headers: csv::StringRecord,
}

impl Table<'_> {
    fn col(&self, name: &str) -> Result<usize, DataError> {
        self.headers.iter().position(|h| h.trim() == name).ok_or_else(|| DataError {
            file: self.file.to_string(),
            line: 1,
            message: format!("missing column '{name}'"),
        })
    }
    fn opt_col(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h.trim() == name)
    }
    fn err(&self, line: u64, message: String) -> DataError {
        DataError { file: self.file.to_string(), line, message }
    }
    fn get<'r>(&self, rec: &'r csv::StringRecord, line: u64, col: usize, name: &str) -> Result<&'r str, DataError> {
        rec.get(col).ok_or_else(|| self.err(line, format!("missing value for '{name}'")))
    }
    fn num(&self, rec: &csv::StringRecord, line: u64, col: usize, name: &str) -> Result<f64, DataError> {
        let s = self.get(rec, line, col, name)?;
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(line, format!("{name}: '{s}' is not a number")))
    }
    fn int(&self, rec: &csv::StringRecord, line: u64, col: usize, name: &str) -> Result<i64, DataError> {
        let s = self.get(rec, line, col, name)?;
        parse_int(s).ok_or_else(|| self.err(line, format!("{name}: '{s}' is not an integer")))
    }
    fn boolean(&self, rec: &csv::StringRecord, line: u64, col: usize, name: &str) -> Result<bool, DataError> {
        let s = self.get(rec, line, col, name)?;
        parse_bool(s).ok_or_else(|| self.err(line, format!("{name}: '{s}' is not True or False")))
    }
}

fn records<'a>(
    file: &'a str,
    text: &'a str,
) -> Result<(Table<'a>, impl Iterator<Item = (u64, Result<csv::StringRecord, csv::Error>)> + 'a), DataError> {
    let mut rdr = csv::ReaderBuilder::new().flexible(true).from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| DataError { file: file.to_string(), line: 1, message: format!("unreadable header: {e}") })?
        .clone();
    let iter = rdr.into_records().enumerate().map(|(i, r)| (i as u64 + 2, r));
    Ok((Table { file, headers }, iter))
}

/// Reads human placements. `file` names the source in errors.
pub fn read_placements(file: &str, text: &str) -> Result<Vec<PlacementRow>, DataError> {
    let (t, recs) = records(file, text)?;
    let c = |n: &str| t.col(n);
    let (id, trial, attempt, tool, x, y, time, sp) =
        (c("ID")?, c("Trial")?, c("AttemptNum")?, c("Tool")?, c("PosX")?, c("PosY")?, c("Time")?, c("SuccessPlace")?);
    let (st, order, robust) = (t.opt_col("SuccessTrial"), t.opt_col("TrialOrder"), t.opt_col("Robust"));
    let mut out = Vec::new();
    for (line, rec) in recs {
        let rec = rec.map_err(|e| t.err(line, format!("unreadable row: {e}")))?;
        if rec.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        out.push(PlacementRow {
            line,
            id: t.get(&rec, line, id, "ID")?.to_string(),
            trial: t.get(&rec, line, trial, "Trial")?.to_string(),
            attempt: t.int(&rec, line, attempt, "AttemptNum")?,
            tool: t.get(&rec, line, tool, "Tool")?.to_string(),
            x: t.num(&rec, line, x, "PosX")?,
            y: t.num(&rec, line, y, "PosY")?,
            time_ms: t.num(&rec, line, time, "Time")?,
            success_trial: st.map(|c| t.boolean(&rec, line, c, "SuccessTrial")).transpose()?,
            trial_order: order.map(|c| t.int(&rec, line, c, "TrialOrder")).transpose()?,
            success_place: t.boolean(&rec, line, sp, "SuccessPlace")?,
            robust: robust.map(|c| t.boolean(&rec, line, c, "Robust")).transpose()?,
        });
    }
    Ok(out)
}

/// Reads model runs. Rows that cannot be read are errors unless `skip_broken`, in which case
/// they are counted and returned separately (one published file has a few broken lines).
pub fn read_model_rows(
    file: &str,
    text: &str,
    skip_broken: bool,
) -> Result<(Vec<ModelRow>, Vec<DataError>), DataError> {
    let (t, recs) = records(file, text)?;
    let c = |n: &str| t.col(n);
    let (trial, idx, attempt, total, tool, x, y) =
        (c("Trial")?, c("Idx")?, c("AttemptNum")?, c("TotalAttempts")?, c("Tool")?, c("PosX")?, c("PosY")?);
    let mut out = Vec::new();
    let mut broken = Vec::new();
    for (line, rec) in recs {
        let row = (|| -> Result<Option<ModelRow>, DataError> {
            let rec = rec.map_err(|e| t.err(line, format!("unreadable row: {e}")))?;
            if rec.iter().all(|f| f.trim().is_empty()) {
                return Ok(None);
            }
            Ok(Some(ModelRow {
                line,
                trial: t.get(&rec, line, trial, "Trial")?.to_string(),
                idx: t.int(&rec, line, idx, "Idx")?,
                attempt: t.int(&rec, line, attempt, "AttemptNum")?,
                total_attempts: t.int(&rec, line, total, "TotalAttempts")?,
                tool: t.get(&rec, line, tool, "Tool")?.to_string(),
                x: t.num(&rec, line, x, "PosX")?,
                y: t.num(&rec, line, y, "PosY")?,
            }))
        })();
        match row {
            Ok(Some(r)) => out.push(r),
            Ok(None) => {}
            Err(e) if skip_broken => broken.push(e),
            Err(e) => return Err(e),
        }
    }
    Ok((out, broken))
}

/// Writes model rows in the authors' schema.
pub fn write_model_rows(rows: &[ModelRow]) -> String {
    let mut s = String::from("Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n");
    for r in rows {
        s.push_str(&format!("{},{},{},{},{},{},{}\n", r.trial, r.idx, r.attempt, r.total_attempts, r.tool, r.x, r.y));
    }
    s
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
        assert!(e.message.contains("PosX"), "{e}");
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
}
