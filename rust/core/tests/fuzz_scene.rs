//! A bounded, seeded fuzz of the scene front (issue 15): the built-in pore
//! scenes' TOML texts and their dict forms (serde_json values, the shape of a
//! Python dict), mutated byte-, line- and value-wise, go through parse,
//! validate and plan. Every outcome is either an `Error` whose message starts
//! with the file, a key name or "scene" (in the project's words, one line),
//! or a plan whose numbers are free of NaN and whose step grid is finite. No
//! panic (caught and reported with the input), no hang (each case is timed).
//!
//! Sized to run about a minute in all under `cargo test` (debug profile,
//! opt-level 1); `FUZZ_SCENE_CASES` sets the cases per test.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};
use stochpore_core::scene::builtin::builtin_toml;
use stochpore_core::scene::parse::from_deserializer;
use stochpore_core::{Error, Overrides, Plan, Scene};

const SCENES: [&str; 3] = ["iso-bench", "hmx-step", "hmx-hotspot"];
const SEED: [u8; 32] = *b"stochpore scene fuzz, issue 15!!";
/// Longest a single parse + validate + plan may take (a hang).
const CASE_LIMIT: Duration = Duration::from_secs(5);

const KEYS: [&str; 11] = [
    "model",
    "description",
    "material",
    "geometry",
    "loading",
    "physics",
    "noise",
    "solver",
    "ensemble",
    "output",
    "scene",
];

const SERDE_WORDS: [&str; 9] = [
    "invalid type",
    "invalid value",
    "expected u64",
    "expected f64",
    "unknown variant",
    "unknown field",
    "missing field",
    "expected either",
    "TOML parse error",
];

const VALUES: [&str; 34] = [
    "0",
    "-1",
    "1",
    "2",
    "-0.0",
    "1.5",
    "0.5",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "1e-308",
    "5e-324",
    "1e30",
    "1e-30",
    "9223372036854775807",
    "-9223372036854775808",
    "1e5",
    "\"x\"",
    "\"auto\"",
    "\"tree\"",
    "\"white\"",
    "\"table\"",
    "\"HMX\"",
    "\"drop\"",
    "true",
    "false",
    "[]",
    "[1, 2]",
    "[0.0, 1e-10, 2e-10]",
    "[\"a\", \"T_max\"]",
    "{}",
    "{ a = [0.0, 1e-6] }",
    "\"1e-12\"",
];

const LINES: [&str; 30] = [
    "[solver]",
    "[physics]",
    "[noise]",
    "[ensemble]",
    "[ensemble.target_sem]",
    "[output]",
    "adaptive = true",
    "adaptive = false",
    "richardson = true",
    "method = \"auto\"",
    "method = \"implicit\"",
    "method = \"platen15\"",
    "brownian = \"tree\"",
    "dt_min = 1e-20",
    "dt_max = 1e-9",
    "rtol = 0.5",
    "thermal = true",
    "inertia = \"auto\"",
    "inertia = false",
    "shells = 4096",
    "kind = \"table\"",
    "times = [0.0, 1e-10]",
    "values = [0.0, 1e9]",
    "relative = 0.01",
    "histogram_bins = 3",
    "histogram_range = { a = [0.0, 1e-6] }",
    "profiles = true",
    "T_ign = 400.0",
    "sample_paths = 3",
    "alpha0 = 1.5",
];

