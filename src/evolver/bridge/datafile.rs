//! Datafile and script for a pendular bridge between two beads.
//!
//! Geometry (from [`Scene::two_beads`]): beads at x = -(1+s/2) and +(1+s/2).
//! The default model is 1/8 of the surface: the part in x >= 0, y >= 0,
//! z >= 0, bounded by the mirror planes x = 0 (mid-plane), y = 0 and z = 0
//! and by bead 2's contact line; [`BridgeModel::Full`] is the whole surface
//! with both contact lines. Constraint numbers are fixed for both models:
//! 1 = sphere of bead 1 (pole +x), 2 = sphere of bead 2 (pole -x),
//! 3, 4, 5 = the planes x = 0, y = 0, z = 0.
//!
//! The start surface is the exact axisymmetric bridge at the requested
//! volume or pressure ([`start_meridian`]), triangulated here uniformly in
//! meridian arc length and azimuth; the toroidal (circle-arc meridian)
//! approximation ([`Toroid`], [`toroid_patch`]) remains the start of the
//! three-bead bridges and the chimera. Every free vertex is checked to lie outside the beads and the
//! contact-line vertices are placed exactly on the spheres.

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Write as _;

use nalgebra::{Point3, Vector3};

use crate::evolver::surface::{header, plane_constraint, sphere_constraint, write_body, write_elements, SphereConstraint, SurfaceBuilder};
use crate::error::{Result, TrimerError};
use crate::scene::{Control, Scene};
use crate::evolver::template::{fill, fmt_num, Values};
use crate::evolver::protocol::{LevelScalarSet, LevelReport};

const FE_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/bridge/bridge.fe"));
const CMD_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/bridge/bridge.cmd"));
const SADDLE_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/bridge/bridge_saddle.cmd"));
const ENERGY_TEMPLATE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/bridge/bridge_energy.cmd"));

/// Constraint numbers of the bridge datafiles.
pub(crate) const C_BEAD1: usize = 1;
pub(crate) const C_BEAD2: usize = 2;
pub(crate) const C_PLANE_X: usize = 3;
pub(crate) const C_PLANE_Y: usize = 4;
pub(crate) const C_PLANE_Z: usize = 5;

/// Which part of the surface is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BridgeModel {
    /// 1/8 of the surface, mirror planes x = 0, y = 0, z = 0.
    Eighth,
    /// The whole surface.
    Full,
}

impl BridgeModel {
    /// How many copies of the modelled part make the whole surface.
    pub(crate) fn images(self) -> f64 {
        match self {
            BridgeModel::Eighth => 8.0,
            BridgeModel::Full => 1.0,
        }
    }
}

/// The toroidal approximation of a bridge: circle-arc meridian of radius
/// `rho1` centred on the mid-plane at distance `rho2 + rho1` from the axis,
/// meeting each sphere at the contact angle at filling angle `beta`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Toroid {
    pub(crate) gap: f64,
    pub(crate) theta: f64,
    pub(crate) beta: f64,
    pub(crate) rho1: f64,
    pub(crate) rho2: f64,
}

impl Toroid {
    pub(crate) fn new(gap: f64, theta: f64, beta: f64) -> Toroid {
        let xc = gap / 2.0 + 1.0 - beta.cos();
        let rho1 = xc / (beta + theta).cos();
        let rho2 = beta.sin() - rho1 * (1.0 - (beta + theta).sin());
        Toroid { gap, theta, beta, rho1, rho2 }
    }

    /// x of the contact lines (|x|).
    pub(crate) fn xc(&self) -> f64 {
        self.gap / 2.0 + 1.0 - self.beta.cos()
    }

    /// Meridian angle at the contact line (0 at the neck).
    pub(crate) fn psi_c(&self) -> f64 {
        FRAC_PI_2 - self.beta - self.theta
    }

    /// Laplace pressure of the toroid at its neck, 1/rho2 - 1/rho1.
    pub(crate) fn pressure(&self) -> f64 {
        1.0 / self.rho2 - 1.0 / self.rho1
    }

    /// Liquid volume: the solid of revolution between the contact planes minus
    /// the two spherical caps inside it.
    pub(crate) fn volume(&self) -> f64 {
        let (r1, a, x) = (self.rho1, self.rho1 + self.rho2, self.xc());
        let root = (r1 * r1 - x * x).max(0.0).sqrt();
        let half_int = a * a * x + r1 * r1 * x - x.powi(3) / 3.0 - a * (x * root + r1 * r1 * (x / r1).asin());
        let h = 1.0 - self.beta.cos();
        let cap = PI * h * h * (3.0 - h) / 3.0;
        2.0 * (PI * half_int - cap)
    }

    /// Valid when the neck is open and the meridian meets the bead.
    fn valid(&self) -> bool {
        self.rho2 > 0.0 && self.rho1 > 0.0 && self.psi_c() > 0.0 && self.rho1.is_finite()
    }

    /// The toroid with the given control: bisection on the filling angle (for
    /// a pressure, on the large-neck branch where P rises with the filling angle).
    pub(crate) fn for_control(gap: f64, theta: f64, control: Control) -> Result<Toroid> {
        let f = |beta: f64| -> f64 {
            let t = Toroid::new(gap, theta, beta);
            match control {
                Control::Volume(v) => t.volume() - v,
                Control::Pressure(p) => t.pressure() - p,
            }
        };
        // valid filling angles: from tiny up to where the neck or the angle closes
        let mut hi = (FRAC_PI_2 - theta) * 0.999;
        while !Toroid::new(gap, theta, hi).valid() && hi > 1e-6 {
            hi *= 0.98;
        }
        let mut lo = 1e-4_f64.min(hi / 2.0);
        while !Toroid::new(gap, theta, lo).valid() && lo < hi {
            lo *= 1.5;
        }
        if let Control::Pressure(_) = control {
            // P(beta) falls from +inf (neck closing, small-neck branch) to a
            // minimum and rises on the large-neck (stable) branch: bisect there
            let n = 400;
            let mut best = (f64::INFINITY, lo);
            for k in 0..=n {
                let b = lo + (hi - lo) * k as f64 / n as f64;
                let t = Toroid::new(gap, theta, b);
                if t.valid() && t.pressure() < best.0 {
                    best = (t.pressure(), b);
                }
            }
            lo = best.1;
        }
        let (flo, fhi) = (f(lo), f(hi));
        if !(flo < 0.0 && fhi > 0.0) {
            return Err(TrimerError::NoSolution(format!(
                "no toroidal start bridge for gap {gap}, theta {:.3} deg and {control:?} (filling angles {lo:.3e}..{hi:.3} rad give {flo:.3e}..{fhi:.3e} off target); the bridge may not exist (beyond rupture?)",
                theta.to_degrees()
            )));
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 { lo = mid } else { hi = mid }
        }
        Ok(Toroid::new(gap, theta, 0.5 * (lo + hi)))
    }

