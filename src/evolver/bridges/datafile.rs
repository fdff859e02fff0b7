//! Datafile and script pieces for three separate pendular bridges between
//! three beads (morphology `bridges`) in one evolver datafile.
//!
//! Owns: which bridges (and which parts of them) a model holds, the start
//! surface (the two-bead bridge's toroidal patch, [`crate::evolver::bridge::datafile::toroid_patch`],
//! placed rigidly along each pair's line of centres), the start volumes (a
//! common toroid pressure, not the exact engine), the constraint numbering and
//! the special-normal procedure of the relaxation script.
//!
//! Geometry from [`Scene::three_beads`]. Constraint numbers (fixed for every
//! model): 1 = plane z = 0, 2 = plane x = 0, and for bridge k (0: 12, 1: 13,
//! 2: 23, pair (i, j)) `3 + 2k` = the cap of bead i, `4 + 2k` = the cap of bead
//! j, each with its pole along the pair's line of centres (bead 1 carries
//! two caps: for bridge 12 and bridge 13). All facets form one body: its
//! volume constraint's multiplier is the common pressure (liquid exchange),
//! or it has a fixed pressure.
//!
//! Models: [`Model::Quarter`] (s13 = s23; mirror planes z = 0 and x = 0: the
//! half of bridge 12 in x >= 0 and z >= 0, the upper half of bridge 13; bridge
//! 23 is the x-mirror image of 13), [`Model::Half`] (z = 0 only: the upper
//! halves of all three) and [`Model::Full`] (everything).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use nalgebra::{Point3, Vector3};

use crate::evolver::bridge::datafile::{toroid_patch, PatchSpec, Placement, Toroid};
use crate::evolver::surface::{header, plane_constraint, sphere_constraint, write_body, write_elements, SphereConstraint, SurfaceBuilder};
use crate::error::{Result, TrimerError};
use crate::scene::{Control, Morphology, Scene};
use crate::evolver::template::{fill, fmt_num, Values};

const FE_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/bridges/three_bridges.fe"));

/// Constraint numbers.
pub const C_PLANE_Z: usize = 1;
pub const C_PLANE_X: usize = 2;

/// The pairs of the three bridges, in the order 12, 13, 23 (0-based beads).
pub const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];
pub const PAIR_NAMES: [&str; 3] = ["12", "13", "23"];

/// Sphere constraint of bead `pair.0` (`end` 0) or `pair.1` (`end` 1) for bridge k.
pub fn cap_constraint(k: usize, end: usize) -> usize {
    3 + 2 * k + end
}

/// (constraint, bead) for every cap constraint of the datafile.
pub fn constraint_beads() -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    for (k, &(i, j)) in PAIRS.iter().enumerate() {
        v.push((cap_constraint(k, 0), i));
        v.push((cap_constraint(k, 1), j));
    }
    v
}

/// Which part of the surface is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// Mirror planes z = 0 and x = 0 (needs s13 = s23).
    Quarter,
    /// Mirror plane z = 0.
    Half,
    /// The whole surface.
    Full,
}

impl Model {
    /// The model a scene needs: full on request, else quarter when x = 0 is a
    /// mirror plane, else half.
    pub fn for_scene(scene: &Scene, full: bool) -> Model {
        if full {
            Model::Full
        } else if scene.mirror_x() {
            Model::Quarter
        } else {
            Model::Half
        }
    }

    /// Mirror images of the modelled part that make the whole surface.
    pub fn images(self) -> f64 {
        match self {
            Model::Quarter => 4.0,
            Model::Half => 2.0,
            Model::Full => 1.0,
        }
    }

    /// Fraction of bridge k (0: 12, 1: 13, 2: 23) that the model holds
    /// (0 for a bridge that is only a mirror image).
    pub fn fraction(self, k: usize) -> f64 {
        match (self, k) {
            (Model::Quarter, 0) => 0.25,
            (Model::Quarter, 1) => 0.5,
            (Model::Quarter, _) => 0.0,
            (Model::Half, _) => 0.5,
            (Model::Full, _) => 1.0,
        }
    }

