//! `stochpore._native`: the pyo3 boundary. It converts types, releases the
//! GIL while a run works, polls for Ctrl-C, and maps the core's errors to the
//! Python exceptions of `stochpore.errors` (in one place: `errors::PyError`). Plans and
//! results cross as dicts; the model of a scene is the core's business.

use numpy::IntoPyArray;
use pyo3::exceptions::PyFileNotFoundError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use stochpore_core::ensemble::Job as _;
use stochpore_core::ensemble::accum::{CellSetup, ChunkAcc, FORMAT_VERSION, Kind, decode, encode};
use stochpore_core::ensemble::checkpoint;
use stochpore_core::ensemble::monitor::{RunHandle, run_job_polled};
use stochpore_core::ensemble::{ColumnData, Control, Table};
use stochpore_core::flow::scene::FlowScene;
use stochpore_core::scene::AnyScene;
use stochpore_core::scene::any_plan::AnyPlan as Job;
use stochpore_core::scene::builtin::{BUILTIN_SCENES, builtin_toml};
use stochpore_core::scene::material::builtin_materials;
use stochpore_core::sweep::Axis;
use stochpore_core::{Error, Overrides, Scene, report};

mod convert;
mod errors;
mod mlmc;

use convert::depythonize_scene;
use errors::{Res, SceneError};

/// A validated scene of either model (see `stochpore.Scene` for the public face).
#[pyclass(name = "NativeScene", frozen, module = "stochpore._native")]
struct NativeScene {
    inner: AnyScene,
    /// The plan its check built: runs apply their overrides to it.
    plan: Job,
}

/// The plan's summary dict.
fn info<'py>(py: Python<'py>, job: &Job, threads: usize) -> Res<Bound<'py, PyAny>> {
    Ok(match job {
        Job::Pore(p) => pythonize::pythonize(py, &p.info(threads))?,
        Job::Flow(p) => pythonize::pythonize(py, &p.info(threads))?,
    })
}

fn threads_arg(threads: Option<usize>) -> Res<usize> {
    match threads {
        Some(0) => {
            Err(SceneError::new_err("threads = 0: must be >= 1 (or None for all cores)").into())
        }
        Some(t) => Ok(t),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

impl NativeScene {
    fn job(&self, paths: Option<u64>, seed: Option<u64>, chunk: Option<u64>) -> Res<Job> {
        Ok(self
            .plan
            .clone()
            .overridden(&Overrides { paths, seed, chunk })?)
    }

    /// The runnable plan: checkpoints and the ranges of paths of
    /// `stochpore.distributed` take either model's.
    fn runnable(&self, p: Option<u64>, s: Option<u64>, c: Option<u64>) -> Res<Job> {
        let job = self.job(p, s, c)?;
        job.check_runnable()?;
        Ok(job)
    }
}

#[pymethods]
impl NativeScene {
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> Res<Self> {
        let (inner, plan) = AnyScene::from_toml_planned(text, origin)?;
        Ok(NativeScene { inner, plan })
    }

    /// A scene file path, or a built-in scene name (the core's rule).
    #[staticmethod]
    fn load(spec: &str) -> Res<Self> {
        match AnyScene::load_planned(spec) {
            Ok((inner, plan)) => Ok(NativeScene { inner, plan }),
            Err(Error::Io { source, path }) if source.kind() == std::io::ErrorKind::NotFound => {
                let msg = format!("{}: no such scene file", path.display());
                Err(PyFileNotFoundError::new_err(msg).into())
            }
            Err(e) => Err(e.into()),
        }
    }

    /// A scene from a dict with the TOML file's layout; `model` picks the model.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> Res<Self> {
        let flow = d.is_instance_of::<PyDict>()
            && d.get_item("model")
                .ok()
                .and_then(|m| m.extract::<String>().ok())
                .is_some_and(|m| m == "flow");
        let (inner, plan) = if flow {
            let scene: FlowScene = depythonize_scene(d)?;
            stochpore_core::flow::validate::resolve(&scene)?;
            let plan = Job::Flow(scene.check_plan()?);
            (AnyScene::Flow(scene), plan)
        } else {
            let scene: Scene = depythonize_scene(d)?;
            let plan = Job::Pore(scene.check_plan()?);
            (AnyScene::Pore(scene), plan)
        };
        Ok(NativeScene { inner, plan })
    }

    /// "pore" or "flow".
    #[getter]
    fn model(&self) -> &'static str {
        match self.inner {
            AnyScene::Pore(_) => "pore",
            AnyScene::Flow(_) => "flow",
        }
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        Ok(pythonize::pythonize(py, &self.inner)?)
    }

    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    #[pyo3(signature = (paths = None, seed = None, threads = None, chunk = None))]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        paths: Option<u64>,
        seed: Option<u64>,
        threads: Option<usize>,
        chunk: Option<u64>,
    ) -> Res<Bound<'py, PyAny>> {
        let threads = threads_arg(threads)?;
        info(py, &self.job(paths, seed, chunk)?, threads)
    }

    /// The plan in words, as `stochpore check` prints it.
    #[pyo3(signature = (paths = None, seed = None, threads = None, chunk = None))]
    fn describe(
        &self,
        paths: Option<u64>,
        seed: Option<u64>,
        threads: Option<usize>,
        chunk: Option<u64>,
    ) -> Res<String> {
        let threads = threads_arg(threads)?;
        Ok(match self.job(paths, seed, chunk)? {
            Job::Pore(p) => report::describe(&p, &p.info(threads)),
            Job::Flow(p) => report::describe_flow(&p.info(threads)),
        })
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

fn table_dict<'py>(py: Python<'py>, t: Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for c in t.columns {
        match c.data {
            ColumnData::F64(v) => d.set_item(c.name, v.into_pyarray(py))?,
            ColumnData::U64(v) => d.set_item(c.name, v.into_pyarray(py))?,
            ColumnData::Str(v) => d.set_item(c.name, PyList::new(py, v)?)?,
        }
    }
    Ok(d)
}

