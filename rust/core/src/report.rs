//! The text reports both faces print (the `stochpore` CLI and the Python
//! package's console script): the plan as `check` shows it, the digest of a
//! run, the built-in materials table, and the units of the output variables.
//! They live beside the engine so that neither face copies the other's words.

use crate::Plan;
use crate::ensemble::{ColumnData, Stop, Table, Tables};
use crate::flow::plan::{FlowPlan, FlowPlanInfo};
use crate::scene::Var;
use crate::scene::material::builtin_materials;
use crate::scene::plan::PlanInfo;

/// The `steps` and `paths` lines of both models' plans: their infos are
/// different types with the same fields.
macro_rules! size_lines {
    ($line:ident, $info:expr) => {{
        let i = $info;
        $line(
            "steps",
            format!(
                "{} per path over {} output times",
                i.run.steps, i.run.output_times
            ),
        );
        $line(
            "paths",
            format!(
                "{} simulated ({} requested), seed {}, chunk {}",
                i.run.paths, i.run.paths_requested, i.run.seed, i.run.chunk
            ),
        );
    }};
}

/// `x` with `digits` significant digits, plain where that reads well
/// (1903, 0.45, 5765.26) and in exponent form otherwise (5.72e8).
fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    let s = format!("{:.*e}", digits.saturating_sub(1), x);
    let r: f64 = s.parse().unwrap_or(x);
    if (-3..6).contains(&e) {
        format!("{r}")
    } else {
        let (m, ex) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{ex}")
    }
}

/// The built-in materials as an aligned table, units in the header.
pub fn materials_table() -> String {
    let head = [
        "name",
        "rho (kg/m^3)",
        "cv (J/(kg K))",
        "Y1 (Pa)",
        "Tm (K)",
        "eta_m (Pa s)",
        "B (K)",
        "source",
    ];
    let f = |x: Option<f64>| x.map_or("-".to_string(), |x| sig(x, 6));
    let rows: Vec<[String; 8]> = builtin_materials()
        .iter()
        .map(|m| {
            let v = &m.values;
            [
                m.name.to_string(),
                f(v.rho),
                f(v.cv),
                f(v.y1),
                f(v.tm),
                f(v.eta_m),
                f(v.b),
                m.source.to_string(),
            ]
        })
        .collect();
    let mut w = head.map(str::len);
    for r in &rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let fmt = |cells: &[String]| -> String {
        let mut line = String::new();
        for (i, c) in cells.iter().enumerate() {
            let pad = w[i].saturating_sub(c.chars().count());
            match i {
                0 => line.push_str(&format!("{c}{}", " ".repeat(pad))),
                7 => line.push_str(&format!("  {c}")),
                _ => line.push_str(&format!("  {}{c}", " ".repeat(pad))),
            }
        }
        line.trim_end().to_string() + "\n"
    };
    let mut out = fmt(&head.map(String::from));
    for r in &rows {
        out.push_str(&fmt(r));
    }
    out.push_str(
        "units: rho kg/m^3, cv J/(kg K), Y1 Pa, Tm K, eta_m Pa s, B K; \
         Y(T) = Y1 (1 - T/Tm), eta(T) = eta_m exp[B (1/T - 1/Tm)]\n",
    );
    out
}

/// `check`'s note for a dt that is explicitly stable except near collapse.
fn collapse_limit_note(plan: &Plan) -> String {
    let st = &plan.stability;
    format!(
        "the explicit dt limit binds only below a = {:.3e} m ({:.3} a0), near the collapse \
         radius {:.3} a0: the viscous rate 4 eta (1 + x + x^2)/(rho a^2) grows as the pore \
         closes, so any fixed explicit step is exceeded just before collapse. That is expected \
         for a collapsing pore (the path is absorbed at the collapse radius) and does not \
         mean the scene is wrong; adaptive = true (steps halve there) or method = \"implicit\" \
         resolves the last approach",
        st.unstable_below,
        st.unstable_below / plan.model.a0,
        plan.model.a_min / plan.model.a0
    )
}

/// How a run with a target ended (empty without one).
pub fn stop_line(stop: &Stop) -> String {
    match stop.target_met {
        None => String::new(),
        Some(met) => format!(
            "target_sem {} after {} paths\n",
            if met {
                "met"
            } else {
                "NOT met (path cap reached)"
            },
            stop.paths
        ),
    }
}