    /// The modelled cap constraints with their beads (for the contact-line forces).
    pub fn modelled_caps(self) -> Vec<(usize, usize)> {
        match self {
            Model::Quarter => vec![(cap_constraint(0, 1), 1), (cap_constraint(1, 0), 0), (cap_constraint(1, 1), 2)],
            _ => constraint_beads(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Model::Quarter => "quarter",
            Model::Half => "half",
            Model::Full => "full",
        }
    }
}

/// One bridge of the start surface.
#[derive(Clone, Debug)]
pub struct StartBridge {
    /// 0: 12, 1: 13, 2: 23.
    pub k: usize,
    /// The toroid's whole volume.
    pub volume: f64,
    /// Fraction of the bridge in the model (0: mirror image only).
    pub fraction: f64,
}

/// A generated three-bridge problem.
#[derive(Clone, Debug)]
pub struct ThreeBridgesDatafile {
    pub model: Model,
    pub text: String,
    /// Bridges 12, 13, 23 of the start surface.
    pub bridges: Vec<StartBridge>,
    /// Volume of the modelled part of the start surface, from its facets and
    /// the same cap line integrals evolver uses ([`cap_content`]).
    pub start_volume: f64,
    pub facets: usize,
    /// Body target volume (modelled part) or fixed pressure.
    pub target_volume: Option<f64>,
    pub fixed_pressure: Option<f64>,
}

/// Toroidal start bridges for the scene's three pairs at one common toroid
/// pressure: the requested pressure, or (volume control) the pressure at which
/// the three toroids' volumes add up to V (bisection; toroid volumes grow with
/// the pressure on the large-neck branch). If no common pressure is found the
/// volume is split equally. This is the closed-form (circle-arc meridian)
/// approximation, independent of the exact engine.
pub(crate) fn start_bridges(scene: &Scene, theta: f64) -> Result<[Toroid; 3]> {
    let gaps = PAIRS.map(|(i, j)| scene.gap(i, j).max(0.0));
    let at = |p: f64| -> Result<[Toroid; 3]> {
        let t = [0, 1, 2].map(|k| Toroid::for_control(gaps[k], theta, Control::Pressure(p)));
        match t {
            [Ok(a), Ok(b), Ok(c)] => Ok([a, b, c]),
            [Err(e), _, _] | [_, Err(e), _] | [_, _, Err(e)] => Err(e),
        }
    };
    match scene.control {
        Control::Pressure(p) => at(p).map_err(|e| toroid_miss(scene, theta, p, e)),
        Control::Volume(v) => {
            let total = |t: &[Toroid; 3]| t.iter().map(|x| x.volume()).sum::<f64>();
            // bracket: p_hi with too much liquid, p_lo with too little
            let mut p_hi = -0.5;
            let mut p_lo = -1.0;
            let mut bracket = None;
            for _ in 0..60 {
                match at(p_lo) {
                    Ok(t) if total(&t) < v => {
                        bracket = Some((p_lo, p_hi));
                        break;
                    }
                    Ok(_) => {
                        p_hi = p_lo;
                        p_lo *= 1.3;
                    }
                    Err(_) => break,
                }
            }
            if let (Some((mut lo, mut hi)), Ok(t_hi)) = (bracket, at(p_hi))
                && total(&t_hi) > v
            {
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    match at(mid) {
                        Ok(t) if total(&t) < v => lo = mid,
                        Ok(_) => hi = mid,
                        Err(_) => lo = mid,
                    }
                }
                if let Ok(t) = at(0.5 * (lo + hi)) {
                    return Ok(t);
                }
            }
            let third = Control::Volume(v / 3.0);
            Ok([Toroid::for_control(gaps[0], theta, third)?, Toroid::for_control(gaps[1], theta, third)?, Toroid::for_control(gaps[2], theta, third)?])
        }
    }
}

