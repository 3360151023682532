//! Proppant packs: amounts, mixtures, monolayers and compaction records.

use rockvox_dem::compaction::{compact, Programme};
use rockvox_dem::proppant_pack::{build, draw_grains, full_monolayer_concentration, Amount, Lateral, PackSpec, Placement};
use rockvox_dem::size_distribution::{Component, Diameters};
use rockvox_dem::{Law, Material};

const PSI: f64 = 6_894.757_293_168;
const LB_FT2: f64 = 4.882_427_636;

fn spec(components: Vec<Component>, materials: Vec<Material>, amount: Amount, area_mm: f64) -> PackSpec {
    PackSpec {
        components,
        materials,
        wall: Material::named("rock").unwrap(),
        amount,
        area: [area_mm * 1e-3; 2],
        lateral: Lateral::Periodic,
        law: Law::HertzMindlin,
        seed: 7,
        growth_rate: 2e-5,
        placement: Default::default(),
        prep_friction: None,
    }
}

fn one(d: Diameters) -> Vec<Component> {
    vec![Component { diameters: d, material: 0, mass_share: 1.0 }]
}

/// A hexagonally close-packed layer of 0.63 mm grains weighs ρ · 2π/(3√3) · r per area: 0.21
/// lb/ft² for sand, 0.25 for intermediate-density ceramic, the seed's "full monolayer".
#[test]
fn full_monolayer_concentration_is_a_fifth_of_a_pound() {
    for (name, lo, hi) in [("sand", 0.20, 0.22), ("ceramic", 0.24, 0.26)] {
        let m = Material::named(name).unwrap();
        let c = full_monolayer_concentration(0.63e-3, m.density) / LB_FT2;
        assert!((lo..=hi).contains(&c), "{name}: {c} lb/ft²");
    }
}

/// An areal concentration sets the mass to within one grain, and a mixture's mass ratio holds
/// to one grain of each component.
#[test]
fn concentration_and_mixture_masses() {
    let sand = Material::named("sand").unwrap();
    let comps = vec![
        Component { diameters: Diameters::Uniform { min: 0.425e-3, max: 0.85e-3 }, material: 0, mass_share: 1.0 },
        Component { diameters: Diameters::Uniform { min: 0.212e-3, max: 0.425e-3 }, material: 0, mass_share: 9.0 },
    ];
    let s = spec(comps, vec![sand.clone()], Amount::Concentration(2.0 * LB_FT2), 10.0);
    let d = draw_grains(&s).unwrap();
    let grain = |dd: f64| sand.density * std::f64::consts::PI / 6.0 * dd.powi(3);
    let coarse: f64 = d.diameters.iter().filter(|&&x| x >= 0.425e-3).map(|&x| grain(x)).sum();
    let fine: f64 = d.diameters.iter().filter(|&&x| x < 0.425e-3).map(|&x| grain(x)).sum();
    let total = 2.0 * LB_FT2 * 1e-4;
    assert!((coarse + fine - total).abs() < 2.0 * grain(0.85e-3), "mass {} vs {total}", coarse + fine);
    assert!((coarse - 0.1 * total).abs() < grain(0.85e-3) && (fine - 0.9 * total).abs() < grain(0.425e-3), "coarse {coarse:e} fine {fine:e}");
    assert_eq!(d, draw_grains(&s).unwrap(), "same seed, same grains");
}

/// 0.004 lb/ft² is a sparse partial monolayer: one layer, every grain on the floor.
#[test]
fn partial_monolayer_lies_on_the_floor() {
    let s = spec(one(Diameters::Constant { d: 0.63e-3 }), vec![Material::named("ceramic").unwrap()], Amount::Concentration(0.05 * LB_FT2), 5.0);
    let p = build(&s, 100.0 * PSI, |_, _| {}).unwrap();
    assert!(p.monolayer);
    assert!(p.draw.len() > 10);
    for (x, r) in p.system.grains.pos.iter().zip(&p.system.grains.radius) {
        assert!((x[2] - r).abs() < 1e-9, "grain off the floor at z = {}", x[2]);
    }
}

