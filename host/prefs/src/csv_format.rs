//! The CSV reader: a header naming the columns, then one judgment per record.
//!
//! The input is read whole so that errors can point at the line and column of the offending
//! field (the csv crate reports only where a record starts).

use std::io::BufRead;

use super::{Builder, DatasetError, Field, Parsed, Problem, utf8};

const BOM: &[u8] = "\u{feff}".as_bytes();

/// Maps byte offsets of the input to 1-based (line, character column).
struct Positions<'a> {
    body: &'a [u8],
    /// 1 if a byte-order mark was stripped (it occupies a column of line 1).
    bom: usize,
}

impl Positions<'_> {
    /// Offset of the start of field `index` of the record starting at `start` (scanning the
    /// raw text, honouring quotes); the record's end if it has fewer fields.
    fn field_start(&self, start: usize, index: usize) -> usize {
        let rest = self.body.get(start..).unwrap_or_default();
        let mut field = 0;
        let mut quoted = false;
        for (i, &c) in rest.iter().enumerate() {
            if field == index {
                return start + i;
            }
            match c {
                b'"' => quoted = !quoted,
                b',' if !quoted => field += 1,
                b'\n' | b'\r' if !quoted => return start + i,
                _ => {}
            }
        }
        self.body.len()
    }

    fn line_col(&self, line: usize, start: usize, offset: usize) -> (usize, usize) {
        let before = self.body.get(start..offset).unwrap_or_default();
        let newlines = before.split(|&c| c == b'\n').count() - 1;
        let head = self.body.get(..offset).unwrap_or_default();
        let line_start = head.iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1);
        let text = head.get(line_start..).unwrap_or_default();
        let mut col = String::from_utf8_lossy(text).chars().count() + 1;
        let line = line + newlines;
        if line == 1 {
            col += self.bom;
        }
        (line, col)
    }
}

fn blank(rec: &csv::ByteRecord) -> bool {
    rec.len() == 1
        && rec
            .get(0)
            .is_some_and(|f| f.iter().all(u8::is_ascii_whitespace))
}

/// Where a record starts: (1-based line, byte offset). The csv crate reports the position
/// before any blank lines it skipped, so step over those.
fn record_start(rec: &csv::ByteRecord, body: &[u8]) -> (usize, usize) {
    let (mut line, mut byte) = rec.position().map_or((1, 0), |p| {
        (
            usize::try_from(p.line()).unwrap_or(usize::MAX),
            usize::try_from(p.byte()).unwrap_or(usize::MAX),
        )
    });
    while let Some(&c) = body.get(byte) {
        match c {
            b'\n' => line = line.saturating_add(1),
            b'\r' => {}
            _ => break,
        }
        byte += 1;
    }
    (line, byte)
}

/// Reads CSV from `reader` into `b`.
pub(super) fn read(mut reader: impl BufRead, b: &mut Builder) -> Result<(), DatasetError> {
    let mut data = Vec::new();
    reader.read_to_end(&mut data).map_err(|e| b.io(e))?;
    let (bom, body) = match data.strip_prefix(BOM) {
        Some(rest) => (1, rest),
        None => (0, data.as_slice()),
    };
    let pos = Positions { body, bom };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(body);
    let mut rec = csv::ByteRecord::new();
    if !next_record(&mut rdr, &mut rec, &pos, b)? {
        return Ok(());
    }
    let columns = read_header(&rec, &pos, b)?;
    while next_record(&mut rdr, &mut rec, &pos, b)? {
        read_record(&rec, &columns, &pos, b)?;
    }
    Ok(())
}

/// Reads the next non-blank record into `rec`; `false` at the end of the input. A malformed
/// record is fatal, reported at the position the csv crate gives.
fn next_record(
    rdr: &mut csv::Reader<&[u8]>,
    rec: &mut csv::ByteRecord,
    pos: &Positions<'_>,
    b: &Builder,
) -> Result<bool, DatasetError> {
    loop {
        match rdr.read_byte_record(rec) {
            Ok(false) => return Ok(false),
            Ok(true) if blank(rec) => {}
            Ok(true) => return Ok(true),
            Err(e) => {
                let (line, col) = e.position().map_or((1, 1), |p| {
                    let line = usize::try_from(p.line()).unwrap_or(usize::MAX);
                    let byte = usize::try_from(p.byte()).unwrap_or(usize::MAX);
                    pos.line_col(line, byte, byte)
                });
                return Err(b.fatal(
                    line,
                    col,
                    Problem::Csv {
                        message: e.to_string(),
                    },
                ));
            }
        }
    }
}