    /// A point of the surface at meridian angle psi (signed: x < 0 for psi < 0)
    /// and azimuth phi from the y axis towards z.
    fn point(&self, psi: f64, phi: f64) -> Point3<f64> {
        let r = self.rho1 + self.rho2 - self.rho1 * psi.cos();
        Point3::new(self.rho1 * psi.sin(), r * phi.cos(), r * phi.sin())
    }
}

/// How the start surface is triangulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// Azimuthal intervals on a quarter turn.
    pub n_phi: usize,
}

impl Default for Resolution {
    fn default() -> Self {
        Resolution { n_phi: 3 }
    }
}

/// A generated bridge problem: the datafile and what it was built from.
#[derive(Clone, Debug)]
pub struct BridgeDatafile {
    /// The exact bridge the start surface triangulates (read by the tests,
    /// which compare the start surface with it).
    #[cfg(test)]
    pub(crate) exact: crate::axisym::AxisymBridge,
    /// The datafile text.
    pub text: String,
    /// The start surface's exact volume and energy of the modelled part, from
    /// its facets and the exact spherical caps of its contact polygon(s),
    /// computed here independently of evolver.
    pub start_volume: f64,
    pub start_energy: f64,
    /// Body target volume (volume control) of the modelled part (read by the tests).
    #[cfg(test)]
    pub(crate) target_volume: Option<f64>,
}
impl PatchSpec {
    /// The patch of a two-bead bridge model: the 1/8 (one quarter in phi, the
    /// x >= 0 half, closed by the three mirror planes) or the whole surface.
    pub(crate) fn for_model(model: BridgeModel, n_phi: usize, n_t: usize) -> PatchSpec {
        let eighth = model == BridgeModel::Eighth;
        PatchSpec {
            n_phi,
            n_t,
            quarters: if eighth { 1 } else { 4 },
            both_halves: !eighth,
            cap_minus: C_BEAD1,
            cap_plus: C_BEAD2,
            mid_plane: eighth.then_some(C_PLANE_X),
            phi_start_plane: eighth.then_some(C_PLANE_Z),
            phi_end_plane: eighth.then_some(C_PLANE_Y),
        }
    }
}


/// Builds the start surface and datafile for a two-bead scene (the stable bridge).
pub fn datafile(scene: &Scene, model: BridgeModel, res: Resolution, start_theta_deg: f64) -> Result<BridgeDatafile> {
    datafile_on(scene, model, res, start_theta_deg, crate::axisym::Branch::Stable)
}

/// [`datafile`] from the exact bridge on `branch` (the unstable one: the
/// small-neck profile, the start of evolver's saddle solve,
/// [`crate::evolver::bridge::unstable`]).
pub fn datafile_on(scene: &Scene, model: BridgeModel, res: Resolution, start_theta_deg: f64, branch: crate::axisym::Branch) -> Result<BridgeDatafile> {
    if scene.beads.len() != 2 {
        return Err(TrimerError::invalid("beads", scene.beads.len(), "a bridge datafile needs two beads"));
    }
    if res.n_phi < 2 {
        return Err(TrimerError::invalid("n_phi", res.n_phi, "at least 2 azimuthal intervals per quarter"));
    }
    let gap = scene.gap(0, 1);
    let bead_x = scene.beads[1].center.x;
    let theta = scene.theta0();
    // The start shape: toroid at the start angle with the requested control
    // (volume control) or the requested pressure at the target angle.
    let start_theta = start_theta_deg.to_radians();
    let n_phi = res.n_phi;
    // volume control starts at the start angle, pressure control at the target one
    let meridian_theta = if matches!(scene.control, Control::Volume(_)) { start_theta } else { theta };
    let (exact, meridian) = start_meridian(gap, meridian_theta, scene.control, branch, n_phi)?;
    #[cfg(not(test))]
    let _ = exact;
    let n_t = meridian.n_t();

    let mut sb = SurfaceBuilder::default();
    let spec = PatchSpec::for_model(model, n_phi, n_t);
    meridian_patch(&mut sb, &meridian, bead_x, &spec, &Placement::identity());
    // every free vertex outside both beads
    for (k, (p, cons)) in sb.vertices.iter().enumerate() {
        if cons.contains(&C_BEAD1) || cons.contains(&C_BEAD2) {
            continue;
        }
        for b in &scene.beads {
            let d = (p - b.center).norm();
            if d <= b.radius {
                return Err(TrimerError::NoSolution(format!(
                    "start surface vertex {} at {p:?} is inside a bead (distance {d:.6} from its centre); the toroidal start does not fit this scene",
                    k + 1
                )));
            }
        }
    }
    let el = sb.elements()?;
    let (start_volume, start_energy) = start_volume_energy(&sb, scene, model, scene.theta0().cos());

    let images = model.images();
    let (target_volume, fixed_pressure) = match scene.control {
        Control::Volume(v) => (Some(v / images), None),
        Control::Pressure(p) => (None, Some(p)),
    };
    let mut params = BTreeMap::new();
    params.insert("bx1".to_string(), -bead_x);
    params.insert("bx2".to_string(), bead_x);
    params.insert("by".to_string(), 0.0);
    params.insert("bz".to_string(), 0.0);
    params.insert(crate::evolver::surface::COS_THETA_PARAM.to_string(), start_theta.cos());
    // Bead 1's constraint is declared in both models (unused by the 1/8
    // model) so that scripts can name it.
    let mut constraints = sphere_constraint(&SphereConstraint {
        id: C_BEAD1,
        center_params: ["bx1".into(), "by".into(), "bz".into()],
        pole: Vector3::new(1.0, 0.0, 0.0),
        radius: 1.0,
    });
    constraints.push('\n');
    constraints.push_str(&sphere_constraint(&SphereConstraint {
        id: C_BEAD2,
        center_params: ["bx2".into(), "by".into(), "bz".into()],
        pole: Vector3::new(-1.0, 0.0, 0.0),
        radius: 1.0,
    }));
    if model == BridgeModel::Eighth {
        for (id, axis) in [(C_PLANE_X, 0), (C_PLANE_Y, 1), (C_PLANE_Z, 2)] {
            constraints.push('\n');
            constraints.push_str(&plane_constraint(id, axis));
        }
    }
    let title = format!(
        "pendular bridge, gap {}, theta0 {} deg, {:?}, model {:?}",
        fmt_num(gap),
        fmt_num(scene.theta0_deg),
        scene.control,
        model
    );
    let mut v = Values::new();
    v.set("header", header(&title, &params))
        .set("constraints", constraints)
        .set("elements", write_elements(&el))
        .set("bodies", write_body(el.facets.len(), target_volume, fixed_pressure));
    let text = fill("bridge.fe", FE_TEMPLATE, &v)?;
    Ok(BridgeDatafile {
        #[cfg(test)]
        exact,
        text,
        start_volume,
        start_energy,
        #[cfg(test)]
        target_volume,
    })
}

