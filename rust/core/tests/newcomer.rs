//! Issue 15, "a newcomer's first hour": `[solver]` is optional (the plan
//! chooses dt from the scene's time scales), and bad scenes are answered in
//! the project's words: the key, the value and what is allowed, with the
//! file and what to add for a missing section.

use stochpore_core::ensemble::{ColumnData, Control, run};
use stochpore_core::scene::builtin::builtin_toml;
use stochpore_core::scene::parse::from_deserializer;
use stochpore_core::scene::plan::Variant;
use stochpore_core::scene::{Method, Scene};
use stochpore_core::{Error, Overrides, Plan};

fn err(text: &str) -> String {
    match Scene::from_toml(text, "scene.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            assert!(e.is_bad_input(), "{e}");
            e.to_string()
        }
    }
}

fn builtin(name: &str) -> String {
    builtin_toml(name).unwrap().to_string()
}

/// The scene's TOML without its `[solver]` table.
fn without_solver(text: &str) -> String {
    let start = text.find("[solver]").unwrap();
    let end = text[start + 1..]
        .find("\n[")
        .map_or(text.len(), |i| start + 2 + i);
    format!("{}{}", &text[..start], &text[end..])
}

fn plan_of(text: &str) -> Plan {
    Plan::new(
        &Scene::from_toml(text, "scene.toml").unwrap(),
        &Overrides::default(),
    )
    .unwrap()
}

const SERDE_WORDS: [&str; 8] = [
    "invalid type",
    "invalid value",
    "expected u64",
    "expected f64",
    "unknown variant",
    "unknown field",
    "missing field",
    "column",
];

fn in_project_words(msg: &str) {
    for w in SERDE_WORDS {
        assert!(!msg.contains(w), "`{w}` in: {msg}");
    }
    assert!(!msg.contains('^') && !msg.contains('\n'), "{msg}");
}

#[test]
fn builtin_scenes_keep_their_solver() {
    for (name, method, dt) in [
        ("iso-bench", Method::Euler, 1e-12),
        ("hmx-step", Method::Heun, 1e-13),
        ("hmx-hotspot", Method::Heun, 2e-12),
    ] {
        let s = Scene::load(name).unwrap();
        assert!(s.solver.dt_given && !s.solver.dt_is_auto());
        let p = Plan::new(&s, &Overrides::default()).unwrap();
        assert_eq!((p.method, p.scene.solver.dt), (method, dt), "{name}");
        assert!(p.dt_rule.is_none(), "{name}");
        assert_eq!(p.adaptive.is_some(), s.solver.adaptive, "{name}");
        // Through TOML and back: the same scene, the same plan grid.
        let again = Scene::from_toml(&s.to_toml(), name).unwrap();
        assert_eq!(again, s);
        let q = Plan::new(&again, &Overrides::default()).unwrap();
        assert_eq!(q.grid, p.grid);
    }
}

#[test]
fn without_solver_the_plan_chooses_dt() {
    let text = without_solver(&builtin("iso-bench"));
    assert!(!text.contains("[solver]") && text.contains("[ensemble]"));
    let s = Scene::from_toml(&text, "scene.toml").unwrap();
    assert!(s.solver.dt_is_auto() && s.solver.method == Method::Auto);
    let p = Plan::new(&s, &Overrides::default()).unwrap();
    // iso-bench: t_inertial = a0 sqrt(rho/P) = 1.378e-9 s binds (/1000),
    // rounded down to two digits; the explicit limit at a0 / 4 is 1.36e-9 s.
    assert_eq!(p.scene.solver.dt, 1.3e-12);
    assert_eq!(p.method, Method::Platen15);
    let rule = p.dt_rule.clone().unwrap();
    assert!(rule.contains("the inertial time / 1000"), "{rule}");
    assert!(
        rule.contains("the explicit viscous limit at a0 / 4"),
        "{rule}"
    );
    assert!(rule.contains("the output interval / 10"), "{rule}");
    assert_eq!(p.info(1).dt_rule, Some(rule));
    assert!(p.refusal.is_none());
    // The scene round-trips without a dt, and runs.
    let toml = s.to_toml();
    assert!(!toml.contains("dt ="), "{toml}");
    assert_eq!(Scene::from_toml(&toml, "x").unwrap(), s);
    let mut small = s.clone();
    small.output.t_end = 2e-10;
    small.output.times = stochpore_core::scene::Times::Count(3);
    let plan = Plan::new(
        &small,
        &Overrides {
            paths: Some(64),
            ..Default::default()
        },
    )
    .unwrap();
    let t = run(&plan, 1, &Control::default()).unwrap();
    match t.moments.column("mean") {
        Some(ColumnData::F64(v)) => assert!(v.iter().all(|x| x.is_finite())),
        _ => panic!("no mean column"),
    }
}

#[test]
fn solver_with_a_method_only_keeps_the_method() {
    let text = builtin("iso-bench").replace("dt = 1.0e-12   # s\n", "");
    let p = plan_of(&text);
    assert_eq!((p.method, p.scene.solver.dt), (Method::Euler, 1.3e-12));
    assert!(p.dt_rule.is_some());
}