/// The noise model in words, from its JSON form in the plan.
fn describe_noise(n: &serde_json::Value) -> String {
    let kind = n.get("kind").and_then(|k| k.as_str()).unwrap_or("none");
    let num = |k: &str| n.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    let white = n.get("white").and_then(|w| w.as_bool()).unwrap_or(false);
    let structure = if white { "white" } else { "uniform" };
    match kind {
        "none" => "none (one deterministic path)".into(),
        "uniform" => format!("uniform, sigma0 = {:e} Pa s^0.5", num("sigma")),
        "white" => format!("white, sigma0 = {:e} Pa m^0.5 s^0.5", num("sigma")),
        "constant" if white => format!("white, sigma0 = {:e} Pa m^0.5 s^0.5", num("sigma")),
        "constant" => format!("uniform, sigma0 = {:e} Pa s^0.5", num("sigma")),
        "draft_fd" => format!(
            "draft fluctuation-dissipation ({structure}): c_fd = {:e}, sigma_m = {:e} Pa s^0.5",
            num("c_fd"),
            num("sigma_m")
        ),
        "fdt" => format!(
            "consistent fluctuation-dissipation: theta = {:e} J",
            num("theta")
        ),
        other => other.to_string(),
    }
}

/// The plan as `check` prints it.
pub fn describe(plan: &Plan, info: &PlanInfo) -> String {
    let mut s = String::new();
    let st = &info.stability;
    let m = &info.material;
    let mut line = |k: &str, v: String| s.push_str(&format!("{k:<22} {v}\n"));
    let variant = serde_json::to_value(info.variant).unwrap_or_default();
    line("variant", variant.as_str().unwrap_or("?").to_string());
    line(
        "state",
        format!("{} values: {}", info.state_size, info.state),
    );
    line(
        "material",
        format!(
            "rho = {} kg/m^3, Y = {:.4e} Pa, eta = {:.4e} Pa s",
            m.rho, m.y, m.eta
        ),
    );
    for r in &info.reasons {
        line("why", r.clone());
    }
    if let Some(t) = &info.thermal_material {
        line(
            "thermal material",
            format!(
                "Y1 = {:.4e} Pa, Tm = {} K, eta_m = {:.4e} Pa s, B = {} K, cv = {} J/(kg K)",
                t.y1, t.tm, t.eta_m, t.b, t.cv
            ),
        );
    }
    line("noise", describe_noise(&info.noise));
    line(
        "solver",
        format!(
            "{:?} (strong order {}, weak order {}, {}); brownian {:?}",
            info.solver, info.strong_order, info.weak_order, info.calculus, info.brownian
        )
        .to_lowercase(),
    );
    line("dt", format!("{:e} s (largest step)", info.dt_max));
    if let Some(r) = &info.dt_rule {
        line("dt chosen", r.clone());
    }
    if let Some(r) = &info.shells_rule {
        line("shells chosen", r.rule.clone());
    }
    if let Some(a) = &info.adaptive {
        line(
            "adaptive",
            format!(
                "rtol {:e}, atol {:e} m, dt_min {:e} s ({} halvings at most); steps and \
                 rejected are output variables",
                a.rtol, a.atol, a.dt_min, a.max_level
            ),
        );
    }
    if let Some(n) = plan.expected_steps() {
        line(
            "expected steps",
            format!("about {n:.0} per path (the noise-free path; noise adds refinements)"),
        );
    }
    size_lines!(line, info);
    if let Some(t) = &plan.scene.ensemble.target_sem {
        let bound = match (t.relative, t.absolute) {
            (Some(r), _) => format!("sem <= {r:e} |mean|"),
            (None, Some(a)) => format!("sem <= {a:e}"),
            (None, None) => "?".into(),
        };
        line(
            "target",
            format!(
                "{bound} in {} cells, checked every {} paths; paths above is the cap",
                plan.target().ok().flatten().map_or(0, |t| t.cells.len()),
                t.batch
            ),
        );
    }
    line(
        "path-steps",
        format!("{:.3e}", info.run.paths as f64 * info.run.steps as f64),
    );
    line(
        "memory",
        format!(
            "about {:.1} MiB",
            info.memory_bytes as f64 / (1024.0 * 1024.0)
        ),
    );
    line(
        "collapse threshold",
        format!("P_c = {:.4e} Pa (static, at a0)", plan.p_threshold),
    );
    line("inertial time", format!("{:.3e} s", info.t_inertial));
    line(
        "explicit dt limit",
        format!(
            "{:.3e} s at a0, {:.3e} s at the collapse radius",
            st.dt_limit_at_a0, st.dt_limit_at_collapse
        ),
    );
    // The implicit method takes the viscous term at the new velocity, so the
    // limit above is for reference only.
    if plan.method == crate::scene::Method::Implicit {
        line(
            "note",
            "the viscous term is implicit: the explicit dt limit does not apply".to_string(),
        );
    } else if st.unstable_below > 0.0 && st.unstable_below <= 2.0 * plan.model.a_min {
        line("note", collapse_limit_note(plan));
    }
    for w in &info.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    if let Some(m) = &info.mlmc {
        s.push_str(&m.describe());
    }
    s
}

