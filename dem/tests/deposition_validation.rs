//! Sequential gravity deposition against Visscher and Bolsterli's packing fraction, and the
//! geometry of every rest it finds.

use rockvox_dem::deposition::deposit;

/// Grains whose surfaces meet within this fraction of a diameter touch.
const TOUCH: f64 = 1e-9;

struct Checked {
    /// Solid fraction between three diameters above the floor and three below the highest grain.
    bulk: f64,
    /// Grains off the floor whose contacts cannot hold up their weight.
    unsupported: usize,
}

/// Whether the vertical is inside the cone of the unit normals `n` (pointing into the grain):
/// some λ ≥ 0 with Σ λ n = ẑ. By Carathéodory's theorem three of them suffice in 3D, so every
/// single, pair and triple is tried.
fn holds_up(n: &[[f64; 3]]) -> bool {
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let z = [0.0, 0.0, 1.0];
    let k = n.len();
    for a in 0..k {
        if n[a][2] > 1.0 - 1e-9 {
            return true;
        }
        for b in a + 1..k {
            // ẑ in the plane of two normals, with both weights ≥ 0.
            let (aa, ab, bb) = (dot(&n[a], &n[a]), dot(&n[a], &n[b]), dot(&n[b], &n[b]));
            let det = aa * bb - ab * ab;
            if det.abs() > 1e-12 {
                let (la, lb) = ((bb * n[a][2] - ab * n[b][2]) / det, (aa * n[b][2] - ab * n[a][2]) / det);
                let r: Vec<f64> = (0..3).map(|i| la * n[a][i] + lb * n[b][i] - z[i]).collect();
                if la >= -1e-9 && lb >= -1e-9 && r.iter().all(|x| x.abs() < 1e-7) {
                    return true;
                }
            }
            for c in b + 1..k {
                let m = [n[a], n[b], n[c]];
                let det3 = |m: &[[f64; 3]; 3]| {
                    m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2]) - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2]) + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2])
                };
                let d = det3(&m);
                if d.abs() < 1e-12 {
                    continue;
                }
                // Cramer's rule for the columns n_a, n_b, n_c against ẑ.
                let l: Vec<f64> = (0..3)
                    .map(|i| {
                        let mut mi = m;
                        mi[i] = z;
                        det3(&mi) / d
                    })
                    .collect();
                if l.iter().all(|&x| x >= -1e-9) {
                    return true;
                }
            }
        }
    }
    false
}

/// Every pair (brute force, so the bins that find the contacts are not trusted): no overlap,
/// every grain inside the box; each grain off the floor has contacts (lateral walls included)
/// whose normals can hold up its weight. Its later neighbours only add normals pressing down,
/// which cannot make an unstable rest look held, so a rule that let grains stop on one contact
/// or in a hollow they would roll out of fails this.
fn check(d: &[f64], p: &[[f64; 3]], l: f64, periodic: bool) -> Checked {
    let n = d.len();
    let dmax = d.iter().cloned().fold(0.0, f64::max);
    let mut normals: Vec<Vec<[f64; 3]>> = vec![Vec::new(); n];
    for i in 0..n {
        let r = 0.5 * d[i];
        assert!(p[i][2] >= r * (1.0 - TOUCH), "grain {i} below the floor: z {} r {r}", p[i][2]);
        for a in 0..2 {
            if periodic {
                assert!((0.0..l).contains(&p[i][a]), "grain {i} outside the periodic box along {a}: {}", p[i][a]);
            } else {
                assert!(p[i][a] >= r * (1.0 - TOUCH) && p[i][a] <= l - r * (1.0 - TOUCH), "grain {i} through a wall along {a}: {}", p[i][a]);
                let mut w = [0.0; 3];
                if p[i][a] - r < TOUCH * dmax {
                    w[a] = 1.0;
                    normals[i].push(w);
                } else if l - r - p[i][a] < TOUCH * dmax {
                    w[a] = -1.0;
                    normals[i].push(w);
                }
            }
        }
        for j in 0..i {
            let mut dl = [0.0; 3];
            for a in 0..3 {
                dl[a] = p[i][a] - p[j][a];
                if periodic && a < 2 {
                    dl[a] -= l * (dl[a] / l).round();
                }
            }
            let dist = (dl[0] * dl[0] + dl[1] * dl[1] + dl[2] * dl[2]).sqrt();
            let gap = dist - 0.5 * (d[i] + d[j]);
            assert!(gap > -TOUCH * dmax, "grains {i} and {j} overlap by {:.3e} of a diameter", -gap / dmax);
            if gap < TOUCH * dmax {
                let u = [dl[0] / dist, dl[1] / dist, dl[2] / dist];
                normals[i].push(u);
                normals[j].push([-u[0], -u[1], -u[2]]);
            }
        }
    }
    let unsupported = (0..n).filter(|&i| p[i][2] - 0.5 * d[i] > TOUCH * dmax && !holds_up(&normals[i])).count();
    let top = p.iter().zip(d).map(|(c, x)| c[2] + 0.5 * x).fold(0.0, f64::max);
    let (z0, z1) = (3.0 * dmax, top - 3.0 * dmax);
    let mut v = 0.0;
    for (c, x) in p.iter().zip(d) {
        // The slab's share of each sphere: ∫ π (r² − z²) dz over the part inside.
        let r = 0.5 * x;
        let (a, b) = ((z0 - c[2]).max(-r), (z1 - c[2]).min(r));
        if b > a {
            v += std::f64::consts::PI * ((r * r * b - b * b * b / 3.0) - (r * r * a - a * a * a / 3.0));
        }
    }
    Checked { bulk: v / (l * l * (z1 - z0)), unsupported }
}

