//! Which schemes the compiled model's noise structure admits, and the
//! reason `check` shows for the plan's orders.

use super::Plan;
use crate::ensemble::pore_path::PathModel;
use crate::models::pore_energy::PoreEnergy;
use crate::models::pore_iso::PoreIso;
use crate::models::{Model, Structure};
use crate::scene::schema::Method;

/// The noise structure of the model a plan runs: the (a, v) model in SIMD
/// lanes, or the per-path variant on top of it.
pub(super) fn structure(model: &PoreIso, path_model: Option<&PathModel>) -> Structure {
    match path_model {
        None => <PoreIso as Model>::structure(model),
        Some(pm) => PoreEnergy::new(model, pm).structure(),
    }
}

impl Plan {
    /// The noise structure of the plan's model.
    pub fn structure(&self) -> Structure {
        structure(&self.model, self.path_model.as_ref())
    }

    /// Why the plan's scheme has the orders `orders` reports.
    pub(super) fn orders_reason(&self) -> String {
        let s = self.structure();
        let (strong, weak, _) = self.orders();
        let method = serde_json::to_value(self.method)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        let why = if self.noise_free() {
            "no noise".to_string()
        } else {
            let mut w = vec![if s.additive {
                "additive noise (strong order 1 for euler, heun and implicit)"
            } else {
                "state-dependent noise (strong order 1/2 for euler and implicit)"
            }];
            if self.friction() {
                w.push("a set-valued dry-friction term under noise (weak order at most 1)");
            }
            if !s.second_order {
                w.push("no second-order (a, v) form (platen15 does not apply)");
            }
            w.join(", ")
        };
        format!("{method}: strong order {strong}, weak order {weak}: {why}")
    }

    /// A set-valued (dry friction) term that acts under noise.
    pub(super) fn friction(&self) -> bool {
        let y = self.material.y > 0.0 || self.thermal_material.is_some_and(|t| t.y1 > 0.0);
        self.structure().set_valued && y && !self.noise_free()
    }
}

/// Platen's order-1.5 scheme is written for the second-order form.
pub(super) fn admits(s: &Structure, m: Method) -> bool {
    m != Method::Platen15 || s.second_order
}