fn f64s<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(ColumnData::F64(v)) => v,
        _ => &[],
    }
}

/// The SI unit and meaning of an output variable, for the summary.
pub fn unit_of(var: &str) -> (&'static str, &'static str) {
    match var {
        "a" => ("m", "pore radius"),
        "v" => ("m/s", "pore wall velocity"),
        "alpha" => ("-", "distension"),
        "b" => ("m", "outer radius"),
        "porosity" => ("-", "porosity a^3/b^3"),
        "P" => ("Pa", "applied pressure"),
        "T_surface" => ("K", "pore-surface temperature"),
        "T_max" => ("K", "hottest shell temperature"),
        "hotspot_radius" => ("m", "outer radius of the hot spot"),
        "heat" => ("J", "heat in the shell, per pore"),
        "kinetic" => ("J", "kinetic energy, per pore"),
        "work" => ("J", "work of the applied pressure, per pore"),
        "balance" => ("J", "work - kinetic - heat, per pore"),
        "noise_work" => ("J", "work of the noise, per pore"),
        "steps" => ("steps", "steps taken per path"),
        "rejected" => ("steps", "rejected adaptive steps per path"),
        _ => ("", ""),
    }
}

/// The time unit that reads best for a window ending at `t_end` (s).
pub fn time_unit(t_end: f64) -> (f64, &'static str) {
    let m = t_end.abs();
    if m < 1e-12 {
        (1e15, "fs")
    } else if m < 1e-9 {
        (1e12, "ps")
    } else if m < 1e-6 {
        (1e9, "ns")
    } else if m < 1e-3 {
        (1e6, "µs")
    } else if m < 1.0 {
        (1e3, "ms")
    } else {
        (1.0, "s")
    }
}