/// The error of [`start_bridges`] when the toroids at fixed pressure `p`
/// failed with `missed`. The toroid's pressure range is narrower than the
/// exact bridge's (at gap 0.15, theta0 20 deg it reaches only P = -2.56, where the
/// exact stable bridge goes to -3.3 and beyond): a bridge whose toroid
/// cannot reach P while the exact bridge exists there is refused before any
/// work, naming the gap and the ensemble's exact volume at P to solve at
/// instead. (Starting such a bridge from the exact profile was tried: evolver
/// then failed at level 2 on a contact-line vertex, and the rust minimizer
/// drained or blew up at level 0.) When the exact engine finds no bridge
/// either, its error names the gap, angle and pressure.
fn toroid_miss(scene: &Scene, theta: f64, p: f64, missed: TrimerError) -> TrimerError {
    let gaps = PAIRS.map(|(i, j)| scene.gap(i, j).max(0.0));
    let exact = |g: f64| crate::axisym::solve_bridge(g, theta, Control::Pressure(p), crate::axisym::Branch::Stable);
    let Some(&g) = gaps.iter().find(|&&g| Toroid::for_control(g, theta, Control::Pressure(p)).is_err()) else {
        return missed;
    };
    let total = match gaps.iter().map(|&g| exact(g).map(|b| b.volume)).sum::<Result<f64>>() {
        Ok(v) => v,
        Err(e) => return e,
    };
    TrimerError::Unsupported {
        engine: "evolver or rust".into(),
        what: format!("three bridges at P = {p} with a bridge at gap {}", (g * 1e9).round() / 1e9),
        reason: format!(
            "their start surface, a toroidal bridge, cannot reach that pressure at this gap and theta0 {} deg, although the exact bridge exists there (near its pressure fold); the ensemble's volume at P is V = {total:.6}: solve with --volume for that state, or --engine axisym",
            scene.theta0_deg
        ),
    }
}

/// Gauss-Legendre nodes and weights on [0, 1] (5 points).
const GAUSS5: [(f64, f64); 5] = [
    (0.046_910_077_030_668, 0.118_463_442_528_094_54),
    (0.230_765_344_947_158_45, 0.239_314_335_249_683_23),
    (0.5, 0.284_444_444_444_444_44),
    (0.769_234_655_052_841_6, 0.239_314_335_249_683_23),
    (0.953_089_922_969_332, 0.118_463_442_528_094_54),
];

/// Content (symmetric-content volume share) of the wetted cap face bounded by
/// contact-line segments (a, b), oriented with the cap on their left seen from
/// outside the bead: -(1/3) [ c . (1/2) sum u_a x u_b / R + R A_cap ], with the
/// cap area A_cap the line integral of R (p x u) . dr / (R + p.u) by 5-point
/// Gauss quadrature per segment (the formulation's content integrand).
pub fn cap_content(segments: &[(Point3<f64>, Point3<f64>)], center: Point3<f64>, pole: Vector3<f64>, radius: f64) -> f64 {
    let mut vec_area = Vector3::zeros();
    let mut area = 0.0;
    for &(a, b) in segments {
        let (ua, ub) = (a - center, b - center);
        vec_area += 0.5 * ua.cross(&ub);
        let dr = b - a;
        for (t, w) in GAUSS5 {
            let u = ua + (ub - ua) * t;
            area += w * radius * pole.cross(&u).dot(&dr) / (radius + pole.dot(&u));
        }
    }
    -(center.coords.dot(&vec_area) / radius + radius * area) / 3.0
}

/// Pole of bridge k's cap on its bead `end` (0: bead i, towards j; 1: bead j, towards i).
pub fn pole(scene: &Scene, k: usize, end: usize) -> Vector3<f64> {
    let (i, j) = PAIRS[k];
    let e = scene.unit(i, j);
    if end == 0 { e } else { -e }
}

/// The frame of bridge k: local x from bead i to bead j, azimuth 0 in the
/// plane z = 0, the mid-point of the centres as origin.
fn placement(scene: &Scene, k: usize) -> Placement {
    let (i, j) = PAIRS[k];
    let e1 = scene.unit(i, j);
    let e2 = Vector3::z().cross(&e1);
    let origin = Point3::from((scene.beads[i].center.coords + scene.beads[j].center.coords) * 0.5);
    Placement { origin, e1, e2 }
}

/// Datafile parameter names of bead b's centre.
pub fn center_params(b: usize) -> [String; 3] {
    ["x", "y", "z"].map(|a| format!("b{}{a}", b + 1))
}

