//! Flow throughput of one plan with its paths in SIMD lanes or on the scalar
//! step (the same tables, bitwise), one thread. Time it from outside, user
//! time, side by side with other builds on this shared machine:
//!
//!     B=target/release/examples/flow_lanes_bench
//!     for r in 1 2 3 4 5; do for m in lanes scalar; do
//!         /usr/bin/time -f "$m %U" $B j2-creep 16384 $m; done; done
//!
//! Arguments: SCENE (j2-creep), PATHS (16384), MODE (lanes | scalar | check:
//! both, and whether their tables agree bitwise), SEED (3).

use stochpore_core::Overrides;
use stochpore_core::ensemble::{Control, Tables};
use stochpore_core::flow::lanes::eligible;
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler::run;
use stochpore_core::scene::AnyScene;

fn arg<T: std::str::FromStr>(i: usize, default: T) -> Result<T, String> {
    match std::env::args().nth(i) {
        None => Ok(default),
        Some(s) => s
            .parse()
            .map_err(|_| format!("argument {i}: cannot read {s:?}")),
    }
}

fn tables(plan: &FlowPlan) -> Result<Tables, String> {
    run(plan, 1, &Control::default()).map_err(|e| e.to_string())
}

fn main() -> Result<(), String> {
    let name: String = arg(1, "j2-creep".to_string())?;
    let mode: String = arg(3, "lanes".to_string())?;
    let ov = Overrides {
        paths: Some(arg(2, 16384u64)?),
        seed: Some(arg(4, 3u64)?),
        chunk: None,
    };
    let AnyScene::Flow(scene) = AnyScene::load(&name).map_err(|e| e.to_string())? else {
        return Err(format!("{name} is not a flow scene"));
    };
    let lanes = FlowPlan::new(&scene, &ov).map_err(|e| e.to_string())?;
    let mut scalar = lanes.clone();
    scalar.lanes = false;
    match mode.as_str() {
        "lanes" if !eligible(&lanes) => {
            return Err(format!(
                "{name}: its plan keeps the scalar step (lanes take euler on fixed steps)"
            ));
        }
        "lanes" => drop(tables(&lanes)?),
        "scalar" => drop(tables(&scalar)?),
        "check" => {
            // Debug text keeps every bit of a value (and NaN equals NaN).
            let text = |t: &Tables| format!("{:?}{:?}{:?}", t.moments, t.events, t.paths);
            let same = text(&tables(&lanes)?) == text(&tables(&scalar)?);
            println!("{name}: lanes and scalar tables bitwise equal: {same}");
        }
        m => return Err(format!("mode {m:?}: lanes, scalar or check")),
    }
    Ok(())
}