/// The result dict of a run of either model: the plan, the tables (columns
/// each; "work" holds a flow run's work windows, "target" the checked cells
/// of a run with a target) and "stop": how it ended.
fn outcome_dict<'py>(
    py: Python<'py>,
    info: Bound<'py, PyAny>,
    o: stochpore_core::ensemble::Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("plan", info)?;
    let t = o.tables;
    for (name, table) in [
        ("moments", t.moments),
        ("events", t.events),
        ("paths", t.paths),
        ("histograms", t.histograms),
        ("profiles", t.profiles),
        ("work", t.work),
        ("levels", t.levels),
        ("mlmc", t.mlmc),
        ("target", o.stop.target),
    ] {
        out.set_item(name, table_dict(py, table)?)?;
    }
    let d = PyDict::new(py);
    d.set_item("paths", o.stop.paths)?;
    d.set_item("target_met", o.stop.target_met)?;
    out.set_item("stop", d)?;
    Ok(out)
}

/// Waits on a run in the background with the GIL released, checking for
/// Ctrl-C every 100 ms.
fn wait_polled<T: Send + 'static>(
    py: Python<'_>,
    total: u64,
    progress: bool,
    job: impl FnOnce(&Control) -> stochpore_core::Result<T> + Send + 'static,
) -> Res<T> {
    run_job_polled(total, job, progress, |h: &mut RunHandle<T>| {
        let r = py.detach(|| h.wait(Duration::from_millis(100)));
        if r.is_none() {
            py.check_signals()?;
        }
        Ok(r)
    })
}

/// Run a scene of either model; returns {"plan": dict, and "moments",
/// "events", "paths", "histograms", "profiles": columns}, plus for a pore scene
/// "stop" ({"paths", "target_met"}) and "target", for a flow scene "work".
/// With `checkpoint`, the accumulators are saved there at least
/// `checkpoint_every` seconds apart and at the end; `resume` continues from
/// that file. With `summary` (the scene's name), "summary" holds the digest
/// `stochpore run` prints.
#[pyfunction]
#[pyo3(signature = (scene, paths = None, seed = None, threads = None, chunk = None, progress = true,
                    checkpoint = None, checkpoint_every = 60.0, resume = false, summary = None))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    paths: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
    chunk: Option<u64>,
    progress: bool,
    checkpoint: Option<PathBuf>,
    checkpoint_every: f64,
    resume: bool,
    summary: Option<&str>,
) -> Res<Bound<'py, PyDict>> {
    let threads = threads_arg(threads)?;
    if !(checkpoint_every.is_finite() && checkpoint_every >= 0.0) {
        return Err(SceneError::new_err(format!(
            "checkpoint_every = {checkpoint_every}: must be a number of seconds >= 0"
        ))
        .into());
    }
    if resume && checkpoint.is_none() {
        return Err(SceneError::new_err(
            "resume = True: needs checkpoint = the file to resume from",
        )
        .into());
    }
    let job = scene.runnable(paths, seed, chunk)?;
    let info = info(py, &job, threads)?;
    let started = Instant::now();
    let opts = checkpoint.map(|path| checkpoint::Options {
        path,
        every: Duration::from_secs_f64(checkpoint_every),
        resume,
    });
    let job_plan = job.clone();
    let o = wait_polled(py, job.paths(), progress, move |c| {
        checkpoint::run(&job_plan, threads, c, opts.as_ref())
    })?;
    let text = summary.map(|name| {
        let secs = started.elapsed().as_secs_f64();
        match &job {
            Job::Pore(plan) => {
                report::summary(name, plan, &o.tables, threads, secs) + &report::stop_line(&o.stop)
            }
            Job::Flow(plan) => {
                report::flow_summary(plan, &o.tables, &o.tables.work, threads, secs)
                    + &report::stop_line(&o.stop)
            }
        }
    });
    let out = outcome_dict(py, info, o)?;
    out.set_item("summary", text)?;
    Ok(out)
}

