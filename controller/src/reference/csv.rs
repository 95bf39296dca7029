//! A reference given as samples: one CSV row per control period, row `k` at `t_k = k·T`.
//!
//! ```text
//! q_d1,q_d2,qdot_d1,qdot_d2,qddot_d1,qddot_d2
//! 0.2,2,0,0,4.2,-3
//! …
//! ```
//!
//! The header is required (it says which column is which); lines that are empty or start with
//! `#` are skipped; every value must be a finite number. In a scenario file:
//!
//! ```toml
//! [reference]
//! kind = "csv"
//! path = "reference.csv"   # relative to the scenario file; or `data = """…"""` inline
//! ```
//!
//! Over the wire (and in reports) the samples travel inline as `data`, written in round-trip
//! form, so the controller on another host samples the very same numbers.

use std::fmt::Write as _;

use serde::Serialize;
use slidewire_plant::Vec2;

use super::{ReferenceError, ReferenceSample};

/// The header line a reference CSV must start with.
pub const CSV_HEADER: &str = "q_d1,q_d2,qdot_d1,qdot_d2,qddot_d1,qddot_d2";

/// The rows of a CSV reference and the period they are sampled at.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvReference {
    period_s: f64,
    rows: Vec<[f64; 6]>,
}

impl CsvReference {
    /// Rows `[q_d1, q_d2, q̇_d1, q̇_d2, q̈_d1, q̈_d2]`, one per period of `period_s`.
    pub fn new(period_s: f64, rows: Vec<[f64; 6]>) -> Result<Self, ReferenceError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(ReferenceError::new("control_period_s", "must be finite and > 0"));
        }
        if rows.is_empty() {
            return Err(ReferenceError::new("reference", "the CSV has no rows"));
        }
        for (k, row) in rows.iter().enumerate() {
            if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                let column = CSV_HEADER.split(',').nth(j).unwrap_or("?");
                return Err(ReferenceError::new(
                    "reference",
                    format!("row {k}, column {column}: {} is not a finite number", row[j]),
                ));
            }
        }
        Ok(Self { period_s, rows })
    }

    /// Parses CSV text (see the module docs) sampled at `period_s`.
    pub fn parse(text: &str, period_s: f64) -> Result<Self, ReferenceError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        match lines.next() {
            Some((_, header)) if header.replace(' ', "") == CSV_HEADER => {}
            Some((n, header)) => {
                return Err(ReferenceError::new(
                    "reference",
                    format!("CSV line {n}: the header is `{header}`; it must be `{CSV_HEADER}`"),
                ));
            }
            None => return Err(ReferenceError::new("reference", "the CSV is empty")),
        }
        let mut rows = Vec::new();
        for (n, line) in lines {
            let mut row = [0.0; 6];
            let mut fields = line.split(',');
            for (j, column) in CSV_HEADER.split(',').enumerate() {
                let field = fields.next().map(str::trim).ok_or_else(|| {
                    ReferenceError::new("reference", format!("CSV line {n}: no {column} value"))
                })?;
                row[j] = field.parse().map_err(|_| {
                    ReferenceError::new(
                        "reference",
                        format!("CSV line {n}, column {column}: `{field}` is not a number"),
                    )
                })?;
            }
            if fields.next().is_some() {
                return Err(ReferenceError::new(
                    "reference",
                    format!("CSV line {n}: more than the 6 columns of `{CSV_HEADER}`"),
                ));
            }
            rows.push(row);
        }
        Self::new(period_s, rows)
    }

    /// The CSV text: the header and every row, floats in round-trip form.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(self.rows.len() * 64 + CSV_HEADER.len() + 1);
        out.push_str(CSV_HEADER);
        out.push('\n');
        for row in &self.rows {
            let [a, b, c, d, e, f] = row;
            let _ = writeln!(out, "{a},{b},{c},{d},{e},{f}");
        }
        out
    }

    /// The period the rows are sampled at, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows.len()
    }

    /// The row of the sample nearest `t_s` (`k = round(t / T)`): exact at every `t_k`. Before
    /// the first row or past the last, the first or last row (a scenario's checks make sure a
    /// run never asks past the last).
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let k = (t_s / self.period_s).round();
        let last = self.rows.len().saturating_sub(1);
        let k = if k.is_finite() && k > 0.0 { (k as usize).min(last) } else { 0 };
        let [a, b, c, d, e, f] = self.rows.get(k).copied().unwrap_or([0.0; 6]);
        ReferenceSample { q: Vec2::new(a, b), qdot: Vec2::new(c, d), qddot: Vec2::new(e, f) }
    }
}

impl Serialize for CsvReference {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct as _;
        let mut st = s.serialize_struct("CsvReference", 1)?;
        st.serialize_field("data", &self.to_csv())?;
        st.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_bit_for_bit() {
        let rows = vec![[0.1, 1.0 / 3.0, -2.5e-9, 7.0, f64::MIN_POSITIVE, -0.0]; 3];
        let table = CsvReference::new(1e-3, rows).unwrap();
        let again = CsvReference::parse(&table.to_csv(), 1e-3).unwrap();
        assert_eq!(again, table);
        assert_eq!(again.sample(2e-3).q[1].to_bits(), (1.0f64 / 3.0).to_bits());
    }

    #[test]
    fn rows_are_indexed_by_sample() {
        let rows = (0..10).map(|k| [k as f64, 0.0, 0.0, 0.0, 0.0, 0.0]).collect();
        let table = CsvReference::new(1e-3, rows).unwrap();
        for k in 0..10u32 {
            assert_eq!(table.sample(f64::from(k) * 1e-3).q[0], f64::from(k));
        }
        assert_eq!(table.sample(1.0).q[0], 9.0);
    }

    #[test]
    fn bad_text_is_refused_with_its_line() {
        let err = |text: &str| CsvReference::parse(text, 1e-3).unwrap_err().reason;
        assert!(err("q1,q2\n1,2\n").contains("header"));
        assert!(err(&format!("{CSV_HEADER}\n1,2,3,4,5\n")).contains("line 2: no qddot_d2"));
        assert!(err(&format!("{CSV_HEADER}\n1,2,3,4,5,x\n")).contains("line 2, column qddot_d2"));
        assert!(err(&format!("{CSV_HEADER}\n1,2,3,4,5,6,7\n")).contains("more than"));
        assert!(err(&format!("{CSV_HEADER}\n1,2,3,NaN,5,6\n")).contains("qdot_d2"));
        assert!(err(&format!("{CSV_HEADER}\n")).contains("no rows"));
        let ok = format!("# made by hand\n{CSV_HEADER}\n\n1, 2, 3, 4, 5, 6\n");
        assert_eq!(CsvReference::parse(&ok, 1e-3).unwrap().rows(), 1);
    }
}
