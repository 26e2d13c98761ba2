//! `stochpore scenes` and `stochpore materials`: what ships with the engine.

use clap::Subcommand;
use stochpore_core::error::Result;
use stochpore_core::scene::builtin::{BUILTIN_SCENES, builtin_toml};

#[derive(Subcommand, Debug)]
pub enum ScenesAction {
    /// Print a built-in scene's TOML.
    Show { name: String },
}

pub fn scenes(action: Option<ScenesAction>) -> Result<()> {
    match action {
        None => {
            for s in BUILTIN_SCENES {
                outln!("{:<12} {}", s.name, s.summary);
            }
        }
        Some(ScenesAction::Show { name }) => out!("{}", builtin_toml(&name)?),
    }
    Ok(())
}

pub fn materials() -> Result<()> {
    out!("{}", stochpore_core::report::materials_table());
    Ok(())
}
