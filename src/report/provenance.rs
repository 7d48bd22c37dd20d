//! "How these numbers were produced", as both reports write it: what every row of the
//! report shares, in one sentence per setting; a table of the settings that differ between
//! rows; and where each number lives in the cache and beside the document.

use crate::report::document::{Block, Table};

/// One setting of the rows a report describes: its name and its value in each row.
pub struct Setting {
    /// Its name (a column header when it differs between rows).
    pub name: String,
    /// Its value in each row, in row order.
    pub values: Vec<String>,
}

impl Setting {
    /// A setting named `name` with `values`, one per row.
    pub fn new(name: &str, values: Vec<String>) -> Setting {
        Setting {
            name: name.to_string(),
            values,
        }
    }
}

/// What produced a report's numbers.
pub struct Provenance<'a> {
    /// What each row is ("Design").
    pub row: &'a str,
    /// The rows' names.
    pub rows: Vec<String>,
    /// Every setting, with its value per row: shared ones are said once, the others tabled.
    pub settings: Vec<Setting>,
    /// What each instance of the report's tables is ("model", "trial").
    pub instance: &'a str,
    /// The files beside the document, as (what, stem): `trials` → `trials.csv` / `.parquet`.
    pub files: Vec<(&'a str, &'a str)>,
}

impl Provenance<'_> {
    /// The section's blocks.
    pub fn blocks(self) -> Vec<Block> {
        let (shared, differ): (Vec<Setting>, Vec<Setting>) = self
            .settings
            .into_iter()
            .partition(|s| s.values.windows(2).all(|w| w[0] == w[1]));
        let mut blocks = vec![Block::Heading("How these numbers were produced".into())];
        if !shared.is_empty() {
            let mut said: Vec<String> = shared
                .iter()
                .filter_map(|s| Some(format!("{}: {}", s.name, s.values.first()?)))
                .collect();
            if !differ.is_empty() {
                said.push("the rest as below".into());
            }
            blocks.push(Block::Paragraph(format!(
                "Every {} shares these settings — {}.",
                self.row.to_lowercase(),
                said.join("; ")
            )));
        }
        if !differ.is_empty() {
            let mut header = vec![self.row.to_string()];
            header.extend(differ.iter().map(|s| s.name.clone()));
            let rows = self
                .rows
                .iter()
                .enumerate()
                .map(|(i, name)| {
                    let mut r = vec![name.clone()];
                    r.extend(differ.iter().map(|s| s.values[i].clone()));
                    r
                })
                .collect();
            blocks.push(Block::Table(Table::new(header, rows)));
        }
        let files: Vec<String> = self
            .files
            .iter()
            .map(|(what, stem)| format!("{what} in `{stem}.csv` / `.parquet`"))
            .collect();
        blocks.push(Block::Paragraph(format!(
            "Every {i} below names the instance that produced it and its fingerprint (its key in the cache, `cache/v1/ac/<fingerprint>`; the tables show its first 12 digits, the CSV files all 64); `pipe show <pipeline> '<instance>'` prints an instance's record, inputs and log, and `pipe report <pipeline>` rebuilds this report from the cache alone. The numbers are also in files beside this page: {}.",
            files.join(", "),
            i = self.instance,
        )));
        blocks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_settings_are_said_once_and_the_differing_ones_tabled() {
        let blocks = Provenance {
            row: "Design",
            rows: vec!["baseline".into(), "risk data".into()],
            settings: vec![
                Setting::new("epochs", vec!["5".into(), "5".into()]),
                Setting::new("sampler", vec!["fov".into(), "risk".into()]),
            ],
            instance: "model",
            files: vec![("the models", "trials")],
        }
        .blocks();
        let Block::Paragraph(shared) = &blocks[1] else {
            panic!("a paragraph of what is shared")
        };
        assert!(shared.contains("epochs: 5") && !shared.contains("sampler"));
        let Block::Table(t) = &blocks[2] else {
            panic!("a table of what differs")
        };
        assert_eq!(t.header, ["Design", "sampler"]);
        assert_eq!(t.rows[1], ["risk data", "risk"]);
        let Block::Paragraph(files) = &blocks[3] else {
            panic!("where the numbers are")
        };
        assert!(files.contains("`trials.csv`"));
    }
}