/// The start surface of a model: the toroidal bridges at one pressure
/// ([`start_bridges`]), the modelled part of each triangulated by
/// [`toroid_patch`] along its pair's line of centres, with this module's
/// constraint numbers. Shared by the datafile and by the built-in
/// minimizer's three bridges ([`crate::minimizer::bridges`]).
#[derive(Clone, Debug)]
pub struct StartSurface {
    pub(crate) surface: SurfaceBuilder,
    /// Bridges 12, 13, 23.
    pub bridges: Vec<StartBridge>,
}

/// Builds the [`StartSurface`] of a scene and model. `n_phi`: azimuthal
/// intervals per quarter turn of every bridge.
pub fn start_surface(scene: &Scene, model: Model, n_phi: usize) -> Result<StartSurface> {
    if scene.beads.len() != 3 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "a three-bridge datafile needs three beads"));
    }
    if scene.morphology != Morphology::Bridges {
        return Err(TrimerError::invalid("morphology", scene.morphology, "bridges"));
    }
    if model == Model::Quarter && !scene.mirror_x() {
        return Err(TrimerError::invalid("model", "quarter", "a quarter model needs s13 = s23 (x = 0 a mirror plane)"));
    }
    if n_phi < 2 {
        return Err(TrimerError::invalid("n_phi", n_phi, "at least 2 azimuthal intervals per quarter"));
    }
    if scene.beads.iter().any(|b| b.center.z != 0.0) {
        return Err(TrimerError::invalid("beads", "z != 0", "bead centres in the plane z = 0"));
    }
    let theta = scene.theta0();
    let toroids = start_bridges(scene, theta)?;
    let mut sb = SurfaceBuilder::default();
    let mut bridges = Vec::new();
    for (k, &(i, j)) in PAIRS.iter().enumerate() {
        let t = toroids[k];
        let fraction = model.fraction(k);
        bridges.push(StartBridge { k, volume: t.volume(), fraction });
        if fraction == 0.0 {
            continue;
        }
        let half = 0.5 * (scene.beads[j].center - scene.beads[i].center).norm();
        let n_t = PatchSpec::meridian_intervals(&t, n_phi);
        let (cap_minus, cap_plus) = (cap_constraint(k, 0), cap_constraint(k, 1));
        let spec = match (model, k) {
            (Model::Quarter, 0) => PatchSpec {
                n_phi,
                n_t,
                quarters: 2,
                both_halves: false,
                cap_minus,
                cap_plus,
                mid_plane: Some(C_PLANE_X),
                phi_start_plane: Some(C_PLANE_Z),
                phi_end_plane: Some(C_PLANE_Z),
            },
            (Model::Full, _) => PatchSpec {
                n_phi,
                n_t,
                quarters: 4,
                both_halves: true,
                cap_minus,
                cap_plus,
                mid_plane: None,
                phi_start_plane: None,
                phi_end_plane: None,
            },
            _ => PatchSpec {
                n_phi,
                n_t,
                quarters: 2,
                both_halves: true,
                cap_minus,
                cap_plus,
                mid_plane: None,
                phi_start_plane: Some(C_PLANE_Z),
                phi_end_plane: Some(C_PLANE_Z),
            },
        };
        toroid_patch(&mut sb, &t, half, &spec, &placement(scene, k));
    }
    // every free vertex outside every bead (the toroids fit their own pair;
    // a bridge reaching a third bead means the morphology does not fit)
    for (n, (p, cons)) in sb.vertices.iter().enumerate() {
        for (b, bead) in scene.beads.iter().enumerate() {
            let on = cons.iter().any(|&c| c >= 3 && constraint_beads().contains(&(c, b)));
            let d = (p - bead.center).norm();
            if !on && d <= bead.radius {
                return Err(TrimerError::NoSolution(format!(
                    "three-bridge start vertex {} at {p:?} is inside bead {} (distance {d:.6} from its centre): the toroidal bridges do not fit this scene",
                    n + 1,
                    b + 1
                )));
            }
        }
    }
    Ok(StartSurface { surface: sb, bridges })
}