/// Compaction reaches every stress at rest, with porosity falling and closure rising; halving
/// the wall's speed cap (inertial number 10⁻³ → 5·10⁻⁴) moves each stage's porosity by less than
/// 0.005 and its closure by less than 5 % in this 90-grain pack, whose grain rearrangements (a
/// few grains slipping) are what remains of the path dependence.
#[test]
fn compaction_records_and_speed_independence() {
    let run = |inertial: f64| {
        let s = spec(one(Diameters::Uniform { min: 0.425e-3, max: 0.85e-3 }), vec![Material::named("ceramic").unwrap()], Amount::Concentration(LB_FT2), 3.0);
        let mut p = build(&s, 100.0 * PSI, |_, _| {}).unwrap();
        assert!(!p.monolayer);
        let prog = Programme { seating: 100.0 * PSI, stresses: vec![1000.0 * PSI, 3000.0 * PSI, 6000.0 * PSI], inertial_number: inertial, ..Programme::default() };
        compact(&mut p.system, &p.cell, &prog, |_| {}, |_, _| {}).unwrap()
    };
    let a = run(1e-3);
    assert_eq!(a.stages.len(), 4);
    for w in a.stages.windows(2) {
        assert!(w[1].porosity < w[0].porosity && w[1].closure > w[0].closure, "{:?} → {:?}", w[0], w[1]);
    }
    for r in &a.stages {
        assert!((r.stress_top / r.target - 1.0).abs() < 5e-3 && (r.stress_bottom / r.target - 1.0).abs() < 1e-2, "stage {:?}", r);
        assert!((0.3..0.6).contains(&r.porosity));
    }
    let b = run(5e-4);
    for (x, y) in a.stages.iter().zip(&b.stages).skip(1) {
        assert!((x.porosity - y.porosity).abs() < 5e-3, "porosity {} vs {}", x.porosity, y.porosity);
        assert!((x.closure / y.closure - 1.0).abs() < 0.05, "closure {} vs {}", x.closure, y.closure);
    }
}

/// A walled cell (as in a conductivity cell): the lateral walls' friction holds part of the load
/// (Janssen's arching), so a stage comes to rest with the bottom face carrying less than the top
/// and the two together balancing it. Before the bottom alone had to match, and a 5 mm walled
/// cell never came to rest. Bounds: the stage criteria (top 0.5 %, carried 1 %), and the walls
/// visibly loaded (the bottom 2 % or more below the top; 10 % measured at seating).
#[test]
fn a_walled_cell_comes_to_rest_with_the_walls_carrying_load() {
    let mut s = spec(one(Diameters::Uniform { min: 0.425e-3, max: 0.85e-3 }), vec![Material::named("ceramic").unwrap()], Amount::Count(300), 5.0);
    s.lateral = Lateral::Walls;
    s.placement = Placement::Deposition;
    let mut p = build(&s, 100.0 * PSI, |_, _| {}).unwrap();
    let prog = Programme { seating: 100.0 * PSI, stresses: vec![1000.0 * PSI], ..Programme::default() };
    let (cell, mut ends) = (p.cell, Vec::new());
    compact(&mut p.system, &cell, &prog, |_| {}, |sys, r| ends.push((r.stress_top, r.stress_bottom, cell.carried(sys)))).unwrap();
    for (st, sb, carried) in ends {
        eprintln!("top {:.1} psi, bottom {:.1} psi, bottom and walls {:.1} psi", st / PSI, sb / PSI, carried / PSI);
        assert!((carried / st - 1.0).abs() < 0.015, "carried {carried} against top {st}");
        assert!(sb < 0.98 * st, "the walls carry part of the load: bottom {sb} top {st}");
    }
}