#[derive(Debug, Clone)]
enum Mutation {
    FlipBit(usize, u8),
    SetDigit(usize, u8),
    SetByte(usize, u8),
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    InsertLine(usize, usize),
    ReplaceValue(usize, usize),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => (any::<usize>(), 0u8..8).prop_map(|(p, b)| Mutation::FlipBit(p, b)),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Mutation::SetByte(p, b)),
        // A digit for a digit keeps the text TOML and changes a number.
        2 => (any::<usize>(), b'0'..=b'9').prop_map(|(p, b)| Mutation::SetDigit(p, b)),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        2 => (any::<usize>(), 0..LINES.len()).prop_map(|(a, b)| Mutation::InsertLine(a, b)),
        4 => (any::<usize>(), 0..VALUES.len()).prop_map(|(a, b)| Mutation::ReplaceValue(a, b)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut bytes = text.as_bytes().to_vec();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let n = lines.len().max(1);
    match *m {
        Mutation::FlipBit(p, b) if !bytes.is_empty() => {
            let i = p % bytes.len();
            bytes[i] ^= 1 << b;
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        Mutation::SetByte(p, b) if !bytes.is_empty() => {
            let i = p % bytes.len();
            bytes[i] = b;
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        Mutation::SetDigit(p, b) => {
            let digits: Vec<usize> = (0..bytes.len())
                .filter(|&i| bytes[i].is_ascii_digit())
                .collect();
            if !digits.is_empty() {
                bytes[digits[p % digits.len()]] = b;
            }
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        Mutation::Truncate(p) => {
            let i = p % (bytes.len() + 1);
            return String::from_utf8_lossy(&bytes[..i]).into_owned();
        }
        Mutation::DeleteLine(i) if !lines.is_empty() => {
            lines.remove(i % n);
        }
        Mutation::DuplicateLine(i) if !lines.is_empty() => {
            let l = lines[i % n].clone();
            lines.insert(i % n, l);
        }
        Mutation::SwapLines(a, b) if !lines.is_empty() => lines.swap(a % n, b % n),
        Mutation::InsertLine(i, l) => lines.insert(i % (lines.len() + 1), LINES[l].to_string()),
        Mutation::ReplaceValue(i, v) => {
            // The value of the i-th `key = value` line (comments dropped).
            let kv: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = ") && !lines[k].starts_with('#'))
                .collect();
            if !kv.is_empty() {
                let k = kv[i % kv.len()];
                let key = lines[k].split(" = ").next().unwrap_or("").to_string();
                lines[k] = format!("{key} = {}", VALUES[v]);
            }
        }
        _ => {}
    }
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// The message of a refused scene: one line, led by the file, a key or
/// "scene", in the project's words.
fn check_message(e: &Error, input: &str) -> Result<(), TestCaseError> {
    let m = e.to_string();
    // An unknown key is the key the message concerns.
    let first = m.split([' ', ':', '=']).next().unwrap_or("");
    let unknown = m.starts_with(&format!("{first}: unknown key;"))
        || m.starts_with(&format!(
            "fuzz.toml: {}",
            &m["fuzz.toml: ".len().min(m.len())..]
        )) && m.contains(": unknown key;");
    let ok_start = m.starts_with("fuzz.toml: ")
        || unknown
        || KEYS.iter().any(|k| {
            m.starts_with(k)
                && m[k.len()..]
                    .chars()
                    .next()
                    .is_none_or(|c| matches!(c, '.' | ' ' | ':' | '['))
        });
    prop_assert!(e.is_bad_input(), "not a bad-input error: {m}\n{input}");
    prop_assert!(ok_start, "message does not start with a key: {m}\n{input}");
    prop_assert!(!m.contains('\n'), "multi-line message: {m}");
    for w in SERDE_WORDS {
        prop_assert!(!m.contains(w), "`{w}` in: {m}\n{input}");
    }
    Ok(())
}

/// A plan that validated has no NaN anywhere, and a finite step grid.
fn check_plan(p: &Plan, input: &str) -> Result<(), TestCaseError> {
    let g = &p.grid;
    prop_assert!(!g.segments.is_empty() && g.total_steps > 0, "{input}");
    for s in &g.segments {
        let end = s.t0 + s.h * s.steps as f64;
        for x in [s.t0, s.h, s.sqrt_h, end, s.load.at(s.t0), s.load.at(end)] {
            prop_assert!(x.is_finite(), "grid {s:?}\n{input}");
        }
        prop_assert!(s.h > 0.0 && s.steps > 0, "{s:?}\n{input}");
    }
    for x in g.times.iter().chain(&g.pressure) {
        prop_assert!(x.is_finite(), "times/pressure\n{input}");
    }
    let m = &p.model;
    for x in [m.rho, m.y, m.eta, m.a0, m.a_min, p.scene.solver.dt] {
        prop_assert!(x.is_finite(), "model {x}\n{input}");
    }
    prop_assert!(m.a_min > 0.0, "a_min = 0\n{input}");
    let st = &p.stability;
    let info = p.info(1);
    for x in [
        st.rate_at_a0,
        st.rate_at_collapse,
        st.dt_limit_at_a0,
        st.dt_limit_at_collapse,
        st.unstable_below,
        p.t_inertial,
        info.dt_max,
        info.strong_order,
        info.weak_order,
        p.hotspot_t,
        p.p_threshold,
    ] {
        prop_assert!(!x.is_nan(), "NaN in the plan\n{input}");
    }
    // Every number of the plan as Python and `check --json` see it (NaN
    // would serialize as null; only Option fields may be null).
    let v = serde_json::to_value(&info).unwrap();
    prop_assert!(no_nan(&v), "NaN (null) in plan info {v}\n{input}");
    Ok(())
}

fn no_nan(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Number(n) => n.as_f64().is_some_and(|x| !x.is_nan()),
        serde_json::Value::Array(a) => a.iter().all(no_nan),
        serde_json::Value::Object(o) => o.iter().all(|(_, x)| no_nan(x)),
        _ => true,
    }
}

/// Cases of one test: `FUZZ_SCENE_CASES`, else `default` (sized so that
/// both tests together take about a minute of CPU in the debug profile).
fn cases(default: u32) -> u32 {
    std::env::var("FUZZ_SCENE_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 2000,
        rng_algorithm: RngAlgorithm::ChaCha,
        ..Config::default()
    };
    // `FUZZ_SCENE_SEED` (a number) explores other inputs; CI uses `SEED`.
    let mut seed = SEED;
    if let Some(n) = std::env::var("FUZZ_SCENE_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
    {
        seed[..8].copy_from_slice(&n.to_le_bytes());
    }
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed))
}

/// Parse, validate and plan `input`; a panic or a hang fails the case.
fn front<F>(input: &str, f: F) -> Result<(), TestCaseError>
where
    F: FnOnce() -> stochpore_core::Result<Plan>,
{
    let t = Instant::now();
    let out = catch_unwind(AssertUnwindSafe(f));
    let took = t.elapsed();
    prop_assert!(took < CASE_LIMIT, "took {took:?}:\n{input}");
    match out {
        Err(_) => Err(TestCaseError::fail(format!("panicked on:\n{input}"))),
        Ok(Err(e)) => check_message(&e, input),
        Ok(Ok(p)) => check_plan(&p, input),
    }
}

#[test]
fn toml_texts_through_parse_validate_and_plan() {
    let texts: Vec<&str> = SCENES.iter().map(|s| builtin_toml(s).unwrap()).collect();
    let strategy = (0..texts.len(), prop::collection::vec(mutation(), 1..3));
    let started = Instant::now();
    let accepted = std::cell::Cell::new(0u32);
    let refused = std::cell::Cell::new(0u32);
    runner(cases(500_000))
        .run(&strategy, |(k, ms)| {
            let text = ms.iter().fold(texts[k].to_string(), |t, m| apply(&t, m));
            let r = front(&text, || {
                Scene::from_toml(&text, "fuzz.toml")
                    .and_then(|s| Plan::new(&s, &Overrides::default()))
            });
            match Scene::from_toml(&text, "fuzz.toml") {
                Ok(_) => accepted.set(accepted.get() + 1),
                Err(_) => refused.set(refused.get() + 1),
            }
            r
        })
        .unwrap();
    let (accepted, refused) = (accepted.get(), refused.get());
    eprintln!(
        "FUZZ toml: {} cases ({accepted} parse, {refused} refused by the parser) in {:.1} s",
        accepted + refused,
        started.elapsed().as_secs_f64()
    );
    assert!(accepted > 0 && refused > 0);
}

/// A dict mutation: where, and what.
#[derive(Debug, Clone)]
enum DictMutation {
    Set(usize, usize),
    Delete(usize),
    AddUnknown(usize),
}

fn json_values() -> Vec<serde_json::Value> {
    use serde_json::json;
    vec![
        json!(0),
        json!(-1),
        json!(-5),
        json!(1),
        json!(2.5),
        json!(1e5),
        json!(-1e-6),
        json!(1e308),
        json!(5e-324),
        json!("x"),
        json!("1e-6"),
        json!("auto"),
        json!(true),
        json!(false),
        json!(null),
        json!([]),
        json!([1e-6]),
        json!(["a", "v"]),
        json!({}),
        json!({"x": 1}),
    ]
}

/// The paths of every value in a JSON tree (keys and indices).
fn paths(v: &serde_json::Value, here: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                here.push(k.clone());
                out.push(here.clone());
                paths(x, here, out);
                here.pop();
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                here.push(i.to_string());
                out.push(here.clone());
                paths(x, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

fn slot<'a>(v: &'a mut serde_json::Value, path: &[String]) -> Option<&'a mut serde_json::Value> {
    let mut cur = v;
    for k in path {
        cur = match cur {
            serde_json::Value::Object(o) => o.get_mut(k)?,
            serde_json::Value::Array(a) => a.get_mut(k.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

#[test]
fn dicts_through_parse_validate_and_plan() {
    let bases: Vec<serde_json::Value> = SCENES
        .iter()
        .map(|s| serde_json::to_value(Scene::load(s).unwrap()).unwrap())
        .collect();
    let all_paths: Vec<Vec<Vec<String>>> = bases
        .iter()
        .map(|b| {
            let mut out = Vec::new();
            paths(b, &mut Vec::new(), &mut out);
            out
        })
        .collect();
    let values = json_values();
    let m = prop_oneof![
        4 => (any::<usize>(), 0..values.len()).prop_map(|(p, v)| DictMutation::Set(p, v)),
        1 => any::<usize>().prop_map(DictMutation::Delete),
        1 => any::<usize>().prop_map(DictMutation::AddUnknown),
    ];
    let strategy = (0..bases.len(), prop::collection::vec(m, 1..3));
    let started = Instant::now();
    let n = std::cell::Cell::new(0u32);
    runner(cases(400_000))
        .run(&strategy, |(k, ms)| {
            let mut d = bases[k].clone();
            let ps = &all_paths[k];
            let mut touched = Vec::new();
            for m in &ms {
                let (p, what) = match m {
                    DictMutation::Set(p, v) => (&ps[p % ps.len()], Some(values[*v].clone())),
                    DictMutation::Delete(p) | DictMutation::AddUnknown(p) => {
                        (&ps[p % ps.len()], None)
                    }
                };
                touched.push(p.join("."));
                match (m, what) {
                    (DictMutation::Set(..), Some(v)) => {
                        if let Some(s) = slot(&mut d, p) {
                            *s = v;
                        }
                    }
                    (DictMutation::Delete(_), _) => {
                        let (last, parent) = p.split_last().unwrap();
                        match slot(&mut d, parent) {
                            Some(serde_json::Value::Object(o)) => {
                                o.remove(last);
                            }
                            Some(serde_json::Value::Array(a)) => {
                                if let Ok(i) = last.parse::<usize>() {
                                    if i < a.len() {
                                        a.remove(i);
                                    }
                                }
                            }
                            _ => {}
                        }
                    }
                    _ => {
                        let parent = &p[..p.len() - 1];
                        if let Some(serde_json::Value::Object(o)) = slot(&mut d, parent) {
                            o.insert("colour".into(), serde_json::json!(1));
                        }
                    }
                }
            }
            n.set(n.get() + 1);
            let input = format!("{touched:?}: {d}");
            let dict = d.clone();
            front(&input, move || {
                from_deserializer(dict).and_then(|s| Plan::new(&s, &Overrides::default()))
            })
        })
        .unwrap();
    eprintln!(
        "FUZZ dict: {} cases in {:.1} s",
        n.get(),
        started.elapsed().as_secs_f64()
    );
}
