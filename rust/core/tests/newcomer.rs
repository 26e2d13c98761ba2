//! Issue 15, "a newcomer's first hour": scene defaults and messages in the
//! project's words.

use stochpore_core::scene::builtin::builtin_toml;
use stochpore_core::{Overrides, Plan, Scene};

fn err(text: &str) -> String {
    match Scene::from_toml(text, "scene.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn iso() -> String {
    builtin_toml("iso-bench").unwrap().to_string()
}

#[test]
fn scratch_print() {
    let base = iso();
    for (from, to) in [
        ("sigma0 = 1.0e4", "sigma0 = 1.0e4\ncolor = 1"),
        ("a0 = 1.0e-6", "a0 = \"big\""),
        ("[material]", "[materia]"),
        ("model = \"pore\"", ""),
        ("a0 = 1.0e-6", "a0 = [1.0e-6]"),
        ("paths = 10000", "paths = -5"),
        ("paths = 10000", "paths = 1.5"),
        ("method = \"euler\"", "method = \"rk4\""),
        ("t_end = 1.5e-9", "t_end = 1.5e-9\nt_end = 2"),
        ("times = 51", "times = -3"),
        ("inertia = true", "inertia = \"maybe\""),
        ("thermal = false", "thermal = 0"),
        ("a0 = 1.0e-6", "a0 = 1.0e-6 = 3"),
        (
            "variables = [\"a\", \"v\", \"alpha\"]",
            "variables = [\"a\", \"q\"]",
        ),
    ] {
        let t = base.replacen(from, to, 1);
        println!(
            "{from} -> {to}: {:?}",
            Scene::from_toml(&t, "scene.toml")
                .err()
                .map(|e| e.to_string())
        );
    }
    let no_mat: String = base
        .split("[geometry]")
        .nth(1)
        .map(|r| format!("model = \"pore\"\n[geometry]{r}"))
        .unwrap();
    println!(
        "{:?}",
        Scene::from_toml(&no_mat, "scene.toml")
            .err()
            .map(|e| e.to_string())
    );
    let no_solver = base.replace("[solver]\nmethod = \"euler\"\ndt = 1.0e-12   # s\n", "");
    let p = Plan::new(
        &Scene::from_toml(&no_solver, "x").unwrap(),
        &Overrides::default(),
    )
    .unwrap();
    println!("{:?} {:?} {}", p.dt_rule, p.method, p.scene.solver.dt);
    let _ = err("");
}
