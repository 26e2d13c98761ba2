//! A checked scene's plan, given run-time overrides afterwards, is the plan a
//! run would build from scratch: a run after `check` need not plan again.

use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::scene::AnyScene;
use stochpore_core::{Overrides, Plan, Scene};

fn overrides() -> Vec<Overrides> {
    vec![
        Overrides::default(),
        Overrides {
            paths: Some(200),
            seed: Some(7),
            chunk: Some(100),
        },
        Overrides {
            paths: Some(1),
            seed: None,
            chunk: None,
        },
    ]
}

#[test]
fn pore_plan_after_check_equals_a_fresh_plan() {
    for name in ["iso-bench", "hmx-step", "hmx-hotspot"] {
        let (scene, checked) = Scene::load_planned(name).unwrap();
        for o in overrides() {
            let fresh = Plan::new(&scene, &o);
            let reused = checked.clone().overridden(&o);
            match (fresh, reused) {
                (Ok(f), Ok(r)) => assert_eq!(format!("{f:?}"), format!("{r:?}"), "{name} {o:?}"),
                (Err(f), Err(r)) => assert_eq!(f.to_string(), r.to_string(), "{name} {o:?}"),
                (f, r) => panic!("{name} {o:?}: fresh {:?} vs reused {:?}", f.err(), r.err()),
            }
        }
    }
}

#[test]
fn flow_plan_after_check_equals_a_fresh_plan() {
    for name in ["j2-creep", "dp-triaxial"] {
        let AnyScene::Flow(scene) = AnyScene::load(name).unwrap() else {
            panic!("{name} is a flow scene")
        };
        let checked = scene.check_plan().unwrap();
        for o in overrides() {
            let fresh = FlowPlan::new(&scene, &o).unwrap();
            let reused = checked.clone().overridden(&o).unwrap();
            assert_eq!(format!("{fresh:?}"), format!("{reused:?}"), "{name} {o:?}");
        }
    }
}

#[test]
fn override_errors_keep_their_wording() {
    let (_, checked) = Scene::load_planned("iso-bench").unwrap();
    let zero = Overrides {
        paths: Some(0),
        seed: None,
        chunk: None,
    };
    let e = checked.overridden(&zero).unwrap_err().to_string();
    assert!(e.contains("ensemble.paths"), "{e}");
}

#[test]
fn noise_is_resolved_once_into_the_plan() {
    let (_, p) = Scene::load_planned("iso-bench").unwrap();
    let d = p.describe_noise();
    assert!(d.starts_with("uniform, sigma0 = "), "{d}");
    assert!(d.ends_with("Pa s^0.5"), "{d}");
    assert_eq!(p.noise.gain(), p.model.noise);
    let (scene, _) = Scene::load_planned("hmx-hotspot").unwrap();
    let mut quiet = scene.clone();
    quiet.noise = stochpore_core::noise::NoiseSpec::from(stochpore_core::noise::Noise::Constant {
        sigma0: 0.0,
        spatial: stochpore_core::noise::Spatial::Uniform,
    });
    let p = quiet.check_plan().unwrap();
    assert!(p.noise.is_none() && p.noise_free());
    assert_eq!(p.describe_noise(), "none (one deterministic path)");
}

#[test]
fn the_plan_says_which_orders_the_noise_structure_admits() {
    let (_, p) = Scene::load_planned("iso-bench").unwrap();
    let s = p.structure();
    assert!(s.additive && s.second_order);
    let last = p.reasons.last().unwrap();
    assert!(
        last.contains("strong order") && last.contains("additive noise"),
        "{last}"
    );
    let (_, p) = Scene::load_planned("hmx-hotspot").unwrap();
    assert!(!p.structure().second_order);
    let last = p.reasons.last().unwrap();
    assert!(last.contains("platen15 does not apply"), "{last}");
}

#[test]
fn the_flow_plan_says_why_from_the_noise_structure() {
    let AnyScene::Flow(scene) = AnyScene::load("j2-creep").unwrap() else {
        panic!("j2-creep is a flow scene")
    };
    let p = scene.check_plan().unwrap();
    let info = p.info(1);
    assert_eq!(info.strong_order, p.method.strong_order(p.additive_noise()));
    assert!(
        info.reasons[0].contains("strong order"),
        "{:?}",
        info.reasons
    );
}
