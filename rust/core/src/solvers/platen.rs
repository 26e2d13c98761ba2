//! Platen's explicit strong order 1.5 scheme for additive noise (Kloeden and
//! Platen 1992, eq. 11.2.19), written for this model's structure: da = v dt,
//! dv = f(t, a, v) dt + g(a) dW. With supporting values
//!   Y± = (a + v h, v + f h ± g sqrt(h))   at t + h,
//! and Delta Z = int (W_r - W_t) dr over the step,
//!   a' = a + v h + f h^2 / 2 + g Delta Z,
//!   v' = v + (f+ + 2 f + f-) h / 4 + g Delta W + (f+ - f-) Delta Z / (2 sqrt h)
//!        + (g(a + v h) - g(a)) (Delta W - Delta Z / h).
//! Expanding f± reproduces every term of the order 1.5 strong Taylor scheme:
//! the last term is L^0 g (h Delta W - Delta Z) = v g'(a) (...), which the
//! textbook additive scheme lacks because its g is constant; L^1 g = g dg/dv
//! vanishes, so no iterated integral beyond Delta Z appears. Strong order 1.5,
//! weak order 2, deterministic order 2 (it reduces to Heun).
//!
//! Dry friction enters f with the sign of the step's starting velocity. With
//! friction, a stuck pore (v = 0) or a step whose velocity would cross zero
//! takes the Moreau-projected Euler step instead: the set-valued friction is
//! exact there, at first order, only at those instants.

use super::{Scheme, Stages, State, Step, scheme_info};
use crate::lanes::Real;
use crate::models::{Model, SecondOrder, StageForces};

scheme_info!(Platen15: "platen15", strong 1.5, weak 2.0, "ito", deterministic 2.0, stages 3, NEEDS_AREA, EMBEDDED);

impl<M: SecondOrder, R: Real> Scheme<M, R> for Platen15 {
    /// The step, and the (Moreau-projected) Euler step from the same first
    /// stage as the embedded solution.
    #[inline(always)]
    fn step_into(model: &M, s: &State<R>, ws: &mut Stages<M, R>, k: Step<R, R>) {
        let (s, Step { t, h, dw, dz, load }) = (*s, k);
        let (hr, zero, one) = (R::splat(h), R::splat(0.0), R::splat(1.0));
        let sqh = R::splat(h.sqrt());
        let (f0, x0) = model.forces_near(s.a, s.v, R::splat(load.at(t)), s.hint);
        // sgn(v): the friction's direction while the pore moves.
        let sgn = s.v.select_le(zero, zero, one) - (-s.v).select_le(zero, zero, one);
        let drift = |f: &crate::models::Forces<R>, v: R| f.drift(v) - f.friction * sgn;
        let d0 = drift(&f0, s.v);
        let a_s = s.a + s.v * hr;
        let amin = R::splat(model.collapse_radius());
        let (v_up, v_dn) = (
            s.v + d0 * hr + f0.noise * sqh,
            s.v + d0 * hr - f0.noise * sqh,
        );
        let p1 = R::splat(load.at(t + h));
        // Both supports share a_s, so one hint (and one shell) serves both.
        let (fp, xp) = model.forces_near(a_s, v_up, p1, x0);
        let (fm, _) = model.forces_near(a_s, v_dn, p1, x0);
        let (dp, dm) = (drift(&fp, v_up), drift(&fm, v_dn));
        let quarter = R::splat(0.25);
        let a_new = s.a + s.v * hr + R::splat(0.5 * h * h) * d0 + f0.noise * dz;
        let v_new = s.v
            + quarter * (dp + R::splat(2.0) * d0 + dm) * hr
            + f0.noise * dw
            + (dp - dm) * dz / (R::splat(2.0) * sqh)
            + (fp.noise - f0.noise) * (dw - dz / hr);
        // Where the pore is stuck, would reverse, or the support leaves the
        // domain (a + v h <= a_min, where 1/a terms may be NaN): the Moreau step.
        // Without dry friction the smooth step holds through v = 0 too.
        let r0 = StageForces {
            f: f0,
            v: s.v,
            drift: f0.drift(s.v),
            hint: x0,
        };
        let mut euler = s;
        model.combine(&s, &[(1.0, &r0)], t, h, dw, p1, &mut euler);
        let friction = f0.friction.select_le(zero, zero, one);
        let crossing = (v_new * sgn).select_le(zero, one, zero);
        let outside = a_s.select_le(amin, one, zero);
        let moreau = friction * crossing + outside;
        ws.hi = State {
            a: moreau.select_le(zero, a_new, euler.a),
            v: moreau.select_le(zero, v_new, euler.v),
            hint: moreau.select_le(zero, xp, euler.hint),
        };
        ws.lo = euler;
    }
}