/// The pilot setup of a run (quantile references, histogram ranges) as
/// bytes: what every range of the run is accumulated against.
#[pyfunction]
#[pyo3(signature = (scene, paths = None, seed = None, chunk = None))]
fn pilot<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    paths: Option<u64>,
    seed: Option<u64>,
    chunk: Option<u64>,
) -> Res<Bound<'py, PyBytes>> {
    let plan = scene.runnable(paths, seed, chunk)?;
    let setup = py.detach(|| stochpore_core::ensemble::pilot_setup(&plan, &Control::default()))?;
    let fp = checkpoint::fingerprint(&plan);
    Ok(PyBytes::new(py, &encode(Kind::Setup, fp, &setup)))
}

fn setup_of(plan: &Job, bytes: &[u8]) -> Res<CellSetup> {
    let (fp, setup): (u64, CellSetup) = decode(bytes, Kind::Setup, "setup")?;
    check_fp(plan, fp, "setup")?;
    Ok(setup)
}

fn check_fp(plan: &Job, fp: u64, what: &str) -> Res<()> {
    let want = checkpoint::fingerprint(plan);
    if fp == want {
        Ok(())
    } else {
        Err(SceneError::new_err(format!(
            "{what}: made for another scene (fingerprint {fp:016x}, this one {want:016x})"
        ))
        .into())
    }
}

/// Paths [first, first + count) of a run as chunk-accumulator bytes; the GIL
/// is released meanwhile (a Dask worker keeps its heartbeat).
#[pyfunction]
#[pyo3(signature = (scene, setup, first, count, paths = None, seed = None, chunk = None, threads = 1))]
#[allow(clippy::too_many_arguments)]
fn run_range<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    setup: &[u8],
    first: u64,
    count: u64,
    paths: Option<u64>,
    seed: Option<u64>,
    chunk: Option<u64>,
    threads: Option<usize>,
) -> Res<Bound<'py, PyBytes>> {
    let threads = threads_arg(threads)?;
    let plan = scene.runnable(paths, seed, chunk)?;
    let setup = setup_of(&plan, setup)?;
    let fp = checkpoint::fingerprint(&plan);
    let bytes = py.detach(|| {
        stochpore_core::ensemble::run_range(
            &plan,
            &setup,
            first,
            count,
            threads,
            &Control::default(),
        )
        .map(|acc| encode(Kind::Chunk, fp, &acc))
    })?;
    Ok(PyBytes::new(py, &bytes))
}

/// Merge chunk bytes, in path order and covering the run, into the result
/// dict `run` returns (bitwise the same tables).
#[pyfunction]
#[pyo3(signature = (scene, setup, chunks, paths = None, seed = None, chunk = None))]
fn merge<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    setup: &[u8],
    chunks: Vec<Bound<'py, PyBytes>>,
    paths: Option<u64>,
    seed: Option<u64>,
    chunk: Option<u64>,
) -> Res<Bound<'py, PyDict>> {
    let plan = scene.runnable(paths, seed, chunk)?;
    let setup = setup_of(&plan, setup)?;
    let mut accs = Vec::with_capacity(chunks.len());
    for (i, b) in chunks.iter().enumerate() {
        let what = format!("chunk {i}");
        let (fp, acc): (u64, ChunkAcc) = decode(b.as_bytes(), Kind::Chunk, &what)?;
        check_fp(&plan, fp, &what)?;
        accs.push(acc);
    }
    let info = info(py, &plan, 1)?;
    let o = py.detach(|| stochpore_core::ensemble::merge_chunks(&plan, setup, accs))?;
    Ok(outcome_dict(py, info, o)?)
}