/// The start meridian of a two-bead bridge: the exact axisymmetric bridge
/// ([`crate::axisym::solve_bridge`], on `branch`) at the scene's gap, angle
/// and control, sampled by [`Meridian::exact`]. Seeding from the exact
/// profile covers every (s, V, theta0) where the exact engine finds a stable
/// bridge (convex ones too, theta0 up to 90 deg, where the toroid's meridian
/// does not meet the bead) and starts the relaxation at the answer. When
/// the exact engine finds none, its error is returned: it names the
/// requested gap, angle and volume or pressure, and why (beyond rupture,
/// below the pressure fold, filling angle beyond 90 deg).
pub(crate) fn start_meridian(gap: f64, theta: f64, control: Control, branch: crate::axisym::Branch, n_phi: usize) -> Result<(crate::axisym::AxisymBridge, Meridian)> {
    let b = crate::axisym::solve_bridge(gap, theta, control, branch)?;
    let m = Meridian::exact(&b, n_phi)?;
    Ok((b, m))
}

/// Which part of a toroidal bridge surface [`toroid_patch`] triangulates, and
/// the constraints of its boundary vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PatchSpec {
    /// Azimuthal intervals per quarter turn.
    pub(crate) n_phi: usize,
    /// Meridian intervals from the neck to a contact line.
    pub(crate) n_t: usize,
    /// Quarter turns of azimuth from phi = 0 (1, 2 or 3; 4 closes the ring).
    pub(crate) quarters: usize,
    /// Both halves (psi from -psi_c to psi_c); else the + half only, its neck
    /// row on `mid_plane`.
    pub(crate) both_halves: bool,
    /// Sphere constraints of the contact lines at psi = -psi_c and +psi_c.
    pub(crate) cap_minus: usize,
    pub(crate) cap_plus: usize,
    /// Plane constraint of the neck row of a half patch.
    pub(crate) mid_plane: Option<usize>,
    /// Plane constraints of the rows at phi = 0 and at the last azimuth (open patches).
    pub(crate) phi_start_plane: Option<usize>,
    pub(crate) phi_end_plane: Option<usize>,
}

impl PatchSpec {
    /// A meridian interval count matching `n_phi`: equal chord sagitta along the
    /// meridian (radius rho1) and around the axis (mean radius), so neither
    /// direction dominates the start surface's discretisation error.
    pub(crate) fn meridian_intervals(toroid: &Toroid, n_phi: usize) -> usize {
        let r_mean = 0.5 * (toroid.rho2 + toroid.beta.sin());
        ((n_phi as f64) * (toroid.psi_c() / FRAC_PI_2) * (toroid.rho1 / r_mean).sqrt()).round().max(2.0) as usize
    }
}

/// A rigid placement of a bridge's local frame: the local x axis (bead at +x)
/// along `e1`, the azimuth phi = 0 along `e2`, phi = 90 deg along e1 x e2, the
/// mid-point at `origin`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Placement {
    pub(crate) origin: Point3<f64>,
    pub(crate) e1: Vector3<f64>,
    pub(crate) e2: Vector3<f64>,
}

impl Placement {
    /// The two-bead bridge's own frame.
    pub(crate) fn identity() -> Placement {
        Placement { origin: Point3::origin(), e1: Vector3::x(), e2: Vector3::y() }
    }

    fn e3(&self) -> Vector3<f64> {
        self.e1.cross(&self.e2)
    }

    /// Local to global coordinates.
    pub(crate) fn apply(&self, p: Point3<f64>) -> Point3<f64> {
        if *self == Placement::identity() {
            return p;
        }
        self.origin + self.e1 * p.x + self.e2 * p.y + self.e3() * p.z
    }
}

