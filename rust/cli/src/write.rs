//! Writing run tables: the format comes from the file suffix. CSV and Parquet
//! put the moments in FILE and the events and sampled paths beside it
//! (FILE_STEM.events.EXT, FILE_STEM.paths.EXT, FILE_STEM.histograms.EXT,
//! FILE_STEM.profiles.EXT); JSON
//! holds all in one object.

use parquet::basic::{IntType, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use stochpore_core::ensemble::{ColumnData, Table, Tables};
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

/// Write all tables; returns the files written.
pub fn write_tables(
    tables: &Tables,
    plan: &serde_json::Value,
    path: &Path,
) -> Result<Vec<PathBuf>> {
    let fmt = format_of(path)?;
    if fmt == Format::Json {
        let doc = serde_json::json!({
            "plan": plan,
            "moments": json_columns(&tables.moments),
            "events": json_columns(&tables.events),
            "paths": json_columns(&tables.paths),
            "histograms": json_columns(&tables.histograms),
            "profiles": json_columns(&tables.profiles),
        });
        let text = serde_json::to_string_pretty(&doc).map_err(|e| out_err(path, e))?;
        std::fs::write(path, text).map_err(|e| out_err(path, e))?;
        return Ok(vec![path.to_path_buf()]);
    }
    let mut written = Vec::new();
    let parts = [
        (&tables.moments, path.to_path_buf()),
        (&tables.events, sibling(path, "events")),
        (&tables.paths, sibling(path, "paths")),
        (&tables.histograms, sibling(path, "histograms")),
        (&tables.profiles, sibling(path, "profiles")),
    ];
    for (i, (table, p)) in parts.into_iter().enumerate() {
        if i > 0 && table.rows() == 0 {
            continue;
        }
        match fmt {
            Format::Csv => write_csv(table, &p)?,
            _ => write_parquet(table, &p)?,
        }
        written.push(p);
    }
    Ok(written)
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

pub fn write_csv(t: &Table, path: &Path) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| out_err(path, e))?;
    let mut w = std::io::BufWriter::new(f);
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
    w.write_all(text.as_bytes()).map_err(|e| out_err(path, e))?;
    w.flush().map_err(|e| out_err(path, e))
}

pub fn write_parquet(t: &Table, path: &Path) -> Result<()> {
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
