//! Column tables: what a run returns. Python wraps the columns in polars
//! frames; the CLI writes them as CSV, JSON or Parquet.

#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    F64(Vec<f64>),
    U64(Vec<u64>),
    Str(Vec<String>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub data: ColumnData,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub columns: Vec<Column>,
}

impl ColumnData {
    /// The rows `rows`, in that order.
    pub fn take(&self, rows: &[usize]) -> ColumnData {
        match self {
            ColumnData::F64(v) => ColumnData::F64(rows.iter().map(|&i| v[i]).collect()),
            ColumnData::U64(v) => ColumnData::U64(rows.iter().map(|&i| v[i]).collect()),
            ColumnData::Str(v) => ColumnData::Str(rows.iter().map(|&i| v[i].clone()).collect()),
        }
    }
}

impl Table {
    pub fn push(&mut self, name: impl Into<String>, data: ColumnData) {
        self.columns.push(Column {
            name: name.into(),
            data,
        });
    }

    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| match &c.data {
            ColumnData::F64(v) => v.len(),
            ColumnData::U64(v) => v.len(),
            ColumnData::Str(v) => v.len(),
        })
    }

    pub fn column(&self, name: &str) -> Option<&ColumnData> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| &c.data)
    }
}

/// Everything a run produces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tables {
    /// One row per (t, variable): n, mean, std, sem, skew, kurt, min, max, quantiles.
    pub moments: Table,
    /// One row per (t, event): count, n, fraction, sem.
    pub events: Table,
    /// Long form path, t, variable, value of the sampled paths.
    pub paths: Table,
    /// t, variable, bin_lo, bin_hi, count, density, sem (when asked for).
    pub histograms: Table,
    /// Thermal runs with `output.profiles`: one row per (t, shell) with the
    /// shell's Lagrangian coordinate and its T and r statistics.
    pub profiles: Table,
    /// Flow runs with work windows: the plastic-work statistics per window
    /// and t (`flow::work::work_table`).
    pub work: Table,
    /// MLMC runs: per level and target cell (and event) the samples, cost
    /// and the mean and variance of P_l and Y_l = P_l - P_{l-1}.
    pub levels: Table,
    /// MLMC runs: per target quantity the estimate, its standard error,
    /// bias estimate, eps and the fitted rates alpha, beta, gamma.
    pub mlmc: Table,
}
