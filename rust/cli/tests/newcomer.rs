//! The CLI's words for a newcomer (issue 15): counts on the command line,
//! exit codes of bad flags, the materials table and the time units.

use std::ffi::OsString;
use stochpore_cli::{
    EXIT_BAD_INPUT, EXIT_OK, fmt_time, main_with, materials_table, parse_count, time_unit, unit_of,
};

fn run(args: &[&str]) -> i32 {
    let mut v: Vec<OsString> = vec!["stochpore".into()];
    v.extend(args.iter().map(OsString::from));
    main_with(v, &mut || false)
}

#[test]
fn counts_accept_integral_floats_and_name_what_is_allowed() {
    assert_eq!(parse_count("100000", 1, "a number of paths"), Ok(100_000));
    assert_eq!(parse_count("1e5", 1, "a number of paths"), Ok(100_000));
    assert_eq!(parse_count("1_000", 1, "a number of paths"), Ok(1000));
    assert_eq!(parse_count("0", 0, "a seed"), Ok(0));
    assert_eq!(
        parse_count("0", 1, "a number of threads"),
        Err("must be a number of threads >= 1".into())
    );
    assert_eq!(
        parse_count("-5", 1, "a number of paths"),
        Err("must be a number of paths >= 1, not negative".into())
    );
    assert_eq!(
        parse_count("1.5", 1, "a number of paths"),
        Err("must be a number of paths (a whole number >= 1)".into())
    );
    assert_eq!(
        parse_count("abc", 1, "a number of paths"),
        Err("must be a number of paths (a whole number >= 1, e.g. 1000 or 1e5)".into())
    );
    assert!(parse_count("inf", 1, "a number of paths").is_err());
    assert!(parse_count("1e30", 1, "a number of paths").is_err());
}

#[test]
fn bad_flags_exit_2() {
    for args in [
        ["check", "iso-bench", "--threads", "0"],
        ["check", "iso-bench", "--paths", "-5"],
        ["check", "iso-bench", "--paths", "1.5"],
        ["check", "iso-bench", "--paths", "x"],
    ] {
        assert_eq!(run(&args), EXIT_BAD_INPUT, "{args:?}");
    }
    assert_eq!(
        run(&["check", "iso-bench", "--paths", "1e3", "--json"]),
        EXIT_OK
    );
}

#[test]
fn materials_table_has_units_and_aligned_columns() {
    let t = materials_table();
    let lines: Vec<&str> = t.lines().collect();
    assert!(lines[0].starts_with("name"), "{}", lines[0]);
    for col in [
        "rho (kg/m^3)",
        "cv (J/(kg K))",
        "Y1 (Pa)",
        "Tm (K)",
        "eta_m (Pa s)",
        "B (K)",
    ] {
        let end = lines[0].find(col).unwrap() + col.len();
        for row in &lines[1..lines.len() - 1] {
            let b = row.as_bytes();
            assert!(b[end - 1] != b' ' && b[end] == b' ', "{col}: {row}");
        }
    }
    assert!(t.contains("HMX        ") && t.contains(" 5.72e8 ") && t.contains(" 5765.26 "));
}

#[test]
fn times_and_units_read_well() {
    assert_eq!(fmt_time(3e-10, time_unit(1.5e-9)), "0.3 ns");
    assert_eq!(fmt_time(0.0, time_unit(1.5e-9)), "0 ns");
    assert_eq!(fmt_time(1e-12, time_unit(1e-12)), "1 ps");
    assert_eq!(fmt_time(1.25e-6, time_unit(2e-6)), "1.25 µs");
    assert_eq!(fmt_time(2.0, time_unit(10.0)), "2 s");
    assert_eq!(unit_of("a").0, "m");
    assert_eq!(unit_of("v").0, "m/s");
    assert_eq!(unit_of("P").0, "Pa");
    assert_eq!(unit_of("T_surface").0, "K");
    for e in ["heat", "kinetic", "work", "balance", "noise_work"] {
        assert_eq!(unit_of(e).0, "J", "{e}");
    }
    assert_eq!(unit_of("alpha").0, "-");
}