/// Triangulates the toroid (or the part of it that `spec` names) into `sb`,
/// uniformly in meridian angle and azimuth, placed by `place`; `half_distance`
/// is the distance from the mid-point to each bead centre. Contact-line
/// vertices are placed exactly on the spheres; vertices meant to lie in a
/// mirror plane of the placement get exact zero coordinates when the frame is
/// axis-aligned. Triangles are oriented away from the bridge axis (out of the
/// liquid). Returns the vertex grid (rows from the -psi_c or the neck row).
pub(crate) fn toroid_patch(sb: &mut SurfaceBuilder, toroid: &Toroid, half_distance: f64, spec: &PatchSpec, place: &Placement) -> Vec<Vec<usize>> {
    meridian_patch(sb, &Meridian::of_toroid(toroid, spec.n_t), half_distance, spec, place)
}

/// A bridge meridian sampled for a start surface: `rows[i]` = (x, r) of row
/// i from the neck (x = 0) to the contact line (the last row, at filling
/// angle `beta`, placed exactly on the sphere by [`meridian_patch`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Meridian {
    pub(crate) beta: f64,
    pub(crate) rows: Vec<(f64, f64)>,
}

impl Meridian {
    /// The toroid's circle-arc meridian, uniform in meridian angle.
    pub(crate) fn of_toroid(t: &Toroid, n_t: usize) -> Meridian {
        let rows = (0..=n_t)
            .map(|i| {
                let q = t.point(t.psi_c() * i as f64 / n_t as f64, 0.0);
                (if i == 0 { 0.0 } else { q.x }, q.y)
            })
            .collect();
        Meridian { beta: t.beta, rows }
    }

    /// The exact axisymmetric bridge's meridian ([`crate::axisym`]), uniform
    /// in arc length, with as many intervals as the toroid rule gives a
    /// circle arc of the same length and turning ([`PatchSpec::meridian_intervals`]):
    /// n_t = n_phi sqrt(L * turning / r_mean) / (pi/2), at least 2.
    pub(crate) fn exact(b: &crate::axisym::AxisymBridge, n_phi: usize) -> Result<Meridian> {
        // (x, r, psi) from the contact line to the mid-plane: reverse it
        let mut pts = b.profile(400)?;
        pts.reverse();
        if pts.len() < 2 {
            return Err(TrimerError::NoSolution("the exact bridge profile has no points".into()));
        }
        pts[0][0] = 0.0;
        let mut s = vec![0.0];
        let mut turning = 0.0;
        for w in pts.windows(2) {
            let l = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            s.push(s.last().unwrap() + l);
            turning += (w[1][2] - w[0][2]).abs();
        }
        let len = *s.last().unwrap();
        let r_mean = 0.5 * (b.neck_radius + b.filling_angle.sin());
        let n_t = ((n_phi as f64) * (len * turning / r_mean).sqrt() / FRAC_PI_2).round().max(2.0) as usize;
        let mut rows = Vec::with_capacity(n_t + 1);
        let mut k = 0;
        for i in 0..=n_t {
            let target = len * i as f64 / n_t as f64;
            while k + 2 < s.len() && s[k + 1] < target {
                k += 1;
            }
            let t = ((target - s[k]) / (s[k + 1] - s[k]).max(1e-300)).clamp(0.0, 1.0);
            rows.push((pts[k][0] + t * (pts[k + 1][0] - pts[k][0]), pts[k][1] + t * (pts[k + 1][1] - pts[k][1])));
        }
        Ok(Meridian { beta: b.filling_angle, rows })
    }

    /// Meridian intervals from the neck to the contact line.
    pub(crate) fn n_t(&self) -> usize {
        self.rows.len() - 1
    }
}

/// [`toroid_patch`] for any sampled meridian (`spec.n_t` must be its
/// [`Meridian::n_t`]).
pub(crate) fn meridian_patch(sb: &mut SurfaceBuilder, meridian: &Meridian, half_distance: f64, spec: &PatchSpec, place: &Placement) -> Vec<Vec<usize>> {
    let (n_phi, n_t) = (spec.n_phi, spec.n_t);
    debug_assert_eq!(n_t, meridian.n_t());
    let periodic = spec.quarters >= 4;
    let lo = if spec.both_halves { -(n_t as i64) } else { 0 };
    let rows: Vec<i64> = (lo..=n_t as i64).collect();
    let cols = if periodic { 4 * n_phi } else { spec.quarters * n_phi + 1 };
    let mut grid: Vec<Vec<usize>> = Vec::new();
    for &i in &rows {
        let mut row = Vec::new();
        for j in 0..cols {
            let (cphi, sphi) = exact_cos_sin(j, n_phi);
            let mut cons = Vec::new();
            let p = if i.unsigned_abs() as usize == n_t {
                // exactly on the sphere
                let (sb_, cb) = (meridian.beta.sin(), meridian.beta.cos());
                let sign = i.signum() as f64;
                cons.push(if i > 0 { spec.cap_plus } else { spec.cap_minus });
                Point3::new(sign * (half_distance - cb), sb_ * cphi, sb_ * sphi)
            } else {
                let (x, r) = meridian.rows[i.unsigned_abs() as usize];
                Point3::new(if i == 0 { 0.0 } else { i.signum() as f64 * x }, r * cphi, r * sphi)
            };
            if !periodic {
                if let (0, Some(c)) = (i, spec.mid_plane) {
                    cons.push(c);
                }
                if let (true, Some(c)) = (j == cols - 1, spec.phi_end_plane) {
                    cons.push(c);
                }
                if let (0, Some(c)) = (j, spec.phi_start_plane) {
                    cons.push(c);
                }
            }
            cons.sort_unstable();
            row.push(sb.vertex(place.apply(p), cons));
        }
        grid.push(row);
    }
    let ncell_j = if periodic { cols } else { cols - 1 };
    for a in 0..rows.len() - 1 {
        for j in 0..ncell_j {
            let j1 = (j + 1) % cols;
            let (v00, v10, v01, v11) = (grid[a][j], grid[a + 1][j], grid[a][j1], grid[a + 1][j1]);
            let c = centroid(sb, &[v00, v10, v01, v11]) - place.origin;
            let out = c - place.e1 * c.dot(&place.e1);
            // Alternate diagonals (no global shear), chosen in the frame of
            // the first-octant cell this cell is a mirror image of, so that a
            // patch over several quarters or both halves is exactly the mirror
            // images of the one-octant mesh (the full two-bead surface is the
            // eight images of the 1/8 model's mesh).
            let i = rows[a];
            let (la, flips_a) = if i >= 0 { (i as usize, 0) } else { ((-i - 1) as usize, 1) };
            let (q, jj) = (j / n_phi, j % n_phi);
            let (lj, flips_j) = if q % 2 == 1 { (n_phi - 1 - jj, 1) } else { (jj, 0) };
            let main = ((la + lj) % 2 == 0) ^ ((flips_a + flips_j) % 2 == 1);
            if main {
                sb.triangle(v00, v10, v11, out);
                sb.triangle(v00, v11, v01, out);
            } else {
                sb.triangle(v00, v10, v01, out);
                sb.triangle(v10, v11, v01, out);
            }
        }
    }
    grid
}