/// {"paths": paths held, "fingerprint": hex, "format_version": int} of a checkpoint file.
#[pyfunction]
fn checkpoint_info<'py>(py: Python<'py>, path: PathBuf) -> Res<Bound<'py, PyDict>> {
    let (fp, paths) = checkpoint::peek(&path)?;
    let d = PyDict::new(py);
    d.set_item("paths", paths)?;
    d.set_item("fingerprint", format!("{fp:016x}"))?;
    d.set_item("format_version", FORMAT_VERSION)?;
    Ok(d)
}

/// The fingerprint (hex) a checkpoint of this scene (with this seed) carries.
#[pyfunction]
#[pyo3(signature = (scene, seed = None))]
fn fingerprint(scene: &NativeScene, seed: Option<u64>) -> Res<String> {
    let plan = scene.job(None, seed, None)?;
    Ok(format!("{:016x}", checkpoint::fingerprint(&plan)))
}

/// The scene dict of every point of a sweep over `axes` ([(dotted key,
/// [values])]), the last key varying fastest: [(value index per axis, dict)].
/// The dicts are not validated yet (the caller names the point in errors).
#[pyfunction]
fn sweep_points<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    axes: Vec<(String, Bound<'py, PyAny>)>,
) -> Res<Vec<(Vec<usize>, Bound<'py, PyAny>)>> {
    let axes = axes
        .iter()
        .map(|(key, values)| {
            let values: Vec<serde_json::Value> = pythonize::depythonize(values)?;
            Ok(Axis::new(key, values)?)
        })
        .collect::<Res<Vec<_>>>()?;
    let base = serde_json::to_value(&scene.inner)
        .map_err(|e| Error::invalid("scene", "<scene>", e.to_string()))?;
    stochpore_core::sweep::expand(&base, &axes)?
        .into_iter()
        .map(|(p, doc)| Ok((p, pythonize::pythonize(py, &doc)?)))
        .collect()
}

/// The CLI's `--set section.key=v1,v2`: (key, values read as TOML).
#[pyfunction]
fn sweep_axis<'py>(py: Python<'py>, spec: &str) -> Res<(String, Bound<'py, PyAny>)> {
    let a = stochpore_core::sweep::parse_axis(spec)?;
    Ok((a.key, pythonize::pythonize(py, &a.values)?))
}

/// [(name, summary)] of the built-in scenes.
#[pyfunction]
fn builtin_scenes() -> Vec<(&'static str, &'static str)> {
    BUILTIN_SCENES.iter().map(|s| (s.name, s.summary)).collect()
}

#[pyfunction]
fn builtin_scene_toml(name: &str) -> Res<&'static str> {
    Ok(builtin_toml(name)?)
}

/// Built-in materials as dicts of their constants (SI units) and source.
#[pyfunction]
fn materials<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
    builtin_materials()
        .into_iter()
        .map(|m| {
            let d = pythonize::pythonize(py, &m.values)?;
            let d = d.cast_into::<PyDict>()?;
            d.set_item("name", m.name)?;
            d.set_item("source", m.source)?;
            Ok(d.into_any())
        })
        .collect()
}

/// The built-in materials as `stochpore materials` prints them.
#[pyfunction]
fn materials_table() -> String {
    report::materials_table()
}

/// (instruction set, paths per vector) of the isothermal lane kernel on this
/// CPU now: "avx512", "avx2" or "baseline" (`STOCHPORE_SIMD` changes it).
#[pyfunction]
fn simd_level() -> (&'static str, usize) {
    (
        stochpore_core::simd::level().name(),
        stochpore_core::simd::width(),
    )
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeScene>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(pilot, m)?)?;
    m.add_function(wrap_pyfunction!(run_range, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(checkpoint_info, m)?)?;
    m.add_function(wrap_pyfunction!(mlmc::mlmc_start, m)?)?;
    m.add_function(wrap_pyfunction!(mlmc::mlmc_batches, m)?)?;
    m.add_function(wrap_pyfunction!(mlmc::mlmc_blocks, m)?)?;
    m.add_function(wrap_pyfunction!(mlmc::mlmc_advance, m)?)?;
    m.add_function(wrap_pyfunction!(fingerprint, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_points, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_axis, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scene_toml, m)?)?;
    m.add_function(wrap_pyfunction!(materials, m)?)?;
    m.add_function(wrap_pyfunction!(materials_table, m)?)?;
    m.add_function(wrap_pyfunction!(simd_level, m)?)?;
    // The leaf of the in-order merge: distributed ranges start on its multiples.
    m.add("LEAF", stochpore_core::ensemble::LEAF)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
