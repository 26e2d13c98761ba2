//! Scenes: the TOML schema, its parsing and validation, the built-ins, and the
//! plan that compiles a scene into the model variant and step grid it needs.

pub mod any_plan;
pub mod builtin;
pub mod material;
pub mod parse;
pub mod plan;
pub mod resolve;
pub mod schema;
pub mod validate;

pub use schema::*;

use crate::error::{Error, Result};
use std::path::Path;

impl Scene {
    /// Parse and validate TOML text.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        let s = parse::from_toml(text, origin)?;
        s.check()?;
        Ok(s)
    }

    /// Every value check, and whether some model variant can run the scene's
    /// physics (the plan's choice refuses what no variant models).
    pub fn check(&self) -> Result<()> {
        self.check_plan().map(|_| ())
    }

    /// As `check`, returning the plan it built: a run takes it (with
    /// `Plan::overridden` for run-time overrides) instead of planning again.
    pub fn check_plan(&self) -> Result<plan::Plan> {
        plan::Plan::compile(self.clone())
    }

    /// Parse and validate TOML text, with the plan the check built.
    pub fn from_toml_planned(text: &str, origin: &str) -> Result<(Scene, plan::Plan)> {
        let s = parse::from_toml(text, origin)?;
        let p = s.check_plan()?;
        Ok((s, p))
    }

    /// As `load`, with the plan the check built: loading and running plan
    /// the scene once.
    pub fn load_planned(spec: &str) -> Result<(Scene, plan::Plan)> {
        match file_text(spec)? {
            Some(text) => Scene::from_toml_planned(&text, spec),
            None => {
                let s = builtin::builtin(spec)?;
                let p = s.check_plan()?;
                Ok((s, p))
            }
        }
    }

    /// Read a scene file, or a built-in scene when `spec` is not an existing path.
    pub fn load(spec: &str) -> Result<Scene> {
        match file_text(spec)? {
            Some(text) => Scene::from_toml(&text, spec),
            None => {
                let s = builtin::builtin(spec)?;
                s.check()?;
                Ok(s)
            }
        }
    }

    pub fn to_toml(&self) -> String {
        parse::to_toml(self)
    }
}

/// The text of scene file `spec`, or None when `spec` is no file and does
/// not look like a path (then it names a built-in scene).
fn file_text(spec: &str) -> Result<Option<String>> {
    let path = Path::new(spec);
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    if path.exists() {
        std::fs::read_to_string(path).map(Some).map_err(io)
    } else if spec.ends_with(".toml") || spec.contains('/') {
        Err(io(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "no such scene file",
        )))
    } else {
        Ok(None)
    }
}

/// A scene of either model, chosen by its `model` key.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum AnyScene {
    Pore(Scene),
    Flow(crate::flow::scene::FlowScene),
}

impl AnyScene {
    pub fn from_toml(text: &str, origin: &str) -> Result<AnyScene> {
        if crate::flow::scene::declares_flow(text) {
            crate::flow::scene::FlowScene::from_toml(text, origin).map(AnyScene::Flow)
        } else {
            Scene::from_toml(text, origin).map(AnyScene::Pore)
        }
    }

    /// As `load`, with the plan its check built (a pore scene plans once).
    pub fn load_planned(spec: &str) -> Result<(AnyScene, any_plan::AnyPlan)> {
        let text = match file_text(spec)? {
            Some(text) => std::borrow::Cow::Owned(text),
            None => std::borrow::Cow::Borrowed(builtin::builtin_toml(spec)?),
        };
        AnyScene::from_toml_planned(&text, spec)
    }

    /// As `from_toml`, with the plan its check built.
    pub fn from_toml_planned(text: &str, origin: &str) -> Result<(AnyScene, any_plan::AnyPlan)> {
        if crate::flow::scene::declares_flow(text) {
            let f = crate::flow::scene::FlowScene::from_toml(text, origin)?;
            let p = f.check_plan()?;
            Ok((AnyScene::Flow(f), any_plan::AnyPlan::Flow(p)))
        } else {
            let (s, p) = Scene::from_toml_planned(text, origin)?;
            Ok((AnyScene::Pore(s), any_plan::AnyPlan::Pore(p)))
        }
    }

    /// As `Scene::load`, for either model.
    pub fn load(spec: &str) -> Result<AnyScene> {
        match file_text(spec)? {
            Some(text) => AnyScene::from_toml(&text, spec),
            None => AnyScene::from_toml(builtin::builtin_toml(spec)?, spec),
        }
    }

    pub fn to_toml(&self) -> String {
        match self {
            AnyScene::Pore(s) => s.to_toml(),
            AnyScene::Flow(s) => s.to_toml(),
        }
    }
}