/// cos and sin of j quarter-turn/n steps, exact at multiples of 90 degrees (so
/// vertices meant to lie in a mirror plane have an exact zero coordinate).
fn exact_cos_sin(j: usize, n: usize) -> (f64, f64) {
    if j.is_multiple_of(n) {
        match (j / n) % 4 {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        }
    } else {
        let phi = FRAC_PI_2 * j as f64 / n as f64;
        (phi.cos(), phi.sin())
    }
}

fn centroid(sb: &SurfaceBuilder, v: &[usize]) -> Point3<f64> {
    let mut c = Vector3::zeros();
    for &i in v {
        c += sb.vertices[i].0.coords;
    }
    Point3::from(c / v.len() as f64)
}

/// Volume and energy of the start surface of the modelled part, computed
/// directly: volume by the divergence theorem over the facets (planes through
/// the origin contribute nothing) plus each wetted cap region closed by cones
/// from the bead centre; energy as facet area minus cos(theta0) times the
/// wetted cap areas (the caps bounded by the exact circles through the
/// contact vertices, which all sit at one filling angle in the start).
fn start_volume_energy(sb: &SurfaceBuilder, scene: &Scene, model: BridgeModel, cos_theta: f64) -> (f64, f64) {
    let mut vol = 0.0;
    let mut area = 0.0;
    for t in &sb.triangles {
        let [a, b, c] = t.map(|i| sb.vertices[i].0.coords);
        vol += a.dot(&b.cross(&c)) / 6.0;
        area += 0.5 * (b - a).cross(&(c - a)).norm();
    }
    // Each cap: the contact polygon is a set of chords; the face of the body on
    // the bead is the spherical cap bounded by the circle through the contact
    // vertices (exact in the start), closed against the chords by thin
    // spherical-segment slivers that we neglect at O(chord^3) per chord: the
    // same discretisation evolver's straight-edge integrals make.
    // Cap region content via symmetric content: -(1/3)(c . vector area + R * area).
    let beta = {
        // filling angle from any contact vertex of bead 2
        let b2 = scene.beads[1].center;
        let v = sb.vertices.iter().find(|(_, c)| c.contains(&C_BEAD2)).map(|(p, _)| *p).unwrap_or(b2);
        let u = v - b2;
        (-u.x).clamp(-1.0, 1.0).acos()
    };
    let frac = match model {
        BridgeModel::Eighth => 0.25,
        BridgeModel::Full => 1.0,
    };
    let cap_area = 2.0 * PI * (1.0 - beta.cos()) * frac;
    let ncaps = match model {
        BridgeModel::Eighth => 1.0,
        BridgeModel::Full => 2.0,
    };
    // vector area of a cap around pole p is p * pi sin^2 beta (full circle);
    // the quarter cap's vector area along x is a quarter of that (its y and z
    // parts dot to zero with c = (cx, 0, 0)).
    let c_dot_vec_area = -scene.beads[1].center.x * PI * beta.sin().powi(2) * frac; // c . (-x) * pi sin^2
    let cap_content = -(c_dot_vec_area + cap_area) / 3.0;
    vol += ncaps * cap_content;
    let energy = area - cos_theta * ncaps * cap_area;
    (vol, energy)
}

/// Settings of the relaxation script.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptSettings {
    /// Levels to produce, as refinement counts relative to the loaded mesh;
    /// the first entry may be 0 (relax the loaded mesh without refining).
    pub(crate) levels: Vec<u32>,
    /// Level label of refinement count 0 (so a continuation from a level-k dump
    /// keeps counting from k).
    pub(crate) level_offset: u32,
    pub(crate) theta0_deg: f64,
    /// `g` steps per block of the grooming loop.
    pub(crate) g_block: u32,
    /// Cap on groom-and-Newton cycles per level.
    pub(crate) max_cycles: u32,
    /// Cycles that groom (u, V) before the rest use plain g.
    pub(crate) groom_cycles: u32,
    /// Relative energy change of the confirming g pass below which a level is converged.
    pub(crate) g_tol: f64,
    /// Fraction of the level-to-level energy change that the confirming g
    /// pass may still change E by (see the script).
    pub(crate) g_frac: f64,
    /// Energy (modelled part) of the previous level, when continuing from a
    /// dump; None for a fresh start (the start surface's energy is used).
    pub(crate) e_previous_level: Option<f64>,
    /// Energy change of a hessian step below which Newton stops.
    pub(crate) h_tol: f64,
    pub(crate) max_hessian: u32,
    pub(crate) images: f64,
    /// Dump file name pattern, `{}` replaced by the level.
    pub(crate) dump_prefix: String,
    /// Extra procedure definitions of the datafile family (empty for the
    /// two-bead bridge; the three-bridge model sets its special normal field).
    pub(crate) procedures: String,
    /// Commands run at the start of every Newton phase (empty for the bridge).
    pub(crate) newton_prelude: String,
    /// Commands run once on the loaded surface before the first level (a warm
    /// start's move to the new scene, [`warm_moves`]; empty otherwise).
    pub(crate) prelude: String,
}