/// Builds the start surface and datafile. `n_phi`: azimuthal intervals per
/// quarter turn of every bridge.
pub fn datafile(scene: &Scene, model: Model, n_phi: usize) -> Result<ThreeBridgesDatafile> {
    let theta = scene.theta0();
    let StartSurface { surface: sb, bridges } = start_surface(scene, model, n_phi)?;
    let el = sb.elements()?;
    let start_volume = builder_volume(&sb, scene);
    let images = model.images();
    let (target_volume, fixed_pressure) = match scene.control {
        Control::Volume(v) => (Some(v / images), None),
        Control::Pressure(p) => (None, Some(p)),
    };
    let mut params = BTreeMap::new();
    for (b, bead) in scene.beads.iter().enumerate() {
        let names = center_params(b);
        for (name, &x) in names.into_iter().zip(bead.center.coords.iter()) {
            params.insert(name, x);
        }
    }
    params.insert(crate::evolver::surface::COS_THETA_PARAM.to_string(), theta.cos());
    let mut constraints = plane_constraint(C_PLANE_Z, 2);
    constraints.push('\n');
    constraints.push_str(&plane_constraint(C_PLANE_X, 0));
    for (k, &(i, j)) in PAIRS.iter().enumerate() {
        for (end, b) in [(0, i), (1, j)] {
            constraints.push('\n');
            constraints.push_str(&sphere_constraint(&SphereConstraint {
                id: cap_constraint(k, end),
                center_params: center_params(b),
                pole: pole(scene, k, end),
                radius: scene.beads[b].radius,
            }));
        }
    }
    let g = scene.gaps3().expect("three beads");
    let title = format!(
        "three pendular bridges, gaps {},{},{}, theta0 {} deg, {:?}, model {}",
        fmt_num(g.s12),
        fmt_num(g.s13),
        fmt_num(g.s23),
        fmt_num(scene.theta0_deg),
        scene.control,
        model.name()
    );
    let mut v = Values::new();
    v.set("header", header(&title, &params))
        .set("model", model.name())
        .num("images", images)
        .set("constraints", constraints)
        .set("elements", write_elements(&el))
        .set("bodies", write_body(el.facets.len(), target_volume, fixed_pressure));
    let text = fill("three_bridges.fe", FE_TEMPLATE, &v)?;
    Ok(ThreeBridgesDatafile { model, text, bridges, start_volume, facets: el.facets.len(), target_volume, fixed_pressure })
}

/// A contact-line segment (tail, head).
type Segment = (Point3<f64>, Point3<f64>);

/// Volume of a start surface's modelled part: facet symmetric content plus
/// the cap contents of its contact lines (boundary edges on a cap
/// constraint, run in their one facet's direction: the cap on the left).
fn builder_volume(sb: &SurfaceBuilder, scene: &Scene) -> f64 {
    let mut vol = 0.0;
    let mut segs: BTreeMap<usize, Vec<Segment>> = BTreeMap::new();
    let mut count: BTreeMap<(usize, usize), i32> = BTreeMap::new();
    for t in &sb.triangles {
        let [a, b, c] = t.map(|i| sb.vertices[i].0.coords);
        vol += a.dot(&b.cross(&c)) / 6.0;
        for e in 0..3 {
            let (p, q) = (t[e], t[(e + 1) % 3]);
            *count.entry((p.min(q), p.max(q))).or_default() += 1;
        }
    }
    for t in &sb.triangles {
        for e in 0..3 {
            let (p, q) = (t[e], t[(e + 1) % 3]);
            if count[&(p.min(q), p.max(q))] != 1 {
                continue;
            }
            for &c in &sb.vertices[p].1 {
                if c >= 3 && sb.vertices[q].1.contains(&c) {
                    segs.entry(c).or_default().push((sb.vertices[p].0, sb.vertices[q].0));
                }
            }
        }
    }
    for (c, s) in segs {
        let k = (c - 3) / 2;
        let end = (c - 3) % 2;
        let b = if end == 0 { PAIRS[k].0 } else { PAIRS[k].1 };
        vol += cap_content(&s, scene.beads[b].center, pole(scene, k, end), scene.beads[b].radius);
    }
    vol
}