/// A time (s) in `unit` (from `time_unit`), e.g. `0.3 ns`, `1.25 µs`.
pub fn fmt_time(t: f64, unit: (f64, &str)) -> String {
    let x = t * unit.0;
    let digits = if x == 0.0 { 0 } else { 4 };
    let s = format!("{x:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    format!("{s} {}", unit.1)
}

/// The digest of a run of the scene `name` (a file or a built-in name): the
/// scene, variant, solver, seed and paths first, then each variable in its
/// unit at up to six output times, the events and the energy balance.
pub fn summary(name: &str, plan: &Plan, t: &Tables, threads: usize, secs: f64) -> String {
    let nt = plan.grid.times.len();
    let nv = plan.vars.len();
    let (mean, std) = (f64s(&t.moments, "mean"), f64s(&t.moments, "std"));
    // Adaptive runs count their own steps: mean per path at t_end.
    let counted = |v: Var| {
        plan.vars
            .iter()
            .position(|&x| x == v)
            .map(|vi| mean[(nt - 1) * nv + vi])
    };
    // Richardson runs dt/2 and dt: three base grids' worth of steps.
    let runs = if plan.richardson { 3.0 } else { 1.0 };
    let steps = counted(Var::Steps).unwrap_or(runs * plan.grid.total_steps as f64);
    let tu = time_unit(plan.grid.times[nt - 1]);
    let dt_unit = time_unit(plan.scene.solver.base_dt());
    let variant = serde_json::to_value(plan.variant)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default();
    let solver = format!(
        "{}{}, dt {}{}{}",
        format!("{:?}", plan.method).to_lowercase(),
        if plan.adaptive.is_some() {
            " (adaptive)"
        } else {
            ""
        },
        fmt_time(plan.scene.solver.base_dt(), dt_unit),
        if plan.dt_rule.is_some() {
            " (chosen by the plan)"
        } else {
            ""
        },
        if plan.richardson { ", Richardson" } else { "" }
    );
    let mut s = format!(
        "scene {name}: {variant}, solver {solver}, seed {}, {} paths{}\n",
        plan.seed,
        plan.paths,
        if plan.paths < plan.scene.ensemble.paths {
            format!(
                " (one path stands for the {} asked: no noise)",
                plan.scene.ensemble.paths
            )
        } else {
            String::new()
        }
    );
    s.push_str(&format!(
        "{} paths x {:.0} steps{} on {} threads in {:.2} s ({:.1} ns per path-step)\n",
        plan.paths,
        steps,
        match counted(Var::Rejected) {
            Some(r) => format!(
                " (mean per path; {r:.1} rejected, {} base steps)",
                plan.grid.total_steps
            ),
            None if plan.richardson => " (Richardson: at dt/2 and at dt)".into(),
            None => String::new(),
        },
        threads,
        secs,
        secs * 1e9 / (plan.paths as f64 * steps).max(1.0)
    ));
    let picks = picks(nt);
    let qnames: Vec<String> = plan
        .quantiles
        .iter()
        .map(|&q| crate::ensemble::quantile_column(q))
        .collect();
    for (vi, var) in plan.vars.iter().enumerate() {
        let (unit, meaning) = unit_of(var.name());
        s.push_str(&format!(
            "\n{:<12} {:>12} {:>12}",
            var.name(),
            "mean",
            "std"
        ));
        for q in &qnames {
            s.push_str(&format!(" {q:>12}"));
        }
        match (unit, meaning) {
            ("", _) => {}
            ("-", m) => s.push_str(&format!("   (dimensionless: {m})")),
            (u, m) => s.push_str(&format!("   (in {u}: {m})")),
        }
        s.push('\n');
        for &k in &picks {
            let r = k * nv + vi;
            s.push_str(&format!(
                "t = {:<8} {:>12.5e} {:>12.5e}",
                fmt_time(plan.grid.times[k], tu),
                mean[r],
                std[r]
            ));
            for q in &qnames {
                // MLMC tables have no quantile columns.
                let x = f64s(&t.moments, q).get(r).copied().unwrap_or(f64::NAN);
                s.push_str(&format!(" {x:>12.5e}"));
            }
            s.push('\n');
        }
    }
    let (frac, sem) = (f64s(&t.events, "fraction"), f64s(&t.events, "sem"));
    let (events, hit) = (strs(&t.events, "event"), f64s(&t.events, "t_hit_mean"));
    s.push('\n');
    // Rows run over the output times per event: the last of each block is t_end.
    for r in (nt - 1..events.len()).step_by(nt) {
        s.push_str(&format!(
            "{} by t_end = {:.4e} s: {:.4} (sem {:.2e}), mean hitting time {:.4e} s\n",
            events[r],
            plan.grid.times[nt - 1],
            frac[r],
            sem[r],
            hit.get(r).copied().unwrap_or(f64::NAN)
        ));
    }
    if let (Some(b), Some(w)) = (
        rows_for(t, "balance").last().copied(),
        rows_for(t, "work").last().copied(),
    ) {
        let mean = f64s(&t.moments, "mean");
        let terms = if rows_for(t, "noise_work").is_empty() {
            "work"
        } else {
            "work + noise_work"
        };
        s.push_str(&format!(
            "energy balance at t_end: mean({terms} - kinetic - heat) = {:.4e} J ({:.3e} of the mean work)\n",
            mean[b],
            mean[b] / mean[w]
        ));
    }
    s.push_str(&crate::ensemble::mlmc::summary(t));
    s
}

/// Rows of the moments table of one variable, in time order.
fn rows_for(t: &Tables, var: &str) -> Vec<usize> {
    strs(&t.moments, "variable")
        .iter()
        .enumerate()
        .filter(|(_, v)| *v == var)
        .map(|(i, _)| i)
        .collect()
}

fn strs<'a>(t: &'a Table, name: &str) -> &'a [String] {
    match t.column(name) {
        Some(ColumnData::Str(v)) => v,
        _ => &[],
    }
}

