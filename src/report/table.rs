//! Tables: named columns of numbers or text, written as `<name>.csv` and `<name>.parquet`
//! with polars.

use std::fs::File;
use std::path::Path;

use anyhow::Context as _;
use polars::prelude::{Column, CsvWriter, DataFrame, ParquetWriter, SerWriter as _};

/// One column's values.
pub enum Values {
    /// Numbers (NaN for a missing value).
    Num(Vec<f64>),
    /// Text.
    Text(Vec<String>),
}

/// Writes numeric `columns` (equal lengths) to `dir/<name>.csv` and `dir/<name>.parquet`.
pub fn write_table(dir: &Path, name: &str, columns: Vec<(&str, Vec<f64>)>) -> anyhow::Result<()> {
    write_columns(
        dir,
        name,
        columns
            .into_iter()
            .map(|(n, v)| (n, Values::Num(v)))
            .collect(),
    )
}

/// Writes `columns` of numbers or text (equal lengths) to `dir/<name>.{csv,parquet}`.
pub fn write_columns<S: AsRef<str>>(
    dir: &Path,
    name: &str,
    columns: Vec<(S, Values)>,
) -> anyhow::Result<()> {
    let cols: Vec<Column> = columns
        .into_iter()
        .map(|(n, v)| match v {
            Values::Num(v) => Column::new(n.as_ref().into(), v),
            Values::Text(v) => Column::new(n.as_ref().into(), v),
        })
        .collect();
    let mut df = DataFrame::new_infer_height(cols)
        .with_context(|| format!("failed to build table `{name}`"))?;
    let csv = dir.join(format!("{name}.csv"));
    CsvWriter::new(
        File::create(&csv).with_context(|| format!("failed to create {}", csv.display()))?,
    )
    .finish(&mut df)
    .with_context(|| format!("failed to write {}", csv.display()))?;
    let pq = dir.join(format!("{name}.parquet"));
    ParquetWriter::new(
        File::create(&pq).with_context(|| format!("failed to create {}", pq.display()))?,
    )
    .finish(&mut df)
    .with_context(|| format!("failed to write {}", pq.display()))?;
    Ok(())
}

/// Writes the table of `csv` (a header row, columns of numbers or text as polars infers
/// them) as Parquet at `parquet`.
pub fn csv_to_parquet(csv: &Path, parquet: &Path) -> anyhow::Result<()> {
    use polars::prelude::{CsvReadOptions, SerReader as _};
    let mut df = CsvReadOptions::default()
        .with_has_header(true)
        .try_into_reader_with_file_path(Some(csv.to_path_buf()))
        .and_then(|r| r.finish())
        .with_context(|| format!("failed to read {} as a table", csv.display()))?;
    ParquetWriter::new(
        File::create(parquet).with_context(|| format!("failed to create {}", parquet.display()))?,
    )
    .finish(&mut df)
    .with_context(|| format!("failed to write {}", parquet.display()))?;
    Ok(())
}
