//! The figures as data — tables, documents of titled tables, charts — and the writers that
//! render any of them: CSV, markdown, PNG. The figure builders ([`super::figures`]) never
//! format or write; the writers know nothing of experiments.

use crate::error::{At, Result};
use crate::plot::{render, Chart};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Text as given.
    Text(String),
    /// A number, printed in full (`NaN` for NaN).
    Num(f64),
    /// A count.
    Int(u64),
    /// A number with this many decimals.
    Fixed(f64, usize),
    /// A mean and its 95 % half-width, both with this many decimals (`m ± h`).
    MeanCi(f64, f64, usize),
    /// An estimate and its interval, all with this many decimals (`v [lo, hi]`).
    Interval(f64, f64, f64, usize),
    /// Nothing: an empty CSV field, `–` in markdown.
    Missing,
}

impl Cell {
    /// An estimate with this many decimals: its interval where it has one (`v [lo, hi]`), the
    /// value alone where the bounds are NaN (too few seeds), nothing where the value is NaN.
    pub fn estimate((v, lo, hi): (f64, f64, f64), digits: usize) -> Cell {
        if v.is_nan() {
            Cell::Missing
        } else if lo.is_nan() || hi.is_nan() {
            Cell::Fixed(v, digits)
        } else {
            Cell::Interval(v, lo, hi, digits)
        }
    }

    /// A text cell.
    pub fn text(s: impl Into<String>) -> Cell {
        Cell::Text(s.into())
    }

    fn csv(&self) -> String {
        match self {
            Cell::Missing => String::new(),
            other => other.markdown(),
        }
    }

    fn markdown(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Num(v) => format!("{v}"),
            Cell::Int(n) => n.to_string(),
            Cell::Fixed(v, p) => format!("{v:.p$}"),
            Cell::MeanCi(m, h, p) => format!("{m:.p$} ± {h:.p$}"),
            Cell::Interval(v, lo, hi, p) => {
                format!("{v:.p$} [{}, {}]", bound(*lo, *p), bound(*hi, *p))
            }
            Cell::Missing => "–".into(),
        }
    }
}

/// An interval's bound with `p` decimals, or with as many more (up to 9) as it takes to
/// keep its sign: whether an interval includes 0 is the claims' test (claims.md, the README's
/// tables read the printed cells), so 0.0004 must not print as `0.000` nor -0.0004 as `-0.000`.
/// A bound still zero at 9 decimals is floating-point noise around 0 (0.6 − 0.6 over a
/// bootstrap) and prints as `0` with `p` decimals, without a sign. A table asking for more
/// than 9 decimals gets them.
fn bound(x: f64, p: usize) -> String {
    let nonzero = |s: &String| s.bytes().any(|b| b.is_ascii_digit() && b != b'0');
    (p..=p.max(9))
        .map(|d| format!("{x:.d$}"))
        .find(nonzero)
        .unwrap_or_else(|| format!("{:.p$}", 0.0))
}

/// How a markdown column is aligned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// Text.
    Left,
    /// Numbers.
    Right,
}

/// A table: named columns and rows of cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names with their markdown alignment.
    pub columns: Vec<(String, Align)>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(columns: &[(&str, Align)]) -> Table {
        Table {
            columns: columns.iter().map(|(n, a)| (n.to_string(), *a)).collect(),
            rows: Vec::new(),
        }
    }

    /// An empty table whose columns are named by a CSV header line (alignment: text).
    pub fn with_header(header: &str) -> Table {
        Table {
            columns: header
                .split(',')
                .map(|n| (n.to_string(), Align::Left))
                .collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn push(&mut self, row: Vec<Cell>) {
        self.rows.push(row);
    }

    /// The table as CSV: a header line, then one line per row.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        let names: Vec<&str> = self.columns.iter().map(|(n, _)| n.as_str()).collect();
        s.push_str(&names.join(","));
        s.push('\n');
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(Cell::csv).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// The table in markdown (header, alignment row, rows).
    pub fn to_markdown(&self) -> String {
        let line = |cells: Vec<String>| format!("| {} |\n", cells.join(" | "));
        let mut s = line(self.columns.iter().map(|(n, _)| n.clone()).collect());
        s.push_str(&line(
            self.columns
                .iter()
                .map(|(_, a)| match a {
                    Align::Left => "---".to_string(),
                    Align::Right => "---:".to_string(),
                })
                .collect(),
        ));
        for r in &self.rows {
            s.push_str(&line(r.iter().map(Cell::markdown).collect()));
        }
        s
    }
}

/// A part of a document: an optional `##` heading, an optional paragraph, a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// `## heading`.
    pub heading: Option<String>,
    /// Text before the table.
    pub text: Option<String>,
    /// The table.
    pub table: Table,
}