/// The plan of a `model = "flow"` scene as `check` prints it.
pub fn describe_flow(info: &FlowPlanInfo) -> String {
    let mut s = String::new();
    let mut line = |k: &str, v: String| s.push_str(&format!("{k:<22} {v}\n"));
    line("model", format!("flow ({})", info.variant));
    line("control", info.control.to_string());
    line(
        "yield",
        serde_json::to_string(&info.yield_surface).unwrap_or_default(),
    );
    line(
        "potential",
        serde_json::to_string(&info.potential).unwrap_or_default(),
    );
    line(
        "perzyna",
        format!(
            "eta_v = {:e} s, m = {}, f_ref = {:e} Pa",
            info.perzyna.eta_v, info.perzyna.m, info.perzyna.f_ref
        ),
    );
    line(
        "noise",
        match &info.noise {
            None => "none (one deterministic path)".to_string(),
            Some(n) => serde_json::to_string(n).unwrap_or_default(),
        },
    );
    line(
        "solver",
        format!("{:?} (strong order {})", info.solver, info.strong_order).to_lowercase(),
    );
    line("dt", format!("{:e} s (largest step)", info.dt_max));
    size_lines!(line, info);
    line(
        "explicit dt limit",
        format!(
            "{:.3e} s (stiffness rate {:.3e} 1/s)",
            info.stability.dt_limit, info.stability.stiffness_rate
        ),
    );
    line("variables", info.variables.join(", "));
    for r in &info.reasons {
        line("why", r.clone());
    }
    for w in &info.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    if let Some(m) = &info.mlmc {
        s.push_str(&m.describe());
    }
    s
}

/// The digest of a flow run: each variable at up to six output times, then
/// the work-window table.
pub fn flow_summary(
    plan: &FlowPlan,
    t: &Tables,
    work: &Table,
    threads: usize,
    secs: f64,
) -> String {
    let mut s = format!(
        "{} paths x {} steps on {} threads in {:.2} s ({:.1} ns per path-step)\n",
        plan.paths,
        plan.total_steps,
        threads,
        secs,
        secs * 1e9 / (plan.paths as f64 * plan.total_steps as f64).max(1.0)
    );
    let nt = plan.times.len();
    let nv = plan.var_names.len();
    let (mean, std) = (f64s(&t.moments, "mean"), f64s(&t.moments, "std"));
    for (vi, name) in plan.var_names.iter().enumerate() {
        s.push_str(&format!("\n{name:<14} {:>13} {:>13}\n", "mean", "std"));
        for k in picks(nt) {
            let r = k * nv + vi;
            s.push_str(&format!(
                "t={:<12.4e} {:>13.5e} {:>13.5e}\n",
                plan.times[k], mean[r], std[r]
            ));
        }
    }
    s.push_str(&crate::ensemble::mlmc::summary(t));
    if work.rows() > 0 {
        s.push_str(&format!(
            "\n{:>10} {:>10} {:>9} {:>9} {:>12} {:>11}\n",
            "t", "window", "p_neg", "sem", "ft_slope", "sem"
        ));
        let cols = [
            "t",
            "window",
            "p_neg",
            "p_neg_sem",
            "ft_slope",
            "ft_slope_sem",
        ];
        let c: Vec<&[f64]> = cols.iter().map(|n| f64s(work, n)).collect();
        for (i, t) in c[0].iter().enumerate() {
            s.push_str(&format!(
                "{:>10.4e} {:>10.4e} {:>9.4} {:>9.2e} {:>12.4e} {:>11.2e}\n",
                t, c[1][i], c[2][i], c[3][i], c[4][i], c[5][i]
            ));
        }
    }
    s
}

/// Up to six output times, evenly spread, first and last included.
fn picks(nt: usize) -> Vec<usize> {
    if nt <= 6 {
        (0..nt).collect()
    } else {
        (0..6).map(|i| i * (nt - 1) / 5).collect()
    }
}