#[test]
fn thermal_scenes_default_to_adaptive_heun() {
    let text = without_solver(&builtin("hmx-hotspot"));
    let p = plan_of(&text);
    assert_eq!(p.variant, Variant::ThermalShells);
    assert_eq!(p.method, Method::Heun);
    let tol = p.adaptive.expect("adaptive steps");
    assert_eq!(tol.rtol, 1e-3);
    let rule = p.dt_rule.unwrap();
    assert!(
        rule.contains("thermal: adaptive steps (heun, rtol 0.001)"),
        "{rule}"
    );
    // `adaptive = false` is honoured: fixed steps.
    let fixed = text.replace("[ensemble]", "[solver]\nadaptive = false\n\n[ensemble]");
    let p = plan_of(&fixed);
    assert!(p.adaptive.is_none());
    // A thermal scene that gives dt keeps its fixed steps.
    let given = builtin("hmx-hotspot").replace("adaptive = true\n", "");
    assert!(given.contains("dt = 2.0e-12"));
    let p = plan_of(&given);
    assert!(p.adaptive.is_none() && p.dt_rule.is_none());
}

#[test]
fn stiff_scenes_default_to_the_implicit_step() {
    let p = plan_of(&without_solver(&builtin("hmx-step")));
    assert_eq!(p.method, Method::Implicit);
    // A tenth of the output interval (2 ns / 20) binds, not the 2e-13 s
    // explicit limit of cold HMX.
    assert_eq!(p.scene.solver.dt, 1e-11);
    assert!(p.dt_rule.unwrap().contains("stiff"));
    assert!(p.refusal.is_none());
}

#[test]
fn quasi_static_scenes_use_the_relaxation_time() {
    let text = without_solver(&builtin("iso-bench"))
        .replace("inertia = true", "inertia = false")
        .replace("Y = 1.0e8", "Y = 0.0");
    let p = plan_of(&text);
    assert_eq!(p.variant, Variant::QuasiStatic);
    assert!(
        p.dt_rule
            .unwrap()
            .contains("quasi-static relaxation time / 100")
    );
    assert!(
        p.refusal.is_none() && p.warnings.is_empty(),
        "{:?}",
        p.warnings
    );
}

#[test]
fn missing_sections_name_the_file_and_what_to_add() {
    let iso = builtin("iso-bench");
    let drop_section = |name: &str| {
        let start = iso.find(&format!("[{name}]")).unwrap();
        let end = iso[start + 1..]
            .find("\n[")
            .map_or(iso.len(), |i| start + 2 + i);
        format!("{}{}", &iso[..start], &iso[end..])
    };
    for (section, msg) in [
        (
            "material",
            "scene.toml: missing section [material] (give name = \"HMX\" or rho, Y, eta)",
        ),
        (
            "geometry",
            "scene.toml: missing section [geometry] (give a0 and b0 (m), or a0 and alpha0)",
        ),
        (
            "loading",
            "scene.toml: missing section [loading] (give kind = \"step\" and P (Pa))",
        ),
        (
            "output",
            "scene.toml: missing section [output] (give t_end (s))",
        ),
    ] {
        let m = err(&drop_section(section));
        assert_eq!(m, msg);
        in_project_words(&m);
    }
    // Optional sections may go.
    for section in ["physics", "noise", "solver", "ensemble"] {
        Scene::from_toml(&drop_section(section), "scene.toml").unwrap();
    }
    let m = err(&iso.replace("model = \"pore\"\n", ""));
    assert_eq!(
        m,
        "scene.toml: missing key model (give model = \"pore\", or \"flow\" for the flow rule)"
    );
    let m = err("");
    assert!(m.starts_with("scene.toml: missing key model"), "{m}");
    let m = err(&iso.replace("a0 = 1.0e-6", ""));
    assert_eq!(
        m,
        "scene.toml: missing key geometry.a0 (give a number (m, the initial pore radius))"
    );
    let m = err(&iso.replace("kind = \"step\"\n", ""));
    assert!(
        m.starts_with("scene.toml: missing key loading.kind (give one of \"step\""),
        "{m}"
    );
}

