//! `stochpore._native`: the pyo3 boundary. It converts types, releases the
//! GIL while a run works, polls for Ctrl-C, and maps each core error to its
//! own Python exception (classes live in `stochpore.errors`).

use numpy::IntoPyArray;
use pyo3::exceptions::{PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyPermissionError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyType};
use std::path::PathBuf;
use std::time::Duration;
use stochpore_core::ensemble::accum::{CellSetup, ChunkAcc, FORMAT_VERSION, Kind, decode, encode};
use stochpore_core::ensemble::checkpoint;
use stochpore_core::ensemble::monitor::run_job_polled;
use stochpore_core::ensemble::{ColumnData, Control, Outcome, Table};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::scene::FlowScene;
use stochpore_core::scene::builtin::{BUILTIN_SCENES, builtin_toml};
use stochpore_core::scene::material::builtin_materials;
use stochpore_core::{Error, Overrides, Plan, Scene};

fn error_class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyType>> {
    Ok(py
        .import("stochpore.errors")?
        .getattr(name)?
        .cast_into::<PyType>()?)
}

fn raise(py: Python<'_>, name: &str, msg: String) -> PyErr {
    match error_class(py, name) {
        Ok(cls) => PyErr::from_type(cls, msg),
        Err(e) => e,
    }
}

fn to_pyerr(py: Python<'_>, e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Invalid { .. } | Error::Parse(_) | Error::UnknownBuiltin { .. } => {
            raise(py, "SceneError", msg)
        }
        Error::Io { source, .. } => match source.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
            _ => PyOSError::new_err(msg),
        },
        Error::NonFinite { .. } => raise(py, "SimulationError", msg),
        Error::Cancelled => PyKeyboardInterrupt::new_err(msg),
        Error::Output { .. } => PyOSError::new_err(msg),
    }
}

/// A scene from a Python dict. A value of the wrong type is a `SceneError`
/// naming the dotted key, the value and what the key takes, e.g.
/// ``scene key `loading.P` = '1 GPa' (str): must be a number``, never the
/// conversion's own exception text.
fn depythonize_scene<T: serde::de::DeserializeOwned>(
    py: Python<'_>,
    d: &Bound<'_, PyAny>,
) -> PyResult<T> {
    if !d.is_instance_of::<PyDict>() {
        return Err(raise(
            py,
            "SceneError",
            format!(
                "scene = {}: must be a dict of sections (the TOML file's layout), not {}",
                short_repr(d),
                type_name(d)
            ),
        ));
    }
    let mut de = pythonize::Depythonizer::from_object(d);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // A segment serde could not name (a map key) ends the path at its parent.
        let mut path = e.path().to_string();
        while let Some(p) = path.strip_suffix(".?") {
            path = p.to_string();
        }
        let value = lookup(d, e.path());
        let inner = e.into_inner().to_string();
        // The core's words first (the same as for a TOML file); Python's own
        // conversion texts it does not know become what the key takes.
        let core = stochpore_core::scene::parse::describe(&path, inner.trim_end(), None, None);
        let msg = if core.contains("TypeError") || core.contains("OverflowError") {
            conversion_message(&path, value.as_ref(), inner.trim_end())
        } else {
            match (value, core.strip_prefix(&format!("{path}:"))) {
                // The value, when the words lack it: `loading.P = '1 GPa': got a string ...`.
                (Some(v), Some(rest)) if !v.is_instance_of::<PyDict>() => {
                    format!("{path} = {}:{rest}", short_repr(&v))
                }
                _ => core,
            }
        };
        raise(py, "SceneError", msg)
    })
}