/// Evolver procedures for the relaxation script: `setsn` sets every vertex's
/// special normal `snv` radial from the nearest line-of-centres segment, and
/// then, for the contact-line vertices, radial from their own bridge's
/// segment (a contact vertex of a thick bridge can lie nearer another pair's
/// segment). Bead centres are read from the datafile parameters.
pub fn setsn_procedures() -> String {
    let mut s = String::from(
        "sn_px := 0; sn_py := 0; sn_pz := 0; sn_qx := 0; sn_qy := 0; sn_qz := 0; sn_t := 0; sn_d := 0; sn_best := 0;\n\
         sn_ex := 0; sn_ey := 0; sn_ez := 0; sn_nx := 0; sn_ny := 0; sn_nz := 0; sn_nn := 0;\n\
         // nearest point (sn_qx, sn_qy, sn_qz) to (sn_px, ...) over segments tried so far\n\
         procedure sn_seg(real ax, real ay, real az, real bx, real by, real bz) {\n\
         \x20 sn_t := ((sn_px-ax)*(bx-ax) + (sn_py-ay)*(by-ay) + (sn_pz-az)*(bz-az))/((bx-ax)^2 + (by-ay)^2 + (bz-az)^2);\n\
         \x20 sn_t := sn_t < 0 ? 0 : (sn_t > 1 ? 1 : sn_t);\n\
         \x20 sn_ex := ax + sn_t*(bx-ax); sn_ey := ay + sn_t*(by-ay); sn_ez := az + sn_t*(bz-az);\n\
         \x20 sn_d := (sn_px-sn_ex)^2 + (sn_py-sn_ey)^2 + (sn_pz-sn_ez)^2;\n\
         \x20 if sn_d < sn_best then { sn_best := sn_d; sn_qx := sn_ex; sn_qy := sn_ey; sn_qz := sn_ez; };\n\
         }\n",
    );
    let seg = |i: usize, j: usize| -> String {
        let (a, b) = (center_params(i), center_params(j));
        format!("sn_seg({}, {}, {}, {}, {}, {});", a[0], a[1], a[2], b[0], b[1], b[2])
    };
    let set = "sn_nx := sn_px - sn_qx; sn_ny := sn_py - sn_qy; sn_nz := sn_pz - sn_qz; sn_nn := sqrt(sn_nx^2 + sn_ny^2 + sn_nz^2); \
               if sn_nn < 1e-12 then { sn_nx := 0; sn_ny := 0; sn_nz := 1; sn_nn := 1; }; \
               vv.snv[1] := sn_nx/sn_nn; vv.snv[2] := sn_ny/sn_nn; vv.snv[3] := sn_nz/sn_nn;";
    s.push_str("procedure setsn() {\n");
    let _ = writeln!(
        s,
        "  foreach vertex vv do {{ sn_px := vv.x; sn_py := vv.y; sn_pz := vv.z; sn_best := 1e30; {} {} {} {set} }};",
        seg(0, 1),
        seg(0, 2),
        seg(1, 2)
    );
    for (k, &(i, j)) in PAIRS.iter().enumerate() {
        let _ = writeln!(
            s,
            "  foreach vertex vv where on_constraint {} or on_constraint {} do {{ sn_px := vv.x; sn_py := vv.y; sn_pz := vv.z; sn_best := 1e30; {} {set} }};",
            cap_constraint(k, 0),
            cap_constraint(k, 1),
            seg(i, j)
        );
    }
    s.push_str("}\n");
    s
}

/// The closed-form volume of the toroidal start bridges (whole surface), for checks.
pub fn toroid_total(df: &ThreeBridgesDatafile) -> f64 {
    df.bridges.iter().map(|b| b.volume).sum()
}