#[test]
fn bad_values_name_the_key_the_value_and_what_is_allowed() {
    let iso = builtin("iso-bench");
    let cases: &[(&str, &str, &str)] = &[
        (
            "a0 = 1.0e-6",
            "a0 = \"big\"",
            "scene.toml: geometry.a0 = \"big\": must be a number (m, the initial pore radius) (line 12)",
        ),
        (
            "a0 = 1.0e-6",
            "a0 = [1.0e-6]",
            "scene.toml: geometry.a0: got a list; must be a number (m, the initial pore radius)",
        ),
        (
            "paths = 10000",
            "paths = -5",
            "scene.toml: ensemble.paths = -5: must be a whole number of paths (>= 1)",
        ),
        (
            "paths = 10000",
            "paths = 1.5",
            "scene.toml: ensemble.paths = 1.5: must be a whole number of paths (>= 1)",
        ),
        (
            "method = \"euler\"",
            "method = \"rk4\"",
            "scene.toml: solver.method = \"rk4\": must be one of \"euler\", \"heun\", \"implicit\", \"platen15\", \"auto\"",
        ),
        (
            "sigma0 = 1.0e4",
            "sigma0 = 1.0e4\ncolor = 1",
            "scene.toml: noise.color: unknown key; [noise] takes kind, sigma0, spatial, c_fd, sigma_m, theta",
        ),
        (
            "[material]",
            "[materials]",
            "scene.toml: materials: unknown key; the scene takes model, description, [material]",
        ),
        (
            "thermal = false",
            "thermal = 0",
            "scene.toml: physics.thermal = 0: must be true or false",
        ),
        (
            "inertia = true",
            "inertia = \"maybe\"",
            "scene.toml: physics.inertia = \"maybe\": must be true, false or \"auto\"",
        ),
        (
            "times = 51",
            "times = -3",
            "scene.toml: output.times = -3: a count of output times must be >= 2",
        ),
        (
            "times = 51",
            "times = 2.5",
            "scene.toml: output.times = 2.5: must be a count of output times",
        ),
        (
            "variables = [\"a\", \"v\", \"alpha\"]",
            "variables = [\"a\", \"q\"]",
            "scene.toml: output.variables[1] = \"q\": must be one of a, v, alpha, b,",
        ),
        (
            "quantiles = [0.05, 0.5, 0.95]",
            "quantiles = [0.05, \"x\"]",
            "scene.toml: output.quantiles[1] = \"x\": must be a number strictly between 0 and 1",
        ),
        (
            "Y = 1.0e8",
            "Y = 1.0e8\nname = \"unobtainium\"",
            "material.name = \"unobtainium\": unknown built-in material 'unobtainium'; available: HMX",
        ),
    ];
    for (from, to, want) in cases {
        assert!(iso.contains(from), "{from}");
        let m = err(&iso.replacen(from, to, 1));
        assert!(m.starts_with(want), "\n got: {m}\nwant: {want}");
        in_project_words(&m);
    }
    // Syntax errors say where, without the parser's excerpt and caret.
    let m = err(&iso.replacen("a0 = 1.0e-6", "a0 = 1.0e-6 = 3", 1));
    assert!(
        m.starts_with("scene.toml: line 12: not valid TOML ("),
        "{m}"
    );
    assert!(!m.contains('^') && !m.contains('\n'), "{m}");
}

#[test]
fn integral_floats_are_counts() {
    let iso = builtin("iso-bench");
    let s = Scene::from_toml(
        &iso.replace("paths = 10000", "paths = 1e4")
            .replace("times = 51", "times = 51.0"),
        "x",
    )
    .unwrap();
    assert_eq!(s.ensemble.paths, 10000);
    assert_eq!(s.output.times, stochpore_core::scene::Times::Count(51));
}

#[test]
fn dict_like_sources_report_the_key_first() {
    // serde_json stands in for a Python dict (the binding's pythonize path
    // goes through the same `from_deserializer`).
    let base: serde_json::Value = serde_json::to_value(Scene::load("iso-bench").unwrap()).unwrap();
    let with = |path: &[&str], v: serde_json::Value| {
        let mut d = base.clone();
        let mut cur = &mut d;
        for k in &path[..path.len() - 1] {
            cur = cur.get_mut(*k).unwrap();
        }
        cur[path[path.len() - 1]] = v;
        from_deserializer(d).err().map(|e| e.to_string())
    };
    let m = with(&["geometry", "a0"], "big".into()).unwrap();
    assert_eq!(
        m,
        "geometry.a0 = \"big\": must be a number (m, the initial pore radius)"
    );
    let m = with(&["physics", "thermal"], "no".into()).unwrap();
    assert_eq!(m, "physics.thermal = \"no\": must be true or false");
    let m = with(&["noise", "kind"], 3.into()).unwrap();
    assert!(
        m.starts_with("noise.kind = 3: must be one of \"none\""),
        "{m}"
    );
    let mut d = base.clone();
    d.as_object_mut().unwrap().remove("material");
    let m = from_deserializer(d).err().unwrap().to_string();
    assert_eq!(
        m,
        "material: missing section (give name = \"HMX\" or rho, Y, eta)"
    );
    let e = with(&["output", "t_end"], serde_json::json!([1])).unwrap();
    assert!(
        e.starts_with("output.t_end: got a list; must be a number (s"),
        "{e}"
    );
}

#[test]
fn unknown_material_is_a_scene_key_error() {
    let text = builtin("hmx-step").replace("name = \"HMX\"", "name = \"HMY\"");
    match Scene::from_toml(&text, "x") {
        Err(Error::Invalid { key, value, reason }) => {
            assert_eq!(key, "material.name");
            assert_eq!(value, "\"HMY\"");
            assert!(reason.contains("available: HMX, HMX-draft"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}