/// The columns named by the header record `rec`. Unknown, duplicate or non-UTF-8 names are
/// fatal at the offending name, then a missing required column at the header's start.
fn read_header(
    rec: &csv::ByteRecord,
    pos: &Positions<'_>,
    b: &Builder,
) -> Result<Vec<Field>, DatasetError> {
    let (hline, hstart) = record_start(rec, pos.body);
    let mut columns: Vec<Field> = Vec::with_capacity(rec.len());
    for (i, raw) in rec.iter().enumerate() {
        let (line, col) = pos.line_col(hline, hstart, pos.field_start(hstart, i));
        let name = utf8(raw)
            .map_err(|_| b.fatal(line, col, Problem::NotUtf8))?
            .trim();
        let Some(c) = Field::from_name(name) else {
            return Err(b.fatal(
                line,
                col,
                Problem::UnknownColumn {
                    column: name.to_string(),
                },
            ));
        };
        if columns.contains(&c) {
            return Err(b.fatal(line, col, Problem::DuplicateColumn { column: c.name() }));
        }
        columns.push(c);
    }
    for required in [Field::Preferred, Field::Rejected] {
        if !columns.contains(&required) {
            return Err(b.fatal(
                hline,
                1 + pos.bom * usize::from(hline == 1),
                Problem::MissingColumn {
                    column: required.name(),
                },
            ));
        }
    }
    Ok(columns)
}

/// Adds the judgment of data record `rec` to `b`, or hands `b` the problem (a wrong field
/// count, or a bad field) at its line and column, for `b` to skip or make fatal.
fn read_record(
    rec: &csv::ByteRecord,
    columns: &[Field],
    pos: &Positions<'_>,
    b: &mut Builder,
) -> Result<(), DatasetError> {
    let (line, start) = record_start(rec, pos.body);
    let at = |field: usize| pos.line_col(line, start, pos.field_start(start, field));
    if rec.len() != columns.len() {
        let (l, c) = at(columns.len().min(rec.len()));
        return b.reject(
            l,
            c,
            Problem::FieldCount {
                expected: columns.len(),
                found: rec.len(),
            },
        );
    }
    match parse_record(rec, columns) {
        Ok(row) => b.add(Parsed {
            line,
            preferred: &row.preferred,
            rejected: &row.rejected,
            tie: row.tie,
            annotator: row.annotator,
            time_s: row.time_s,
            id: row.id,
        }),
        Err((field, problem)) => {
            let (l, c) = at(field);
            b.reject(l, c, problem)
        }
    }
}

/// One record's fields, events borrowing from the record.
#[derive(Default)]
struct Row<'r> {
    preferred: Vec<&'r str>,
    rejected: Vec<&'r str>,
    tie: bool,
    annotator: Option<String>,
    time_s: Option<f64>,
    id: Option<String>,
}

/// The judgment of one record, or the index of the bad field and what is wrong with it.
fn parse_record<'r>(
    rec: &'r csv::ByteRecord,
    columns: &[Field],
) -> Result<Row<'r>, (usize, Problem)> {
    let mut p = Row::default();
    for (i, (raw, &col)) in rec.iter().zip(columns).enumerate() {
        let text = utf8(raw).map_err(|_| (i, Problem::NotUtf8))?;
        let wrong = |expected: &'static str| {
            (
                i,
                Problem::WrongValue {
                    field: col.name(),
                    expected,
                    found: format!("{text:?}"),
                },
            )
        };
        let t = text.trim();
        match col {
            Field::Preferred => p.preferred.extend(text.split_whitespace()),
            Field::Rejected => p.rejected.extend(text.split_whitespace()),
            Field::Tie => {
                p.tie = match t.to_ascii_lowercase().as_str() {
                    "" | "false" | "0" => false,
                    "true" | "1" => true,
                    _ => return Err(wrong("true, false, 1, 0 or an empty cell")),
                };
            }
            Field::Annotator => p.annotator = (!t.is_empty()).then(|| t.to_string()),
            Field::TimeS => {
                if !t.is_empty() {
                    let seconds = "a non-negative number of seconds or an empty cell";
                    match t.parse::<f64>() {
                        Ok(v) if v.is_finite() && v >= 0.0 => p.time_s = Some(v),
                        _ => return Err(wrong(seconds)),
                    }
                }
            }
            Field::Id => p.id = (!t.is_empty()).then(|| t.to_string()),
        }
    }
    Ok(p)
}
