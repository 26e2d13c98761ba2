//! `stochpore._native`: the pyo3 boundary. It converts types, releases the
//! GIL while a run works, polls for Ctrl-C, and maps each core error to its
//! own Python exception (classes live in `stochpore.errors`).

use numpy::IntoPyArray;
use pyo3::exceptions::{PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyPermissionError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyType};
use std::time::Duration;
use stochpore_core::ensemble::monitor::{run_job_polled, run_polled};
use stochpore_core::ensemble::{ColumnData, Table};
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
        let mut de = pythonize::Depythonizer::from_object(d);
        let scene = stochpore_core::scene::parse::from_deserializer(&mut de)
            .map_err(|e| to_pyerr(py, e))?;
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

/// Run a scene; returns {"plan": dict, and "moments", "events", "paths", "histograms": columns}.
#[pyfunction]
#[pyo3(signature = (scene, paths = None, seed = None, threads = None, chunk = None, progress = true))]
fn run<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    paths: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
    chunk: Option<u64>,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = threads_arg(py, threads)?;
    let plan =
        Plan::new(&scene.inner, &overrides(paths, seed, chunk)).map_err(|e| to_pyerr(py, e))?;
    plan.check_runnable().map_err(|e| to_pyerr(py, e))?;
    let info = pythonize::pythonize(py, &plan.info(threads))?;
    let tables = run_polled(plan, threads, progress, |h| {
        let r = py.detach(|| h.wait(Duration::from_millis(100)));
        if r.is_none() {
            py.check_signals().map_err(RunError::Py)?;
        }
        Ok(r)
    })
    .map_err(|e| match e {
        RunError::Core(e) => to_pyerr(py, e),
        RunError::Py(e) => e,
    })?;
    let out = PyDict::new(py);
    out.set_item("plan", info)?;
    out.set_item("moments", table_dict(py, tables.moments)?)?;
    out.set_item("events", table_dict(py, tables.events)?)?;
    out.set_item("paths", table_dict(py, tables.paths)?)?;
    out.set_item("histograms", table_dict(py, tables.histograms)?)?;
    out.set_item("profiles", table_dict(py, tables.profiles)?)?;
    Ok(out)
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
        let mut de = pythonize::Depythonizer::from_object(d);
        let scene = FlowScene::from_deserializer(&mut de).map_err(|e| to_pyerr(py, e))?;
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
    m.add_function(wrap_pyfunction!(builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scene_toml, m)?)?;
    m.add_function(wrap_pyfunction!(materials, m)?)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