/// The modelled fraction of the toroids' volume.
pub fn toroid_modelled(df: &ThreeBridgesDatafile) -> f64 {
    df.bridges.iter().map(|b| b.volume * b.fraction).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Gaps3;

    fn scene(g: [f64; 3], c: Control) -> Scene {
        Scene::three_beads(Gaps3 { s12: g[0], s13: g[1], s23: g[2] }, 5.0, c, Morphology::Bridges).unwrap()
    }

    /// At fixed P the gap-0.15 bridge's toroid cannot reach P = -3.322
    /// (theta0 20 deg; the toroid stops near -2.56) although the exact stable
    /// bridge exists there (V 0.029972; the ensemble's total 0.15): refused
    /// naming the gap and the volume to solve at, not "beyond rupture".
    #[test]
    fn a_pressure_the_toroid_cannot_reach_is_refused_naming_the_volume() {
        let p = -3.3220286579;
        let sc = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.05, s23: 0.15 }, 20.0, Control::Pressure(p), Morphology::Bridges).unwrap();
        assert!(Toroid::for_control(0.15, sc.theta0(), Control::Pressure(p)).is_err());
        match start_surface(&sc, Model::Half, 4) {
            Err(e @ TrimerError::Unsupported { .. }) => {
                let m = e.to_string();
                assert!(m.contains("gap 0.15:") && m.contains("V = 0.150000") && !m.contains("rupture"), "{m}");
            }
            other => panic!("expected a refusal, got {:?}", other.map(|s| s.bridges.len())),
        }
        // beyond the exact family's reach the exact engine's own error stands
        let far = Scene::three_beads(Gaps3 { s12: 0.1, s13: 0.05, s23: 0.15 }, 20.0, Control::Pressure(2.0), Morphology::Bridges).unwrap();
        assert!(matches!(start_surface(&far, Model::Half, 4), Err(TrimerError::NoSolution(_))));
    }

    #[test]
    fn start_pressure_shares_the_volume() {
        let sc = scene([0.1, 0.0, 0.0], Control::Volume(0.116));
        let t = start_bridges(&sc, sc.theta0()).unwrap();
        let v: f64 = t.iter().map(|x| x.volume()).sum();
        assert!((v - 0.116).abs() < 1e-9, "{v}");
        assert!((t[0].pressure() - t[1].pressure()).abs() < 1e-6 && (t[1].pressure() - t[2].pressure()).abs() < 1e-6);
        // the narrower gaps hold more liquid at one pressure
        assert!(t[1].volume() > t[0].volume());
    }

    #[test]
    fn start_volume_of_each_model_approaches_the_toroids() {
        // the triangulated start's volume (facets + cap line integrals) tends
        // to the closed-form toroid volume of the modelled part: a check of
        // every orientation and sign of the cap contents and the placement
        let sc = scene([0.1, 0.0, 0.0], Control::Volume(0.116));
        // (second order overall; the meridian count is rounded, so single
        // doublings of n_phi are uneven)
        let mut quarter_err = 0.0;
        for model in [Model::Quarter, Model::Half, Model::Full] {
            let err = |n| {
                let df = datafile(&sc, model, n).unwrap();
                (df.start_volume - toroid_modelled(&df)).abs()
            };
            let (e4, e32) = (err(4), err(32));
            assert!(e32 < e4 / 10.0, "{model:?}: {e4:e} -> {e32:e}");
            let df = datafile(&sc, model, 32).unwrap();
            assert!(e32 < 1e-3 * toroid_modelled(&df), "{model:?}: {e32:e}");
            assert!(((toroid_modelled(&df) * model.images()) - 0.116).abs() < 1e-9);
            // the models are exact fractions of one another
            if model == Model::Quarter {
                quarter_err = e32;
            } else {
                assert!((e32 * model.images() - quarter_err * 4.0).abs() < 1e-9, "{model:?}");
            }
        }
        // a scene without the x mirror
        let sc = scene([0.1, 0.05, 0.0], Control::Pressure(-6.0));
        assert!(datafile(&sc, Model::Quarter, 4).is_err());
        let df = datafile(&sc, Model::Half, 16).unwrap();
        assert!((df.start_volume - toroid_modelled(&df)).abs() < 3e-3 * toroid_modelled(&df), "{} vs {}", df.start_volume, toroid_modelled(&df));
        assert!(df.text.contains(" pressure -6"));
    }

    #[test]
    fn datafile_is_deterministic_and_names_every_cap() {
        let sc = scene([0.1, 0.0, 0.0], Control::Volume(0.116));
        let a = datafile(&sc, Model::Quarter, 3).unwrap();
        assert_eq!(a.text, datafile(&sc, Model::Quarter, 3).unwrap().text);
        for c in 1..=8 {
            assert!(a.text.contains(&format!("constraint {c} ")), "constraint {c}");
        }
        assert!(!a.text.contains("NaN"));
        assert!(setsn_procedures().contains("on_constraint 7 or on_constraint 8"));
    }
}