/// A markdown document: a `#` title and sections.
#[derive(Debug, Clone, PartialEq)]
pub struct Doc {
    /// The title.
    pub title: String,
    /// The sections, in order.
    pub sections: Vec<Section>,
}

impl Doc {
    /// The document in markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("# {}\n", self.title);
        for sec in &self.sections {
            if let Some(h) = &sec.heading {
                let _ = write!(s, "\n## {h}\n");
            }
            if let Some(t) = &sec.text {
                let _ = write!(s, "\n{t}\n");
            }
            s.push('\n');
            s.push_str(&sec.table.to_markdown());
        }
        s
    }
}

/// What a file holds.
#[derive(Debug, Clone)]
pub enum Content {
    /// A table, as CSV.
    Csv(Table),
    /// A document, as markdown.
    Markdown(Doc),
    /// A chart, as a 900 × 600 PNG.
    Png(Chart),
}

/// One output file of a collection: its name in the experiment's directory and its content.
#[derive(Debug, Clone)]
pub struct Output {
    /// File name.
    pub file: String,
    /// Content.
    pub content: Content,
}

impl Output {
    /// A CSV file.
    pub fn csv(file: &str, t: Table) -> Output {
        Output {
            file: file.into(),
            content: Content::Csv(t),
        }
    }

    /// A markdown file.
    pub fn markdown(file: &str, d: Doc) -> Output {
        Output {
            file: file.into(),
            content: Content::Markdown(d),
        }
    }

    /// A PNG file.
    pub fn png(file: impl Into<String>, c: Chart) -> Output {
        Output {
            file: file.into(),
            content: Content::Png(c),
        }
    }

    /// Renders the output into `dir` and returns the path written.
    pub fn write(&self, dir: &Path) -> Result<PathBuf> {
        let path = dir.join(&self.file);
        match &self.content {
            Content::Csv(t) => std::fs::write(&path, t.to_csv()).at(&path)?,
            Content::Markdown(d) => std::fs::write(&path, d.to_markdown()).at(&path)?,
            Content::Png(c) => render(&path, c, 900, 600)?,
        }
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        let mut t = Table::new(&[("method", Align::Left), ("P1", Align::Right)]);
        t.push(vec![Cell::text("A"), Cell::MeanCi(1.234, 0.5, 2)]);
        t.push(vec![Cell::text("B"), Cell::Missing]);
        t
    }

    #[test]
    fn one_table_renders_as_csv_and_markdown() {
        let t = table();
        assert_eq!(t.to_csv(), "method,P1\nA,1.23 ± 0.50\nB,\n");
        assert_eq!(
            t.to_markdown(),
            "| method | P1 |\n| --- | ---: |\n| A | 1.23 ± 0.50 |\n| B | – |\n"
        );
        let mut n = Table::with_header("x,y");
        n.push(vec![Cell::Num(f64::NAN), Cell::Int(3)]);
        n.push(vec![Cell::Num(0.1), Cell::Fixed(2.5, 0)]);
        assert_eq!(n.to_csv(), "x,y\nNaN,3\n0.1,2\n");
    }

    #[test]
    fn an_interval_bound_keeps_its_sign() {
        let cell = |lo, hi| Cell::Interval(0.006, lo, hi, 3).markdown();
        assert_eq!(cell(0.0123, 0.0456), "0.006 [0.012, 0.046]");
        assert_eq!(cell(0.0004, 0.012), "0.006 [0.0004, 0.012]");
        assert_eq!(cell(-0.00004, 0.012), "0.006 [-0.00004, 0.012]");
        assert_eq!(cell(0.0, 0.012), "0.006 [0.000, 0.012]");
        assert_eq!(cell(1e-12, 0.012), "0.006 [0.000, 0.012]");
        assert_eq!(cell(-1e-17, 0.012), "0.006 [0.000, 0.012]");
        assert_eq!(cell(-0.0004, 0.012), "0.006 [-0.0004, 0.012]");
        let fine = Cell::Interval(0.5, 3e-10, 0.75, 10).markdown();
        assert_eq!(fine, "0.5000000000 [0.0000000003, 0.7500000000]");
    }

    #[test]
    fn a_document_is_title_sections_and_tables() {
        let d = Doc {
            title: "T".into(),
            sections: vec![
                Section {
                    heading: Some("a".into()),
                    text: None,
                    table: table(),
                },
                Section {
                    heading: None,
                    text: Some("line one\nline two.".into()),
                    table: Table::new(&[("x", Align::Left)]),
                },
            ],
        };
        assert_eq!(
            d.to_markdown(),
            "# T\n\n## a\n\n| method | P1 |\n| --- | ---: |\n| A | 1.23 ± 0.50 |\n| B | – |\n\
             \nline one\nline two.\n\n| x |\n| --- |\n"
        );
    }
}