/// The value at a serde path inside nested dicts and lists, if it is there.
fn lookup<'py>(
    root: &Bound<'py, PyAny>,
    path: &serde_path_to_error::Path,
) -> Option<Bound<'py, PyAny>> {
    use serde_path_to_error::Segment;
    let mut cur = root.clone();
    for seg in path.iter() {
        cur = match seg {
            Segment::Map { key } => cur.get_item(key.as_str()).ok()?,
            Segment::Seq { index } => cur.get_item(*index).ok()?,
            Segment::Enum { .. } => return None,
            Segment::Unknown => break,
        };
    }
    Some(cur)
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map_or_else(|_| "object".into(), |n| n.to_string())
}

fn short_repr(v: &Bound<'_, PyAny>) -> String {
    let r = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    if r.chars().count() > 80 {
        format!("{}...", r.chars().take(77).collect::<String>())
    } else {
        r
    }
}

/// The message of a scene dict that does not convert: the key, the value and
/// what is allowed. Python's own conversion texts ("TypeError: must be real
/// number, not str") become what the key takes.
fn conversion_message(path: &str, value: Option<&Bound<'_, PyAny>>, inner: &str) -> String {
    let allowed = [
        ("must be real number", "must be a number"),
        (
            "cannot be interpreted as an integer",
            "must be a whole number",
        ),
        ("to 'PyInt'", "must be a whole number"),
        ("negative int to unsigned", "must be a whole number >= 0"),
        ("too big to convert", "must be a whole number below 2^64"),
        ("too large to convert", "must be a whole number below 2^64"),
        ("out of range", "must be a whole number below 2^64"),
        ("to 'PyString'", "must be a string"),
        ("to 'str'", "must be a string"),
        ("to 'PyBool'", "must be true or false"),
        ("to 'PyMapping'", "must be a table (a dict)"),
        ("to 'PyDict'", "must be a table (a dict)"),
        ("to 'PySequence'", "must be a list"),
        ("to 'PyList'", "must be a list"),
        (
            "unsupported type",
            "must be a number, string, bool, list or dict",
        ),
        (
            "unexpected type",
            "must be a number, string, bool, list or dict",
        ),
        ("dict keys must have type str", "must have string keys"),
        (
            "str or dict for enum",
            "must be a string (one of the names the key takes)",
        ),
    ]
    .iter()
    .find(|(pat, _)| inner.contains(pat))
    .map(|(_, allowed)| *allowed);
    let key = if path == "." || path.is_empty() {
        "scene"
    } else {
        path
    };
    match (value, allowed) {
        (Some(v), Some(allowed)) => {
            format!("{key} = {} ({}): {allowed}", short_repr(v), type_name(v))
        }
        (None, Some(allowed)) => format!("{key}: {allowed}"),
        // serde's own messages ("unknown field `x`", "unknown variant"): the
        // core says them in the project's words, led by the key, as for TOML.
        _ => stochpore_core::scene::parse::describe(path, inner, None, None),
    }
}

/// A validated scene (see `stochpore.Scene` for the public face).
#[pyclass(name = "NativeScene", frozen, module = "stochpore._native")]
struct NativeScene {
    inner: Scene,
}

fn overrides(paths: Option<u64>, seed: Option<u64>, chunk: Option<u64>) -> Overrides {
    Overrides { paths, seed, chunk }
}