impl ScriptSettings {
    pub fn new(theta0_deg: f64, model: BridgeModel, levels: Vec<u32>) -> ScriptSettings {
        ScriptSettings {
            levels,
            level_offset: 0,
            theta0_deg,
            g_block: 20,
            max_cycles: 20,
            groom_cycles: 3,
            g_tol: 1e-7,
            g_frac: 1e-3,
            e_previous_level: None,
            h_tol: 1e-12,
            max_hessian: 12,
            images: model.images(),
            dump_prefix: "bridge_L".into(),
            procedures: String::new(),
            newton_prelude: String::new(),
            prelude: String::new(),
        }
    }

    pub fn dump_name(&self, level: u32) -> String {
        format!("{}{level}.dmp", self.dump_prefix)
    }

    /// Level labels this script reports.
    pub(crate) fn level_labels(&self) -> Vec<u32> {
        self.levels.iter().map(|l| l + self.level_offset).collect()
    }
}

/// The relaxation script: the prelude and the target contact angle, then for
/// each level refine, relax, Newton, report and dump. Also used by the three-bridge
/// model (one body of separate bridges), with its own procedures and Newton prelude.
pub fn script(s: &ScriptSettings) -> Result<String> {
    let mut stages = s.prelude.clone();
    let _ = writeln!(stages, "ctheta := cos({}*pi/180);\nrecalc;", fmt_num(s.theta0_deg));
    let levels = level_lines(s)?;
    let mut v = Values::new();
    v.set("stages", stages)
        .set("levels", levels)
        .set("g_block", s.g_block.to_string())
        .set("max_cycles", s.max_cycles.to_string())
        .set("groom_cycles", s.groom_cycles.to_string())
        .num("g_tol", s.g_tol)
        .num("g_frac", s.g_frac)
        .num("e_level", s.e_previous_level.unwrap_or(0.0))
        .num("h_tol", s.h_tol)
        .set("max_hessian", s.max_hessian.to_string())
        .num("images", s.images)
        .set("procedures", s.procedures.clone())
        .set("newton_prelude", s.newton_prelude.clone())
        .set("report_level", LevelReport::printf_lines("  ", "lev"));
    fill("bridge.cmd", CMD_TEMPLATE, &v)
}

/// Per level of `s`: the refinements, then converge, report and dump.
fn level_lines(s: &ScriptSettings) -> Result<String> {
    let mut levels = String::new();
    let mut done = 0u32;
    for &l in &s.levels {
        if l < done {
            return Err(TrimerError::invalid("levels", format!("{:?}", s.levels), "increasing refinement counts"));
        }
        let label = l + s.level_offset;
        let _ = writeln!(levels, "// level {label}");
        for _ in done..l {
            levels.push_str("r;\n");
        }
        done = l;
        let _ = writeln!(levels, "printf \"TRIMER level_start {label}\\n\";");
        let _ = writeln!(levels, "converge_level();");
        let _ = writeln!(levels, "report_level({label});");
        let _ = writeln!(levels, "dump \"{}\";", s.dump_name(label));
    }
    Ok(levels)
}

/// The unstable bridge's script (`templates/bridge/bridge_saddle.cmd`):
/// the levels of `s` as [`script`] makes them, each converged by plain
/// Newton steps only (a descent slides off the saddle) and reporting its
/// Hessian's negative count as `saddle_index_<level>`. Uses `h_tol`,
/// `max_hessian`, `images`, the levels and the contact angle of `s`; a
/// warm-start prelude, procedures or a Newton prelude are refused (the
/// saddle solve has none).
pub(crate) fn saddle_script(s: &ScriptSettings) -> Result<String> {
    if !(s.prelude.is_empty() && s.procedures.is_empty() && s.newton_prelude.is_empty()) {
        return Err(TrimerError::invalid("saddle script", "prelude/procedures", "the unstable bridge's script takes no warm start or extra procedures"));
    }
    let mut v = Values::new();
    v.set("levels", level_lines(s)?)
        .num("theta0_deg", s.theta0_deg)
        .num("h_tol", s.h_tol)
        .set("max_hessian", s.max_hessian.to_string())
        .num("images", s.images)
        .set("report_level", LevelReport::printf_lines("  ", "lev"));
    fill("bridge_saddle.cmd", SADDLE_TEMPLATE, &v)
}

/// Sub-steps of a warm start's move: at most this relative stretch of the
/// bridge's length (2 x_c) per step.
pub(crate) const WARM_MAX_STRETCH: f64 = 0.1;
/// ... at most this relative volume change per step (log ratio).
pub(crate) const WARM_MAX_VOLUME_STEP: f64 = 0.1;
/// ... at most this pressure change per step, relative to |P| + 1.
pub(crate) const WARM_MAX_PRESSURE_STEP: f64 = 0.1;
/// ... and never more than this many steps.
pub(crate) const WARM_MAX_STEPS: usize = 40;

