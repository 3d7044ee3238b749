//! CSV text as the canonical files are written: one header, `\n` line ends, and each cell
//! formatted by its writer (fixed decimals), so the same values always give the same bytes.

use std::fmt::{Display, Write as _};

/// A CSV table being written to memory, one cell at a time.
pub struct Table {
    w: csv::Writer<Vec<u8>>,
    cell: String,
}

impl Table {
    /// A table whose first line is `header`.
    pub fn new(header: &[&str]) -> Table {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        w.write_record(header).expect("writing to memory");
        Table {
            w,
            cell: String::new(),
        }
    }

    /// Appends one cell to the current row: `format_args!("{x:.6}")` for a fixed precision.
    pub fn cell(&mut self, v: impl Display) -> &mut Table {
        self.cell.clear();
        let _ = write!(self.cell, "{v}");
        self.w.write_field(&self.cell).expect("writing to memory");
        self
    }

    /// Ends the current row.
    pub fn end_row(&mut self) {
        self.w
            .write_record(None::<&[u8]>)
            .expect("writing to memory");
    }

    /// Appends a whole row of already formatted cells.
    pub fn row<I, C>(&mut self, cells: I)
    where
        I: IntoIterator<Item = C>,
        C: AsRef<[u8]>,
    {
        self.w.write_record(cells).expect("writing to memory");
    }

    /// The table's bytes.
    pub fn finish(self) -> Vec<u8> {
        self.w.into_inner().expect("writing to memory")
    }

    /// The table as text (every cell written was text).
    pub fn into_string(self) -> String {
        String::from_utf8(self.finish()).expect("cells are UTF-8")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_and_rows_give_one_line_each_after_the_header() {
        let mut t = Table::new(&["time", "x"]);
        t.cell(format_args!("{:.3}", 1.0f64))
            .cell(format_args!("{:.1}", -2.26f64));
        t.end_row();
        t.row(["3", "4"]);
        assert_eq!(t.into_string(), "time,x\n1.000,-2.3\n3,4\n");
    }

    #[test]
    fn a_cell_with_a_comma_or_quote_is_quoted() {
        let mut t = Table::new(&["a"]);
        t.cell("x,\"y\"").end_row();
        assert_eq!(t.into_string(), "a\n\"x,\"\"y\"\"\"\n");
    }
}