fn threads_arg(py: Python<'_>, threads: Option<usize>) -> PyResult<usize> {
    match threads {
        Some(0) => Err(raise(
            py,
            "SceneError",
            "threads = 0: must be >= 1 (or None for all cores)".into(),
        )),
        Some(t) => Ok(t),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

#[pymethods]
impl NativeScene {
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, origin: &str) -> PyResult<Self> {
        Scene::from_toml(text, origin)
            .map(|inner| NativeScene { inner })
            .map_err(|e| to_pyerr(py, e))
    }

    /// A scene file path, or a built-in scene name.
    #[staticmethod]
    fn load(py: Python<'_>, spec: &str) -> PyResult<Self> {
        Scene::load(spec)
            .map(|inner| NativeScene { inner })
            .map_err(|e| to_pyerr(py, e))
    }

    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scene: Scene = depythonize_scene(py, d)?;
        scene.check().map_err(|e| to_pyerr(py, e))?;
        Ok(NativeScene { inner: scene })
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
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
    ) -> PyResult<Bound<'py, PyAny>> {
        let threads = threads_arg(py, threads)?;
        let plan =
            Plan::new(&self.inner, &overrides(paths, seed, chunk)).map_err(|e| to_pyerr(py, e))?;
        Ok(pythonize::pythonize(py, &plan.info(threads))?)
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

enum RunError {
    Core(Error),
    Py(PyErr),
}

impl From<Error> for RunError {
    fn from(e: Error) -> Self {
        RunError::Core(e)
    }
}

fn outcome_dict<'py>(
    py: Python<'py>,
    info: Bound<'py, PyAny>,
    o: Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("plan", info)?;
    out.set_item("moments", table_dict(py, o.tables.moments)?)?;
    out.set_item("events", table_dict(py, o.tables.events)?)?;
    out.set_item("paths", table_dict(py, o.tables.paths)?)?;
    out.set_item("histograms", table_dict(py, o.tables.histograms)?)?;
    out.set_item("profiles", table_dict(py, o.tables.profiles)?)?;
    let stop = PyDict::new(py);
    stop.set_item("paths", o.stop.paths)?;
    stop.set_item("target_met", o.stop.target_met)?;
    out.set_item("stop", stop)?;
    out.set_item("target", table_dict(py, o.stop.target)?)?;
    Ok(out)
}

fn plan_of(
    py: Python<'_>,
    scene: &NativeScene,
    paths: Option<u64>,
    seed: Option<u64>,
    chunk: Option<u64>,
) -> PyResult<Plan> {
    let plan =
        Plan::new(&scene.inner, &overrides(paths, seed, chunk)).map_err(|e| to_pyerr(py, e))?;
    plan.check_runnable().map_err(|e| to_pyerr(py, e))?;
    Ok(plan)
}

/// Run a scene; returns {"plan": dict, "stop": {"paths", "target_met"}, and
/// "moments", "events", "paths", "histograms", "target": columns}. With
/// `checkpoint`, the accumulators are saved there at least `checkpoint_every`
/// seconds apart and at the end; `resume` continues from that file.
#[pyfunction]
#[pyo3(signature = (scene, paths = None, seed = None, threads = None, chunk = None, progress = true,
                    checkpoint = None, checkpoint_every = 60.0, resume = false))]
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
) -> PyResult<Bound<'py, PyDict>> {
    let threads = threads_arg(py, threads)?;
    if !(checkpoint_every.is_finite() && checkpoint_every >= 0.0) {
        return Err(raise(
            py,
            "SceneError",
            format!("checkpoint_every = {checkpoint_every}: must be a number of seconds >= 0"),
        ));
    }
    if resume && checkpoint.is_none() {
        return Err(raise(
            py,
            "SceneError",
            "resume = True: needs checkpoint = the file to resume from".into(),
        ));
    }
    let plan = plan_of(py, scene, paths, seed, chunk)?;
    let info = pythonize::pythonize(py, &plan.info(threads))?;
    let opts = checkpoint.map(|path| checkpoint::Options {
        path,
        every: Duration::from_secs_f64(checkpoint_every),
        resume,
    });
    let total = plan.paths;
    let outcome = run_job_polled(
        total,
        move |c| checkpoint::run(&plan, threads, c, opts.as_ref()),
        progress,
        |h| {
            let r = py.detach(|| h.wait(Duration::from_millis(100)));
            if r.is_none() {
                py.check_signals().map_err(RunError::Py)?;
            }
            Ok(r)
        },
    )
    .map_err(|e| match e {
        RunError::Core(e) => to_pyerr(py, e),
        RunError::Py(e) => e,
    })?;
    outcome_dict(py, info, outcome)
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
) -> PyResult<Bound<'py, PyBytes>> {
    let plan = plan_of(py, scene, paths, seed, chunk)?;
    let setup = py
        .detach(|| stochpore_core::ensemble::pilot_setup(&plan, &Control::default()))
        .map_err(|e| to_pyerr(py, e))?;
    let fp = checkpoint::fingerprint(&plan);
    Ok(PyBytes::new(py, &encode(Kind::Setup, fp, &setup)))
}