/// Commands that turn a converged bridge surface of the same model, converged
/// at gap `from_gap` with control `from` (a level dump loaded as the
/// datafile), into the start surface of `to`. In sub-steps (each at most
/// [`WARM_MAX_STRETCH`] of the bridge's length, [`WARM_MAX_VOLUME_STEP`] in
/// log volume, [`WARM_MAX_PRESSURE_STEP`] in pressure; at most
/// [`WARM_MAX_STEPS`]), each followed by 20 gradient steps and two Newton line
/// searches (`hessian_seek`, radial special normal): the beads move apart
/// with the mesh mapped along as in the energy route (contact-line vertices
/// rigidly with their bead, free vertices between the contact lines
/// stretched linearly in x, the mid-plane fixed), and the body's target
/// volume (of the modelled part) or fixed pressure moves towards the new one.
/// One big step fails: pulling touching beads to s = 0.1 in one go doubles
/// the stretched bridge's volume, which the volume projection cannot undo.
/// Finally the bead parameters and the control are set to the new values
/// exactly. The control kind must be the one the dump's body already has.
/// Ends by setting `e_level`, the reference of the convergence test's
/// `g_frac |E - e_level|` term: in a cold start the previous level's energy,
/// so the allowed remaining change is a fraction of the discretisation
/// change between levels. A warm start has no previous level; it passes the
/// previous point's change between this level and the one below
/// (`level_energy_change`, modelled part) and `e_level` is set that far above
/// the moved surface's energy (without it: the moved energy itself, a
/// stricter test).
pub(crate) fn warm_moves(from_gap: f64, from: Control, to: &Scene, model: BridgeModel, level_energy_change: Option<f64>) -> Result<String> {
    if to.beads.len() != 2 {
        return Err(TrimerError::invalid("beads", to.beads.len(), "a bridge warm start needs two beads"));
    }
    let ds = to.gap(0, 1) - from_gap;
    if !ds.is_finite() {
        return Err(TrimerError::invalid("warm start gap", from_gap, "must be finite"));
    }
    let images = model.images();
    let (control_steps, set_control) = match (from, to.control) {
        (Control::Volume(v0), Control::Volume(v1)) => {
            let n = ((v1 / v0).ln().abs() / WARM_MAX_VOLUME_STEP).ceil();
            (n, format!("set body[1] target {} * exp(log({} / {}) * warm_i / warm_n);", fmt_num(v0 / images), fmt_num(v1), fmt_num(v0)))
        }
        (Control::Pressure(p0), Control::Pressure(p1)) => {
            let n = ((p1 - p0).abs() / (WARM_MAX_PRESSURE_STEP * (p0.abs() + 1.0))).ceil();
            (n, format!("set body[1] pressure {} + ({}) * warm_i / warm_n;", fmt_num(p0), fmt_num(p1 - p0)))
        }
        _ => return Err(TrimerError::invalid("warm start control", format!("{from:?} -> {:?}", to.control), "the control kind cannot change in a warm start")),
    };
    if !control_steps.is_finite() {
        return Err(TrimerError::invalid("warm start control", format!("{from:?}"), "must be a finite, positive volume or a finite pressure"));
    }
    let bx2 = to.beads[1].center.x;
    let mut s = String::new();
    let _ = writeln!(s, "// warm start (generated by trimer): from gap {} to {}, {from:?} to {:?}", fmt_num(from_gap), fmt_num(to.gap(0, 1)), to.control);
    let _ = writeln!(s, "warm_ds := {};", fmt_num(ds));
    let _ = writeln!(s, "warm_xc := avg(vertex where on_constraint {C_BEAD2}, x);");
    let _ = writeln!(s, "warm_n := maximum(ceil(abs(warm_ds) / ({} * 2 * warm_xc)), {});", fmt_num(WARM_MAX_STRETCH), fmt_num(control_steps.max(1.0)));
    let _ = writeln!(s, "warm_n := minimum(warm_n, {WARM_MAX_STEPS});");
    let _ = writeln!(s, "warm_dd := warm_ds / warm_n;");
    let _ = writeln!(s, "warm_i := 0;");
    let free = format!("(not on_constraint {C_BEAD1}) and (not on_constraint {C_BEAD2})");
    let _ = writeln!(s, "while warm_i < warm_n do {{");
    let _ = writeln!(s, "  warm_i := warm_i + 1;");
    let _ = writeln!(s, "  warm_xc := avg(vertex where on_constraint {C_BEAD2}, x);");
    // the spheres first: a vertex set on a constraint is projected onto it
    let _ = writeln!(s, "  bx2 := bx2 + warm_dd/2;");
    let _ = writeln!(s, "  bx1 := bx1 - warm_dd/2;");
    let _ = writeln!(s, "  set vertex x x + warm_dd/2 where on_constraint {C_BEAD2};");
    if model == BridgeModel::Full {
        let _ = writeln!(s, "  set vertex x x - warm_dd/2 where on_constraint {C_BEAD1};");
    }
    let _ = writeln!(s, "  set vertex x x + (warm_dd/2)*x/warm_xc where {free} and (abs(x) < warm_xc);");
    let _ = writeln!(s, "  set vertex x x + warm_dd/2 where {free} and (x >= warm_xc);");
    let _ = writeln!(s, "  set vertex x x - warm_dd/2 where {free} and (x <= -warm_xc);");
    let _ = writeln!(s, "  {set_control}");
    let _ = writeln!(s, "  recalc;");
    let _ = writeln!(s, "  g 20;");
    // Newton line searches with the radial special normal move the contact
    // line, which gradient steps barely do at small angles; without them a
    // volume step 0.05 -> 0.035 reached level 1 with Hessian index 3 and Newton diverged
    let _ = writeln!(s, "  hessian_special_normal on; hessian_seek; hessian_seek; hessian_special_normal off;");
    let _ = writeln!(s, "}};");
    let _ = writeln!(s, "printf \"TRIMER warm_steps %g\\n\", warm_n;");
    let _ = writeln!(s, "bx2 := {};", fmt_num(bx2));
    let _ = writeln!(s, "bx1 := {};", fmt_num(-bx2));
    match to.control {
        Control::Volume(v) => {
            let _ = writeln!(s, "set body[1] target {};", fmt_num(v / images));
        }
        Control::Pressure(p) => {
            let _ = writeln!(s, "set body[1] pressure {};", fmt_num(p));
        }
    }
    let _ = writeln!(s, "recalc;");
    let _ = writeln!(s, "e_level := total_energy + {};", fmt_num(level_energy_change.unwrap_or(0.0).abs()));
    Ok(s)
}

