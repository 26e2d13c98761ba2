//! `stochpore check`: validate a scene and print its plan (or its JSON).

use crate::args::Ensemble;
use crate::run::describe;
use clap::Args;
use stochpore_core::error::Result;
use stochpore_core::scene::AnyScene;

#[derive(Args, Debug)]
pub struct CheckArgs {
    #[command(flatten)]
    pub ens: Ensemble,
    /// Print the plan as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn check(a: CheckArgs) -> Result<()> {
    let job = AnyScene::load_planned(&a.ens.scene)?
        .1
        .overridden(&a.ens.overrides())?;
    let threads = a.ens.threads();
    if a.json {
        let text = serde_json::to_string_pretty(&job.info_json(threads)).unwrap_or_default();
        outln!("{text}");
    } else {
        out!("{}", describe(&job, threads));
    }
    Ok(())
}