fn setup_of(py: Python<'_>, plan: &Plan, bytes: &[u8]) -> PyResult<CellSetup> {
    let (fp, setup): (u64, CellSetup) =
        decode(bytes, Kind::Setup, "setup").map_err(|e| to_pyerr(py, e))?;
    check_fp(py, plan, fp, "setup")?;
    Ok(setup)
}

fn check_fp(py: Python<'_>, plan: &Plan, fp: u64, what: &str) -> PyResult<()> {
    let want = checkpoint::fingerprint(plan);
    if fp == want {
        Ok(())
    } else {
        Err(raise(
            py,
            "SceneError",
            format!("{what}: made for another scene (fingerprint {fp:016x}, this one {want:016x})"),
        ))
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
) -> PyResult<Bound<'py, PyBytes>> {
    let threads = threads_arg(py, threads)?;
    let plan = plan_of(py, scene, paths, seed, chunk)?;
    let setup = setup_of(py, &plan, setup)?;
    let fp = checkpoint::fingerprint(&plan);
    let bytes = py
        .detach(|| {
            stochpore_core::ensemble::run_range(
                &plan,
                &setup,
                first,
                count,
                threads,
                &Control::default(),
            )
            .map(|acc| encode(Kind::Chunk, fp, &acc))
        })
        .map_err(|e| to_pyerr(py, e))?;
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
) -> PyResult<Bound<'py, PyDict>> {
    let plan = plan_of(py, scene, paths, seed, chunk)?;
    let setup = setup_of(py, &plan, setup)?;
    let mut accs = Vec::with_capacity(chunks.len());
    for (i, b) in chunks.iter().enumerate() {
        let (fp, acc): (u64, ChunkAcc) = decode(b.as_bytes(), Kind::Chunk, &format!("chunk {i}"))
            .map_err(|e| to_pyerr(py, e))?;
        check_fp(py, &plan, fp, &format!("chunk {i}"))?;
        accs.push(acc);
    }
    let info = pythonize::pythonize(py, &plan.info(1))?;
    let outcome = py
        .detach(|| stochpore_core::ensemble::merge_chunks(&plan, setup, accs))
        .map_err(|e| to_pyerr(py, e))?;
    outcome_dict(py, info, outcome)
}

/// {"paths": paths held, "fingerprint": hex, "format_version": int} of a checkpoint file.
#[pyfunction]
fn checkpoint_info<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let (fp, paths) = checkpoint::peek(&path).map_err(|e| to_pyerr(py, e))?;
    let d = PyDict::new(py);
    d.set_item("paths", paths)?;
    d.set_item("fingerprint", format!("{fp:016x}"))?;
    d.set_item("format_version", FORMAT_VERSION)?;
    Ok(d)
}

/// The fingerprint (hex) a checkpoint of this scene (with this seed) carries.
#[pyfunction]
#[pyo3(signature = (scene, seed = None))]
fn fingerprint(py: Python<'_>, scene: &NativeScene, seed: Option<u64>) -> PyResult<String> {
    let plan =
        Plan::new(&scene.inner, &overrides(None, seed, None)).map_err(|e| to_pyerr(py, e))?;
    Ok(format!("{:016x}", checkpoint::fingerprint(&plan)))
}

/// A validated `model = "flow"` scene (see `stochpore.Scene`).
#[pyclass(name = "NativeFlowScene", frozen, module = "stochpore._native")]
struct NativeFlowScene {
    inner: FlowScene,
}