/// A deposited pack (drop and roll, [`Placement::Deposition`]) starts near its seated density, so
/// prepared at 0.12 it seats about as densely as a grown one, in fewer steps. Measured at 5 mm,
/// seeds 1, 2, 3, 7: deposited 0.4091–0.4198 against grown 0.4071–0.4140 (0.006 looser on
/// average; seed 7, here, is the widest gap, 0.013), in 0.35–0.49 of the steps; the 10 mm pack
/// and the 22.7 mm column of docs/dem.md agree within 0.0012. Bounds: 0.015 in porosity (the
/// widest seed's gap with room for its spread; an unprepared pack is 0.03 looser), and at most
/// 0.8 of the steps.
#[test]
fn a_deposited_pack_seats_as_densely_in_fewer_steps() {
    let seat = |placement: Placement| {
        let mut s = spec(one(Diameters::Uniform { min: 0.425e-3, max: 0.85e-3 }), vec![Material::named("ceramic").unwrap()], Amount::Concentration(2.0 * LB_FT2), 5.0);
        s.prep_friction = Some(0.12);
        s.placement = placement;
        let mut p = build(&s, 100.0 * PSI, |_, _| {}).unwrap();
        let prog = Programme { seating: 100.0 * PSI, ..Programme::default() };
        let por = compact(&mut p.system, &p.cell, &prog, |_| {}, |_, _| {}).unwrap().stages[0].porosity;
        (por, p.system.steps)
    };
    let (grown, deposited) = (seat(Placement::Growth), seat(Placement::Deposition));
    eprintln!("prepared at 0.12, seated: grown {:.4} in {} steps, deposited {:.4} in {} steps", grown.0, grown.1, deposited.0, deposited.1);
    assert!((grown.0 - deposited.0).abs() < 0.015, "grown {:.4} against deposited {:.4}", grown.0, deposited.0);
    assert!((deposited.1 as f64) < 0.8 * grown.1 as f64, "deposited {} steps against grown {}", deposited.1, grown.1);
}

/// A preparation friction packs denser: grains that slide while they grow and first seat settle
/// into fewer voids, and the pack then seated with the materials' own friction keeps them (the
/// 5 mm pack here measured 0.407 against 0.438 at 100 psi, grown at 0.12; the 10 mm one of docs/dem.md
/// 0.411 against 0.443). Bound: a third of the measured difference.
#[test]
fn a_preparation_friction_packs_denser() {
    let seat = |prep: Option<f64>| {
        let mut s = spec(one(Diameters::Uniform { min: 0.425e-3, max: 0.85e-3 }), vec![Material::named("ceramic").unwrap()], Amount::Concentration(2.0 * LB_FT2), 5.0);
        s.prep_friction = prep;
        let mut p = build(&s, 100.0 * PSI, |_, _| {}).unwrap();
        let frictions: Vec<f64> = p.system.materials.iter().map(|m| m.friction).collect();
        assert_eq!(frictions, vec![0.4, 0.5], "the materials' own friction (ceramic grains, rock faces) is back");
        let prog = Programme { seating: 100.0 * PSI, ..Programme::default() };
        compact(&mut p.system, &p.cell, &prog, |_| {}, |_, _| {}).unwrap().stages[0].porosity
    };
    let (own, prepared) = (seat(None), seat(Some(0.12)));
    eprintln!("seated porosity: own friction {own:.4}, prepared at 0.12 {prepared:.4}");
    assert!(prepared < own - 0.01, "prepared {prepared:.4} against {own:.4}");
    let mut s = spec(one(Diameters::Constant { d: 0.63e-3 }), vec![Material::named("ceramic").unwrap()], Amount::Count(20), 3.0);
    s.prep_friction = Some(-0.1);
    assert!(build(&s, 100.0 * PSI, |_, _| {}).is_err(), "a negative preparation friction is refused");
}
