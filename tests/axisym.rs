//! Physics checks of the exact axisymmetric engine, the three communicating
//! bridges and the closed forms: independent routes must agree, exact limits
//! must be reproduced, and the branch logic must hold up near rupture.

use std::f64::consts::{FRAC_PI_2, PI};

use trimer::axisym::{self, AxisymBridge, Branch};
use trimer::closed_form::{self, Model};
use trimer::{Control, Gaps3, Morphology, Scene, TrimerError};
use trimer::error::ExchangeWith;

fn bridge(s: f64, v: f64, theta_deg: f64) -> AxisymBridge {
    axisym::solve_bridge(s, theta_deg.to_radians(), Control::Volume(v), Branch::Stable)
        .unwrap_or_else(|e| panic!("s={s} V={v} theta={theta_deg}: {e}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn reference_bridge_of_the_evolver_study() {
    // s = 0, V = 0.05, theta0 = 5 deg: F = 5.14645 (exact, evolver notes)
    let b = bridge(0.0, 0.05, 5.0);
    assert!((b.force - 5.14645).abs() < 5e-6, "F = {}", b.force);
    assert!(b.pressure < 0.0, "a concave bridge has P < 0, got {}", b.pressure);
    assert_eq!(b.branch, Branch::Stable);
}

#[test]
fn neck_and_contact_line_forces_agree_and_volume_is_met() {
    for &(s, v, th) in &[
        (0.0, 0.05, 5.0),
        (0.0, 1e-5, 0.0),
        (0.0, 0.3, 80.0),
        (0.05, 0.01, 20.0),
        (0.1, 0.1, 40.0),
        (0.2, 0.3, 60.0),
        (0.3, 0.05, 5.0),
    ] {
        let b = bridge(s, v, th);
        assert!((b.force - b.force_contact).abs() < 1e-9 * b.force.abs().max(1.0), "s={s} V={v}: {} vs {}", b.force, b.force_contact);
        assert!(rel(b.volume, v) < 1e-10, "s={s} V={v}: volume {}", b.volume);
    }
}

#[test]
fn independent_shot_from_the_neck_reproduces_the_bridge() {
    // arc-length integration outwards from the neck, stopped where it meets the
    // sphere: same filling angle, Young's angle, volume and area
    // (theta0 = 0 is left out: the meniscus is tangent to the bead there, so the
    // crossing this route looks for does not exist)
    for &(s, v, th) in &[(0.0, 0.05, 5.0), (0.1, 0.02, 30.0), (0.2, 0.2, 10.0), (0.0, 0.3, 80.0)] {
        let b = bridge(s, v, th);
        let [beta, theta, vol, area] = axisym::shoot_from_neck(s, b.neck_radius, b.pressure).unwrap();
        assert!((beta - b.filling_angle).abs() < 1e-9, "s={s} V={v}: beta {beta} vs {}", b.filling_angle);
        assert!((theta - th.to_radians()).abs() < 1e-7, "s={s} V={v}: contact angle {} deg", theta.to_degrees());
        assert!(rel(vol, v) < 1e-10, "s={s} V={v}: volume from the neck {vol}");
        assert!(rel(area, b.area_lv) < 1e-10, "s={s} V={v}: area {area} vs {}", b.area_lv);
    }
    // and a small-neck (unstable) bridge, convex at the neck (P > 0)
    let u = axisym::solve_bridge(0.3, 5f64.to_radians(), Control::Volume(0.05), Branch::Unstable).unwrap();
    assert!(u.pressure > 0.0);
    let [beta, theta, vol, _] = axisym::shoot_from_neck(0.3, u.neck_radius, u.pressure).unwrap();
    assert!((beta - u.filling_angle).abs() < 1e-9);
    assert!((theta - 5f64.to_radians()).abs() < 1e-7);
    assert!(rel(vol, 0.05) < 1e-10);
}

#[test]
fn force_is_the_gap_derivative_of_the_energy_at_fixed_volume() {
    for &(s, v, th) in &[(0.05, 0.05, 5.0), (0.1, 0.01, 20.0), (0.2, 0.1, 40.0), (0.02, 0.2, 0.0)] {
        let h = 1e-4;
        let ep = bridge(s + h, v, th).energy;
        let em = bridge(s - h, v, th).energy;
        let de_ds = (ep - em) / (2.0 * h);
        let f = bridge(s, v, th).force;
        assert!((de_ds - f).abs() < 1e-6 * f.abs().max(1.0), "s={s} V={v} th={th}: dE/ds = {de_ds}, F12 = {f}");
    }
}

#[test]
fn pressure_is_the_volume_derivative_of_the_energy() {
    for &(s, v, th) in &[(0.0f64, 0.05f64, 5.0f64), (0.1, 0.02, 30.0)] {
        let h = 1e-6 * v.max(1e-3);
        let de_dv = (bridge(s, v + h, th).energy - bridge(s, v - h, th).energy) / (2.0 * h);
        let p = bridge(s, v, th).pressure;
        assert!((de_dv - p).abs() < 1e-5 * p.abs().max(1.0), "dE/dV = {de_dv}, P = {p}");
    }
}

#[test]
fn pressure_equals_the_mean_curvature_measured_on_the_profile() {
    // curvature from three-point circles through the sampled meridian only
    // (no use of the integrator's angle), plus the parallel curvature from the
    // circle's normal
    for &(s, v, th) in &[(0.0, 0.05, 5.0), (0.1, 0.1, 40.0), (0.0, 0.3, 80.0)] {
        let b = bridge(s, v, th);
        let pts = b.profile(4000).unwrap();
        let mut worst = 0.0f64;
        for w in pts.windows(3).skip(5).take(pts.len().saturating_sub(12)) {
            let (a, m, c) = (w[0], w[1], w[2]);
            let (ax, ar, mx, mr, cx, cr) = (a[0], a[1], m[0], m[1], c[0], c[1]);
            // circle through the three points
            let d = 2.0 * (ax * (mr - cr) + mx * (cr - ar) + cx * (ar - mr));
            let ux = ((ax * ax + ar * ar) * (mr - cr) + (mx * mx + mr * mr) * (cr - ar) + (cx * cx + cr * cr) * (ar - mr)) / d;
            let ur = ((ax * ax + ar * ar) * (cx - mx) + (mx * mx + mr * mr) * (ax - cx) + (cx * cx + cr * cr) * (mx - ax)) / d;
            let rho = ((mx - ux).powi(2) + (mr - ur).powi(2)).sqrt();
            // outward normal of the liquid: perpendicular to the chord, pointing away from the axis side
            let (tx, tr) = (cx - ax, cr - ar);
            let tl = (tx * tx + tr * tr).sqrt();
            let (mut nx, mut nr) = (tr / tl, -tx / tl);
            if nr < 0.0 {
                nx = -nx;
                nr = -nr;
            }
            // the meridian curvature is positive (convex) when the circle centre is on the liquid side
            let to_centre = (ux - mx) * nx + (ur - mr) * nr;
            let k1 = if to_centre < 0.0 { 1.0 / rho } else { -1.0 / rho };
            let k2 = nr / mr;
            let _ = nx;
            worst = worst.max(((k1 + k2) - b.pressure).abs() / b.pressure.abs().max(1.0));
        }
        assert!(worst < 1e-5, "s={s} V={v} th={th}: mean curvature departs from P by {worst:e}");
    }
}

#[test]
fn catenoid_at_zero_pressure() {
    let b = axisym::solve_bridge(0.1, 0.3, Control::Pressure(0.0), Branch::Stable).unwrap();
    assert!(b.pressure.abs() < 1e-12);
    let pts = b.profile(400).unwrap();
    for p in pts {
        let exact = b.neck_radius * (p[0] / b.neck_radius).cosh();
        assert!((p[1] - exact).abs() < 1e-10, "x={}: r={} catenoid {exact}", p[0], p[1]);
    }
}

#[test]
fn spherical_bridge_at_ninety_degrees() {
    // theta0 = 90: the sphere of radius a = sqrt(c^2 - 1) about the mid-point
    // meets both beads at right angles, with P = 2/a and cos(beta) = 1/c
    let s: f64 = 0.2;
    let c = 1.0 + s / 2.0;
    let a = (c * c - 1.0f64).sqrt();
    let b = axisym::bridge_at_filling_angle(s, FRAC_PI_2, (1.0 / c).acos()).unwrap().expect("the sphere");
    assert!(rel(b.pressure, 2.0 / a) < 1e-10, "P = {} vs {}", b.pressure, 2.0 / a);
    assert!(rel(b.neck_radius, a) < 1e-10);
    for p in b.profile(400).unwrap() {
        assert!((p[0] * p[0] + p[1] * p[1] - a * a).abs() < 1e-10, "{p:?} off the sphere");
    }
    // and the pressure-controlled solve finds it as well (it is unstable against
    // exchange with a reservoir: the other root of P)
    let u = axisym::solve_bridge(s, FRAC_PI_2, Control::Pressure(2.0 / a), Branch::Unstable).unwrap();
    assert!(rel(u.neck_radius, a) < 1e-10);
}

#[test]
fn contact_limit_two_pi_cos_theta_by_extrapolation_in_volume() {
    // F(s = 0, V) = 2 pi cos(theta0) - a V^(1/4) - b V^(1/2) - ...: fit through three
    // small volumes and extrapolate to V = 0
    for th in [0.0f64, 30.0] {
        let vs = [1e-6, 1e-7, 1e-8];
        let u: Vec<f64> = vs.iter().map(|v: &f64| v.powf(0.25)).collect();
        let f: Vec<f64> = vs.iter().map(|&v| bridge(0.0, v, th).force).collect();
        // quadratic through (u_i, f_i), evaluated at u = 0
        let l0 = u[1] * u[2] / ((u[0] - u[1]) * (u[0] - u[2]));
        let l1 = u[0] * u[2] / ((u[1] - u[0]) * (u[1] - u[2]));
        let l2 = u[0] * u[1] / ((u[2] - u[0]) * (u[2] - u[1]));
        let f0 = l0 * f[0] + l1 * f[1] + l2 * f[2];
        let exact = 2.0 * PI * th.to_radians().cos();
        assert!(rel(f0, exact) < 2e-4, "theta={th}: extrapolated {f0} vs 2 pi cos = {exact}");
        // and the approach is slow: still about 1 % low at V = 1e-6
        let low = 1.0 - f[0] / exact;
        assert!(low > 0.005 && low < 0.02, "theta={th}: {low}");
    }
}

#[test]
fn every_stable_bridge_in_the_range_converges() {
    // V in [1e-5, 0.3], theta in [0, 80] deg, s in [0, rupture)
    let vols = [1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.3];
    let thetas = [0.0, 20.0, 45.0, 80.0];
    for &v in &vols {
        for &th in &thetas {
            let r = axisym::rupture(v, f64::to_radians(th)).unwrap_or_else(|e| panic!("rupture V={v} th={th}: {e}"));
            for frac in [0.0, 0.3, 0.6, 0.9, 0.99] {
                let s = frac * r.rupture_gap;
                let b = bridge(s, v, th);
                assert!(b.dvolume_dneck > 0.0, "s={s} V={v} th={th}: not on the stable branch");
                assert!((b.force - b.force_contact).abs() < 1e-9 * b.force.abs().max(1.0), "s={s} V={v} th={th}");
                assert!(rel(b.volume, v) < 1e-10);
            }
        }
    }
}

#[test]
fn near_rupture_the_branches_stay_apart_and_beyond_there_is_none() {
    for &(v, th) in &[(0.05, 5.0), (0.01, 30.0), (1e-4, 0.0)] {
        let t = f64::to_radians(th);
        let r = axisym::rupture(v, t).unwrap();
        let fold = r.bridge;
        assert!(r.at_fold);
        assert!(rel(fold.volume, v) < 1e-9);
        assert!(fold.dvolume_dneck.abs() < 1e-4, "not a fold: dV/dr_n = {}", fold.dvolume_dneck);
        for eps in [1e-2, 1e-3, 1e-4] {
            let s = r.rupture_gap * (1.0 - eps);
            let st = axisym::solve_bridge(s, t, Control::Volume(v), Branch::Stable).unwrap();
            let un = axisym::solve_bridge(s, t, Control::Volume(v), Branch::Unstable).unwrap();
            assert_eq!(st.branch, Branch::Stable);
            assert_eq!(un.branch, Branch::Unstable);
            assert!(st.dvolume_dneck > 0.0 && un.dvolume_dneck < 0.0, "eps={eps}: {} {}", st.dvolume_dneck, un.dvolume_dneck);
            assert!(st.neck_radius > fold.neck_radius && un.neck_radius < fold.neck_radius, "eps={eps}: necks {} {} fold {}", st.neck_radius, un.neck_radius, fold.neck_radius);
            assert!(rel(st.volume, v) < 1e-10 && rel(un.volume, v) < 1e-10);
            assert!(st.force > un.force, "the large-neck bridge pulls harder");
        }
        for eps in [1e-4, 1e-2, 0.5] {
            let s = r.rupture_gap * (1.0 + eps);
            for br in [Branch::Stable, Branch::Unstable] {
                match axisym::solve_bridge(s, t, Control::Volume(v), br) {
                    Err(TrimerError::NoSolution(_)) => {}
                    other => panic!("V={v} th={th} beyond rupture (eps {eps}), {br}: {other:?}"),
                }
            }
        }
    }
}

#[test]
fn no_unstable_branch_between_touching_beads() {
    match axisym::solve_bridge(0.0, 0.1, Control::Volume(0.05), Branch::Unstable) {
        Err(TrimerError::NoSolution(m)) => assert!(m.contains("unstable"), "{m}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn pressure_control_returns_the_same_bridges() {
    let b = bridge(0.1, 0.03, 20.0);
    let p = axisym::solve_bridge(0.1, 20f64.to_radians(), Control::Pressure(b.pressure), Branch::Stable).unwrap();
    assert!(rel(p.volume, b.volume) < 1e-9 && rel(p.force, b.force) < 1e-9);
    assert!(p.dpressure_dvolume() > 0.0);
}

#[test]
fn rupture_distance_is_close_to_lian_and_willett() {
    let r = axisym::rupture(0.05, 5f64.to_radians()).unwrap();
    let lian = closed_form::rupture_distance(closed_form::RuptureModel::Lian, 0.05, 5f64.to_radians(), 1.0).unwrap();
    assert!(rel(r.rupture_gap, lian) < 0.05, "{} vs Lian {lian}", r.rupture_gap);
    // force and pressure at rupture from both routes
    assert!((r.bridge.force - r.bridge.force_contact).abs() < 1e-9);
}

#[test]
fn simplified_willett_is_good_for_small_volume_and_angle() {
    for &(v, th) in &[(1e-4, 0.0), (1e-4, 10.0), (1e-3, 5.0)] {
        let t = f64::to_radians(th);
        let srupt = axisym::rupture(v, t).unwrap().rupture_gap;
        for frac in [0.0, 0.1, 0.2, 0.3] {
            let s = frac * srupt;
            let exact = bridge(s, v, th).force;
            let w = closed_form::force(Model::Willett, s, v, t, 1.0).unwrap();
            assert!(rel(w, exact) < 0.08, "V={v} th={th} s={s}: Willett {w} exact {exact}");
            let wf = closed_form::force(Model::WillettFull, s, v, t, 1.0).unwrap();
            assert!(rel(wf, exact) < 0.05, "V={v} th={th} s={s}: Willett full {wf} exact {exact}");
        }
    }
    // and it is not good for large volumes at contact (it ignores V there)
    let exact = bridge(0.0, 0.1, 0.0).force;
    assert!(rel(closed_form::force(Model::Willett, 0.0, 0.1, 0.0, 1.0).unwrap(), exact) > 0.2);
}

#[test]
fn solution_contract_of_a_two_bead_scene() {
    let scene = Scene::two_beads(0.1, 5.0, Control::Volume(0.05)).unwrap();
    let sol = axisym::solve_scene(&scene, Branch::Stable).unwrap();
    let j: serde_json::Value = serde_json::from_str(&trimer::report::json(&sol)).unwrap();
    assert_eq!(j["engine"], "axisym");
    assert_eq!(j["termination"], "exact");
    assert!(j["refinements"].is_null() && j["facets"].is_null());
    assert!(j["error_estimate"].as_f64().unwrap() < 1e-8);
    for key in ["neck_radius", "filling_angle_deg", "branch", "F12_neck", "F12_contact", "volume", "pressure", "energy", "F12", "wall_s"] {
        assert!(!j[key].is_null(), "missing {key}");
    }
    assert!(j.get("F13").is_none());
    assert!((j["F12"].as_f64().unwrap() - j["F12_contact"].as_f64().unwrap()).abs() < 1e-9);
    // attractive: bead 1 (at -x) is pulled towards +x
    assert!(sol.force_vectors[0][0] > 0.0);
}

/// The exact three-bridge details of a solution.
fn bridges(sol: &trimer::Solution) -> &trimer::solution::details::AxisymBridgesDetails {
    sol.details.axisym_bridges().expect("axisym bridges details")
}

fn three(gaps: [f64; 3], control: Control) -> trimer::Result<trimer::Solution> {
    let scene = Scene::three_beads(Gaps3 { s12: gaps[0], s13: gaps[1], s23: gaps[2] }, 5.0, control, Morphology::Bridges)?;
    trimer::engine::solve(&trimer::engine::Axisym, &trimer::engine::Request::new(scene))
}

#[test]
fn three_bridges_share_the_pressure_and_the_volume() {
    let sol = three([0.1, 0.0, 0.0], Control::Volume(0.2)).unwrap();
    let j: serde_json::Value = serde_json::from_str(&trimer::report::json(&sol)).unwrap();
    let vols: Vec<f64> = j["volumes"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(rel(vols.iter().sum::<f64>(), 0.2) < 1e-10);
    let br = j["bridges"].as_array().unwrap();
    for b in br {
        assert!((b["pressure"].as_f64().unwrap() - sol.pressure).abs() < 1e-12);
        assert!((b["F_neck"].as_f64().unwrap() - b["F_contact"].as_f64().unwrap()).abs() < 1e-9);
    }
    // each bridge is the two-sphere bridge at that pressure
    let single = axisym::solve_bridge(0.0, 5f64.to_radians(), Control::Pressure(sol.pressure), Branch::Stable).unwrap();
    assert!(rel(sol.f13.unwrap(), single.force) < 1e-9);
    assert!(rel(sol.f13.unwrap(), sol.f23.unwrap()) < 1e-9, "mirror symmetry");
    assert!(sol.f12 < sol.f13.unwrap(), "the bridge across the gap pulls less");
    assert_eq!(j["stable"], true, "{}", j["stability"]);
    // the total force on bead 3 is the vector sum of its two pair forces,
    // each pulling it towards the other bead
    let scene = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.2), Morphology::Bridges).unwrap();
    let expect = scene.unit(2, 0) * sol.f13.unwrap() + scene.unit(2, 1) * sol.f23.unwrap();
    for a in 0..3 {
        assert!((sol.force_vectors[2][a] - expect[a]).abs() < 1e-12);
    }
    let total: f64 = (0..3).map(|a| (0..3).map(|i| sol.force_vectors[i][a]).sum::<f64>().abs()).sum();
    assert!(total < 1e-12, "internal forces sum to zero");
}

#[test]
fn three_bridges_in_pressure_control_are_independent_bridges() {
    let p = -4.0;
    let sol = three([0.05, 0.0, 0.02], Control::Pressure(p)).unwrap();
    for (k, s) in [0.05, 0.0, 0.02].into_iter().enumerate() {
        let b = axisym::solve_bridge(s, 5f64.to_radians(), Control::Pressure(p), Branch::Stable).unwrap();
        let f = [sol.f12, sol.f13.unwrap(), sol.f23.unwrap()][k];
        assert!(rel(f, b.force) < 1e-9, "pair {k}");
    }
    assert!(rel(sol.volume, bridges(&sol).volumes.iter().sum()) < 1e-12);
}

#[test]
fn three_bridges_coalesce_when_contact_lines_touch() {
    // touching equilateral beads: the contact circles on a bead touch at
    // beta12 + beta13 = 60 deg, i.e. at a volume of about 0.1 per bridge
    let sol = three([0.0, 0.0, 0.0], Control::Volume(0.5)).unwrap();
    assert!(!bridges(&sol).stable);
    let why = &bridges(&sol).stability;
    assert!(why.contains("coalescence"), "{why}");
    let small = three([0.0, 0.0, 0.0], Control::Volume(0.03)).unwrap();
    assert!(bridges(&small).stable, "{}", bridges(&small).stability);
}

#[test]
fn three_bridges_volume_exchange_limit() {
    // a gap with little liquid: the gap bridge is sucked up by the bridges at
    // the contacts (volume-exchange instability), reported as such
    match three([0.05, 0.0, 0.0], Control::Volume(0.003)) {
        Err(e @ TrimerError::VolumeExchange { bridge: 0, with: ExchangeWith::Bridges, .. }) => {
            assert!(e.to_string().contains("sucked up"), "the message says what happened: {e}");
            assert!(e.to_string().contains("at gaps [0.05, 0, 0]"), "the gaps as asked, without float noise: {e}");
        }
        other => panic!("{other:?}"),
    }
    // just above the limit two ensembles hold the same total volume: the stable
    // one (the search's side of the ensemble fold) passes the independent
    // second-variation test (e1, e2 > 0) and the other fails it, even though the
    // gap bridge of the stable one is already past its own pressure fold
    let scene = Scene::three_beads(Gaps3 { s12: 0.05, s13: 0.0, s23: 0.0 }, 5.0, Control::Volume(0.0126), Morphology::Bridges).unwrap();
    let st = axisym::bridges::solve_scene(&scene, Branch::Stable).unwrap();
    let un = axisym::bridges::solve_scene(&scene, Branch::Unstable).unwrap();
    assert!(bridges(&st).stable, "{}", bridges(&st).stability);
    assert!(!bridges(&un).stable);
    assert!(bridges(&un).stability.contains("volume exchange"));
    let k12 = bridges(&st).bridges[0].dv_dp;
    assert!(k12 < 0.0, "the stable ensemble's gap bridge sits between its folds here: dV12/dP = {k12}");
    for sol in [&st, &un] {
        let v: f64 = bridges(sol).volumes.iter().sum();
        assert!(rel(v, 0.0126) < 1e-10);
    }
    assert!(st.f12 > un.f12);
    // with more liquid the ensemble is comfortably stable, dV/dP > 0
    let ok = three([0.05, 0.0, 0.0], Control::Volume(0.1)).unwrap();
    assert!(bridges(&ok).stable, "{}", bridges(&ok).stability);
    assert!(bridges(&ok).dv_dp > 0.0);
    // a wide gap cannot keep its bridge against the contacts unless the liquid
    // is plentiful
    assert!(matches!(three([0.3, 0.0, 0.0], Control::Volume(0.15)), Err(TrimerError::VolumeExchange { bridge: 0, with: ExchangeWith::Bridges, .. })));
}

#[test]
fn closed_form_conventions() {
    // Willett's S+ is built on the half gap: at S+ = 1 the simplified form is 1/13.1
    let v: f64 = 0.01;
    let s = 2.0 * v.sqrt();
    let f = closed_form::force(Model::Willett, s, v, 0.0, 1.0).unwrap();
    assert!((f - 2.0 * PI / 13.1).abs() < 1e-12);
    // effective radius of unequal spheres
    let f2 = closed_form::force(Model::Willett, 0.0, v, 0.0, closed_form::effective_radius(1.0, 3.0)).unwrap();
    assert!((f2 - 2.0 * PI * 1.5).abs() < 1e-12);
}

#[test]
fn three_bridges_in_pressure_control_lose_the_gap_bridge_below_its_pressure_fold() {
    // the bridge at s = 0.3 (theta0 = 5) exists only above its pressure fold, near
    // P = -0.74; the bridges at the contacts exist at any P < 0
    match three([0.3, 0.0, 0.0], Control::Pressure(-3.0)) {
        Err(e @ TrimerError::VolumeExchange { bridge: 0, with: ExchangeWith::Reservoir, .. }) => assert!(e.to_string().contains("bridge 12"), "the message names the bridge: {e}"),
        other => panic!("{other:?}"),
    }
    // at -0.5 the caps of bridges 12 and 13 on bead 1 overlap (32 + 47 deg
    // > 54.9 deg): refused from the physics (#13); separate bridges need
    // P < -0.743, where the gap bridge is at its pressure fold (-0.743):
    // at s = 0.3 there is no pressure for three separate stable bridges
    assert!(matches!(three([0.3, 0.0, 0.0], Control::Pressure(-0.5)), Err(TrimerError::ImpossibleMorphology { .. })));
}

#[test]
fn lookup_table_rows_are_the_exact_bridges() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.csv");
    let gaps = [0.0, 0.1, 0.5];
    let vols = [1e-3, 0.05];
    let ths = [0.0, 30.0];
    let st = trimer::bench::axisym::write_table(&out, &gaps, &vols, &ths).unwrap();
    assert_eq!(st.rows, 12);
    let mut rd = csv::Reader::from_path(&out).unwrap();
    let mut n = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        n += 1;
        let (s, v, th): (f64, f64, f64) = (rec[0].parse().unwrap(), rec[1].parse().unwrap(), rec[2].parse().unwrap());
        match axisym::solve_bridge(s, th.to_radians(), Control::Volume(v), Branch::Stable) {
            Ok(b) => {
                assert_eq!(&rec[3], "ok");
                let f: f64 = rec[4].parse().unwrap();
                assert!(rel(f, b.force) < 1e-9, "{s} {v} {th}");
            }
            Err(_) => assert_eq!(&rec[3], "no_stable_bridge", "{s} {v} {th}"),
        }
    }
    assert_eq!(n, 12);
    // s = 0.5 is beyond rupture for V = 1e-3
    assert!(st.solved < 12);
}