#[pymethods]
impl NativeFlowScene {
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, origin: &str) -> PyResult<Self> {
        FlowScene::from_toml(text, origin)
            .map(|inner| NativeFlowScene { inner })
            .map_err(|e| to_pyerr(py, e))
    }

    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scene: FlowScene = depythonize_scene(py, d)?;
        stochpore_core::flow::validate::resolve(&scene).map_err(|e| to_pyerr(py, e))?;
        Ok(NativeFlowScene { inner: scene })
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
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
    ) -> PyResult<Bound<'py, PyAny>> {
        let threads = threads_arg(py, threads)?;
        let plan = FlowPlan::new(&self.inner, &overrides(paths, seed, chunk))
            .map_err(|e| to_pyerr(py, e))?;
        Ok(pythonize::pythonize(py, &plan.info(threads))?)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

/// Whether TOML text declares `model = "flow"`.
#[pyfunction]
fn declares_flow(text: &str) -> bool {
    stochpore_core::flow::scene::declares_flow(text)
}

/// Run a flow scene; as `run`, plus "work": the plastic-work window statistics.
#[pyfunction]
#[pyo3(signature = (scene, paths = None, seed = None, threads = None, chunk = None, progress = true))]
fn run_flow<'py>(
    py: Python<'py>,
    scene: &NativeFlowScene,
    paths: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
    chunk: Option<u64>,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = threads_arg(py, threads)?;
    let plan =
        FlowPlan::new(&scene.inner, &overrides(paths, seed, chunk)).map_err(|e| to_pyerr(py, e))?;
    plan.check_runnable().map_err(|e| to_pyerr(py, e))?;
    let info = pythonize::pythonize(py, &plan.info(threads))?;
    let job = plan.clone();
    let tables = run_job_polled(
        plan.paths,
        move |c| stochpore_core::flow::sampler::run(&job, threads, c),
        progress,
        |h| {
            let r = py.detach(|| h.wait(Duration::from_millis(100)));
            if r.is_none() {
                py.check_signals().map_err(RunError::Py)?;
            }
            Ok(r)
        },
    )
    .map_err(|e| match e {
        RunError::Core(e) => to_pyerr(py, e),
        RunError::Py(e) => e,
    })?;
    let (tables, work) = stochpore_core::flow::sampler::finish(&plan, tables);
    let out = PyDict::new(py);
    out.set_item("plan", info)?;
    out.set_item("moments", table_dict(py, tables.moments)?)?;
    out.set_item("events", table_dict(py, tables.events)?)?;
    out.set_item("paths", table_dict(py, tables.paths)?)?;
    out.set_item("histograms", table_dict(py, tables.histograms)?)?;
    out.set_item("work", table_dict(py, work)?)?;
    Ok(out)
}

/// [(name, summary)] of the built-in scenes.
#[pyfunction]
fn builtin_scenes() -> Vec<(&'static str, &'static str)> {
    BUILTIN_SCENES.iter().map(|s| (s.name, s.summary)).collect()
}

#[pyfunction]
fn builtin_scene_toml(py: Python<'_>, name: &str) -> PyResult<&'static str> {
    builtin_toml(name).map_err(|e| to_pyerr(py, e))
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

/// The `stochpore` command line, in process; returns the exit code.
#[pyfunction]
fn cli(py: Python<'_>, argv: Vec<String>) -> i32 {
    let args = argv.into_iter().map(Into::into).collect();
    stochpore_cli::main_with(args, &mut || py.check_signals().is_err())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeScene>()?;
    m.add_class::<NativeFlowScene>()?;
    m.add_function(wrap_pyfunction!(declares_flow, m)?)?;
    m.add_function(wrap_pyfunction!(run_flow, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(pilot, m)?)?;
    m.add_function(wrap_pyfunction!(run_range, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(checkpoint_info, m)?)?;
    m.add_function(wrap_pyfunction!(fingerprint, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scene_toml, m)?)?;
    m.add_function(wrap_pyfunction!(materials, m)?)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
