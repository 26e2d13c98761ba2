//! Hard cases at the scheme level (the ensemble-level suite is
//! tests/test_hard_cases.py): a thin shell expanding under runaway tension
//! reaches radii where the model's forces are no longer finite numbers. A
//! step from such a state must not return a finite state, or the runner,
//! which checks only for a <= a_min and a non-finite (a, v), records garbage.

use stochpore_core::lanes::Real;
use stochpore_core::models::SecondOrder;
use stochpore_core::models::loading::Linear;
use stochpore_core::models::pore_iso::PoreIso;
use stochpore_core::noise::NoiseGain;
use stochpore_core::solvers::{Euler, Heun, Implicit, Platen15, Scheme, State};

const RHO: f64 = 1900.0;
const A0: f64 = 1.0e-6;
const ALPHA0: f64 = 50.0;
const P: f64 = -1.0e8; // tension (Pa)

fn thin_shell(y: f64) -> PoreIso {
    let vol = A0.powi(3) / (ALPHA0 - 1.0);
    PoreIso::new(RHO, y, 0.01, vol, A0, 0.02 * A0, NoiseGain::None)
}

fn step<S: Scheme<PoreIso>>(m: &PoreIso, a: f64, v: f64) -> State {
    let load = Linear { c0: P, c1: 0.0 };
    S::step(m, State::at(a, v), 0.0, 1.0e-12, 0.0, load)
}

/// The outcome the runner can act on: either finite forces (and then a
/// finite step), or a non-finite state it reports as SimulationError.
fn assert_detectable<S: Scheme<PoreIso>>(m: &PoreIso, a: f64, v: f64) {
    let f = m.forces(a, v, P);
    let finite = [f.accel, f.damping, f.friction, f.noise]
        .iter()
        .all(|x| x.is_finite());
    let s = step::<S>(m, a, v);
    assert!(
        finite || !(s.a.is_finite() && s.v.is_finite()),
        "{}: forces {f:?} at a = {a:e} m but the step returned the finite state {s:?}",
        S::NAME
    );
}

/// Below the overflow of a^3 the forces are finite and so is the step.
#[test]
fn thin_shell_forces_are_finite_while_a_cubed_is() {
    for y in [0.0, 1.0e7] {
        let m = thin_shell(y);
        for a in [1.0e-3, 1.0, 1.0e30, 1.0e100] {
            let f = m.forces(a, 1.0e3, P);
            assert!(
                f.accel.is_finite() && f.friction.is_finite(),
                "{a:e}: {f:?}"
            );
        }
    }
}

/// Under runaway tension a^3 overflows: 1 / (rho a (1 - a/b)) is inf and the
/// friction capacity 2 Y ln(b/a) / m is 0 * inf = NaN (also for Y = 0). Every
/// scheme must carry that NaN into its result, so the runner reports it;
/// `Real::coulomb` once mapped a NaN to v = 0 and froze the path at a huge
/// radius instead.
#[test]
fn a_step_from_non_finite_forces_is_not_finite() {
    for y in [0.0, 1.0e7] {
        let m = thin_shell(y);
        let (a, v) = (1.0e150, 1.0e10);
        assert_detectable::<Euler>(&m, a, v);
        assert_detectable::<Heun>(&m, a, v);
        assert_detectable::<Implicit>(&m, a, v);
        assert_detectable::<Platen15>(&m, a, v);
    }
}

/// The Coulomb projection of a NaN is NaN.
#[test]
fn coulomb_propagates_nan() {
    assert!(f64::NAN.coulomb(1.0).is_nan());
    assert!(1.0_f64.coulomb(f64::NAN).is_nan());
    assert!(f64::INFINITY.coulomb(f64::NAN).is_nan());
}

/// Platen15 alone already reports the blow-up (the reference behaviour).
#[test]
fn platen15_step_from_non_finite_forces_is_not_finite() {
    for y in [0.0, 1.0e7] {
        assert_detectable::<Platen15>(&thin_shell(y), 1.0e150, 1.0e10);
    }
}