/// The energy-route script, run on a converged level dump: re-converge with
/// Newton only, then shift bead 2 (and bead 1 in the full model) by +-ds/2
/// with the mesh mapped along, re-converging each state, and print the energies.
pub(crate) fn energy_script(s: &ScriptSettings, ds: f64, one_sided: bool) -> Result<String> {
    let mut v = Values::new();
    v.num("ds", ds)
        .set("one_sided", if one_sided { "1" } else { "0" })
        .num("h_tol", s.h_tol)
        .set("max_hessian", s.max_hessian.to_string())
        .num("images", s.images);
    fill("bridge_energy.cmd", ENERGY_TEMPLATE, &v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(s: f64, v: f64) -> Scene {
        Scene::two_beads(s, 5.0, Control::Volume(v)).unwrap()
    }

    #[test]
    fn toroid_volume_matches_a_numerical_integral() {
        let t = Toroid::for_control(0.1, 5f64.to_radians(), Control::Volume(0.05)).unwrap();
        assert!((t.volume() - 0.05).abs() < 1e-12);
        // slices: pi (r_surface^2 - r_bead^2) over the half bridge, midpoint rule
        let n = 200_000;
        let (xc, h) = (t.xc(), 1.0 + 0.1 / 2.0);
        let mut v = 0.0;
        for k in 0..n {
            let x = (k as f64 + 0.5) * xc / n as f64;
            let r = t.rho1 + t.rho2 - (t.rho1 * t.rho1 - x * x).sqrt();
            let rb2 = (1.0 - (x - h).powi(2)).max(0.0);
            v += std::f64::consts::PI * (r * r - rb2) * xc / n as f64;
        }
        assert!((2.0 * v - t.volume()).abs() < 1e-8, "{} vs {}", 2.0 * v, t.volume());
    }

    #[test]
    fn toroid_meets_the_bead_at_the_contact_angle() {
        let theta = 20f64.to_radians();
        let t = Toroid::new(0.05, theta, 0.4);
        let pc = t.psi_c();
        let p = t.point(pc, 0.0);
        let h = 1.0 + 0.025;
        // on the sphere
        assert!(((p.x - h).powi(2) + p.y * p.y - 1.0).abs() < 1e-12);
        // meridian tangent (d/dpsi, pointing away from the bead into the
        // interface) against the sphere tangent pointing into the wetted cap
        let tan_surface = -Vector3::new(pc.cos(), pc.sin(), 0.0);
        let u = Vector3::new(p.x - h, p.y, 0.0);
        let tan_cap = Vector3::new(-u.y, u.x, 0.0) * -1.0; // rotate u by -90 deg: towards the pole (-x)
        let tan_cap = if tan_cap.x < 0.0 { tan_cap } else { -tan_cap };
        let angle = tan_surface.dot(&tan_cap).clamp(-1.0, 1.0).acos();
        assert!((angle - theta).abs() < 1e-12, "{} vs {}", angle.to_degrees(), 20.0);
    }

    #[test]
    fn pressure_control_finds_the_toroid_with_that_pressure() {
        let t = Toroid::for_control(0.0, 5f64.to_radians(), Control::Pressure(-5.0)).unwrap();
        assert!((t.pressure() + 5.0).abs() < 1e-10);
        // with a gap, small filling angles are the small-neck branch (P > 0):
        // the large-neck toroid is found, with a volume close to the exact one
        let t = Toroid::for_control(0.05, 5f64.to_radians(), Control::Pressure(-13.427)).unwrap();
        assert!((t.pressure() + 13.427).abs() < 1e-9 && (t.volume() - 0.01).abs() < 0.002, "{t:?} V {}", t.volume());
        assert!(Toroid::for_control(3.0, 5f64.to_radians(), Control::Volume(1e-4)).is_err());
    }

    #[test]
    fn datafiles_are_deterministic_and_scripts_fill() {
        for model in [BridgeModel::Eighth, BridgeModel::Full] {
            let a = datafile(&scene(0.1, 0.05), model, Resolution::default(), 5.0).unwrap();
            let b = datafile(&scene(0.1, 0.05), model, Resolution::default(), 5.0).unwrap();
            assert_eq!(a.text, b.text);
            assert!(a.text.contains("SYMMETRIC_CONTENT") && a.text.contains("constraint 2"));
            let s = script(&ScriptSettings::new(5.0, model, vec![0, 1, 2])).unwrap();
            assert!(s.contains("dump \"bridge_L2.dmp\"") && s.trim_end().ends_with("quit 0"));
            assert!(energy_script(&ScriptSettings::new(5.0, model, vec![]), 1e-3, false).unwrap().contains("quit 0"));
        }
        let p = datafile(&Scene::two_beads(0.0, 5.0, Control::Pressure(-5.0)).unwrap(), BridgeModel::Eighth, Resolution::default(), 5.0).unwrap();
        assert!(p.text.contains(" pressure -5"));
        assert!(p.target_volume.is_none());
    }

    #[test]
    fn start_surface_converges_to_the_exact_bridge_it_samples() {
        // volume and energy of the triangulated start, computed from its
        // facets and exact caps, approach the toroid's analytic values at
        // second order once the mesh resolves the meridian
        let sc = scene(0.05, 0.05);
        let (mut last_dv, mut last_de) = (f64::INFINITY, f64::INFINITY);
        for n_phi in [8, 16, 32] {
            let df = datafile(&sc, BridgeModel::Eighth, Resolution { n_phi }, 5.0).unwrap();
            let e_tor = df.exact.energy;
            let (dv, de) = ((df.start_volume * 8.0 - 0.05).abs(), (df.start_energy * 8.0 - e_tor).abs());
            assert!(dv < last_dv / 2.5 && de < last_de / 2.5, "n_phi {n_phi}: errors {dv:e}, {de:e} after {last_dv:e}, {last_de:e}");
            (last_dv, last_de) = (dv, de);
        }
        assert!(last_dv < 1e-3 * 0.05 && last_de < 1e-3);
        let df = datafile(&sc, BridgeModel::Eighth, Resolution::default(), 5.0).unwrap();
        assert!(!df.text.contains("NaN"));
    }
}