/// Equal spheres dropped and rolled fill 0.582 of space away from the floor (Visscher and
/// Bolsterli 1972, 0.5820 from about 10⁴ spheres). 3 000 spheres in a periodic 12-diameter
/// column, two seeds: 0.5824 and 0.5804 here. A ±0.008 band: the slab holds about 2 000 spheres,
/// whose count fluctuates by ~0.5 % between seeds, and the reference itself is one finite
/// simulation; a rolling rule that let grains stop on one contact, or roll through each other,
/// would miss it by several times that (ballistic sticking gives ~0.15; random close packing 0.64
/// needs rearrangement no geometric rule does).
#[test]
fn equal_spheres_fill_0_582() {
    let l = 12e-3;
    let d = vec![1e-3; 3000];
    for seed in [1, 2] {
        let p = deposit(&d, [l, l], true, seed).unwrap();
        let c = check(&d, &p, l, true);
        eprintln!("seed {seed}: bulk solid fraction {:.4}", c.bulk);
        assert!((c.bulk - 0.582).abs() < 0.008, "seed {seed}: bulk solid fraction {:.4}, Visscher–Bolsterli 0.582", c.bulk);
        assert_eq!(c.unsupported, 0, "seed {seed}: every grain off the floor is held up by its contacts");
    }
}

/// Walled sides and a size spread: the walls hold grains too (a wall effect lowers the mean), a
/// spread packs denser than equal spheres, and the same seed gives the same deposit.
#[test]
fn walls_and_a_size_spread() {
    let l = 10e-3;
    // Uniform 0.65–1.35 mm (COV 0.2), a fixed sequence.
    let d: Vec<f64> = (0..2000).map(|i| 1e-3 * (0.65 + 0.7 * ((i as f64 * 0.618_034) % 1.0))).collect();
    let walled = deposit(&d, [l, l], false, 3).unwrap();
    let cw = check(&d, &walled, l, false);
    let periodic = deposit(&d, [l, l], true, 3).unwrap();
    let cp = check(&d, &periodic, l, true);
    eprintln!("walled {:.4}, periodic {:.4}", cw.bulk, cp.bulk);
    assert_eq!(cw.unsupported + cp.unsupported, 0);
    assert!(cp.bulk > 0.582 && cp.bulk < 0.61, "a COV 0.2 spread packs denser than equal spheres: {:.4}", cp.bulk);
    assert!(cw.bulk < cp.bulk - 0.01, "walls loosen the pack near them: {:.4} against {:.4}", cw.bulk, cp.bulk);
    assert_eq!(walled, deposit(&d, [l, l], false, 3).unwrap(), "deterministic for a seed");
    let err = deposit(&d, [3e-3, l], true, 3).unwrap_err().to_string();
    assert!(err.contains("x") && err.contains("widen"), "{err}");
}
