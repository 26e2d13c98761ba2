//! The one writer of tables: the format comes from the file suffix. CSV and
//! Parquet put the first table in FILE and each further non-empty one beside
//! it as FILE_STEM.NAME.EXT (events, paths, histograms, profiles, target,
//! work); JSON holds all in one object, with the plan.

use parquet::basic::{IntType, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use stochpore_core::ensemble::{ColumnData, Table};
use stochpore_core::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Csv,
    Json,
    Parquet,
}

pub fn format_of(path: &Path) -> Result<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(Format::Csv),
        Some("json") => Ok(Format::Json),
        Some("parquet") | Some("pq") => Ok(Format::Parquet),
        _ => Err(Error::invalid(
            "--out",
            path.display(),
            "the output format comes from the suffix: .csv, .parquet or .json",
        )),
    }
}

/// FILE_STEM.NAME.EXT beside `path`.
pub fn sibling(path: &Path, name: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("");
    path.with_file_name(format!("{stem}.{name}.{ext}"))
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Named tables of a run, the main one (moments) first. `always` is how many
/// leading tables a JSON file holds even when empty (its fixed keys); CSV and
/// Parquet skip every empty table but the first.
pub struct Tables<'a> {
    pub plan: Option<&'a serde_json::Value>,
    pub parts: Vec<(&'static str, &'a Table)>,
    pub always: usize,
}

/// Write the tables; returns the files written.
pub fn write(t: &Tables<'_>, path: &Path) -> Result<Vec<PathBuf>> {
    let fmt = format_of(path)?;
    if fmt == Format::Json {
        let mut doc = serde_json::Map::new();
        if let Some(plan) = t.plan {
            doc.insert("plan".into(), plan.clone());
        }
        for (i, (name, table)) in t.parts.iter().enumerate() {
            if i < t.always || table.rows() > 0 {
                doc.insert((*name).into(), json_columns(table));
            }
        }
        // A single table is its columns, without a wrapper.
        let doc = match (t.plan, t.parts.as_slice()) {
            (None, [(_, table)]) => json_columns(table),
            _ => serde_json::Value::Object(doc),
        };
        let text = serde_json::to_string_pretty(&doc).map_err(|e| out_err(path, e))?;
        std::fs::write(path, text).map_err(|e| out_err(path, e))?;
        return Ok(vec![path.to_path_buf()]);
    }
    let mut written = Vec::new();
    for (i, (name, table)) in t.parts.iter().enumerate() {
        if i > 0 && table.rows() == 0 {
            continue;
        }
        let p = if i == 0 {
            path.to_path_buf()
        } else {
            sibling(path, name)
        };
        if fmt == Format::Csv {
            write_csv(table, &p)?;
        } else {
            write_parquet(table, &p)?;
        }
        written.push(p);
    }
    Ok(written)
}

/// One table in the format of `path`'s suffix.
pub fn write_table(t: &Table, path: &Path) -> Result<()> {
    let one = Tables {
        plan: None,
        parts: vec![("table", t)],
        always: 1,
    };
    write(&one, path).map(|_| ())
}

fn json_columns(t: &Table) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for c in &t.columns {
        // JSON has no NaN: undefined statistics become null.
        let v = match &c.data {
            ColumnData::F64(v) => serde_json::json!(v),
            ColumnData::U64(v) => serde_json::json!(v),
            ColumnData::Str(v) => serde_json::json!(v),
        };
        m.insert(c.name.clone(), v);
    }
    serde_json::Value::Object(m)
}

/// The table as CSV text; floats in shortest round-trip form.
pub fn csv_text(t: &Table) -> String {
    let header: Vec<&str> = t.columns.iter().map(|c| c.name.as_str()).collect();
    let mut text = header.join(",");
    text.push('\n');
    for r in 0..t.rows() {
        let cells: Vec<String> = t
            .columns
            .iter()
            .map(|c| match &c.data {
                ColumnData::F64(v) => format!("{:e}", v[r]),
                ColumnData::U64(v) => v[r].to_string(),
                ColumnData::Str(v) => v[r].to_string(),
            })
            .collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    text
}

fn write_csv(t: &Table, path: &Path) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| out_err(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    w.write_all(csv_text(t).as_bytes())
        .map_err(|e| out_err(path, e))?;
    w.flush().map_err(|e| out_err(path, e))
}

fn write_parquet(t: &Table, path: &Path) -> Result<()> {
    let fields = t
        .columns
        .iter()
        .map(|c| {
            let (physical, logical) = match c.data {
                ColumnData::F64(_) => (PhysicalType::DOUBLE, None),
                ColumnData::U64(_) => (
                    PhysicalType::INT64,
                    Some(LogicalType::Integer(IntType {
                        bit_width: 64,
                        is_signed: false,
                    })),
                ),
                ColumnData::Str(_) => (PhysicalType::BYTE_ARRAY, Some(LogicalType::String)),
            };
            Type::primitive_type_builder(&c.name, physical)
                .with_repetition(Repetition::REQUIRED)
                .with_logical_type(logical)
                .build()
                .map(Arc::new)
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| out_err(path, e))?;
    let schema = Arc::new(
        Type::group_type_builder("table")
            .with_fields(fields)
            .build()
            .map_err(|e| out_err(path, e))?,
    );
    let props = Arc::new(WriterProperties::builder().build());
    let file = std::fs::File::create(path).map_err(|e| out_err(path, e))?;
    let mut writer =
        SerializedFileWriter::new(file, schema, props).map_err(|e| out_err(path, e))?;
    let mut rg = writer.next_row_group().map_err(|e| out_err(path, e))?;
    let mut cols = t.columns.iter();
    while let Some(mut cw) = rg.next_column().map_err(|e| out_err(path, e))? {
        let c = cols
            .next()
            .ok_or_else(|| out_err(path, "schema and columns disagree"))?;
        let r = match &c.data {
            ColumnData::F64(v) => cw.typed::<DoubleType>().write_batch(v, None, None),
            ColumnData::U64(v) => {
                let v: Vec<i64> = v.iter().map(|&x| x as i64).collect();
                cw.typed::<Int64Type>().write_batch(&v, None, None)
            }
            ColumnData::Str(v) => {
                let v: Vec<ByteArray> = v.iter().map(|s| ByteArray::from(s.as_str())).collect();
                cw.typed::<ByteArrayType>().write_batch(&v, None, None)
            }
        };
        r.map_err(|e| out_err(path, e))?;
        cw.close().map_err(|e| out_err(path, e))?;
    }
    rg.close().map_err(|e| out_err(path, e))?;
    writer.close().map_err(|e| out_err(path, e))?;
    Ok(())
}
