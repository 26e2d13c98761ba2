//! One noise-free path of a scene, recording only what a plan-time probe
//! needs (the shell pilots, the expected step count), and its mean series.

use crate::ensemble::table::{ColumnData, Table};
use crate::scene::schema::{NoiseSpec, Scene, Var};

/// `scene` without noise, one path, recording the means of `vars` only.
pub fn quiet(scene: &Scene, vars: Vec<Var>) -> Scene {
    let mut s = scene.clone();
    s.noise = NoiseSpec::default();
    s.ensemble = Default::default();
    s.ensemble.paths = 1;
    s.description = None;
    let o = &mut s.output;
    o.variables = vars;
    o.quantiles.clear();
    o.histogram_bins = 0;
    o.histogram_range.clear();
    o.profiles = false;
    o.sample_paths = 0;
    s
}

/// The mean column of `var`'s rows of a moments table, in time order.
pub fn means(t: &Table, var: &str) -> Vec<f64> {
    let (Some(ColumnData::Str(v)), Some(ColumnData::F64(m))) =
        (t.column("variable"), t.column("mean"))
    else {
        return Vec::new();
    };
    v.iter()
        .zip(m)
        .filter(|(name, _)| name.as_str() == var)
        .map(|(_, &x)| x)
        .collect()
}
