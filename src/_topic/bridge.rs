//! The two-bead pendular bridge in each engine: how it is formulated, solved
//! and checked. Accuracy and speed numbers are in [`super::accuracy`],
//! stability in [`super::stability`].
//!
//! # Exact engine (`axisym`)
//!
//! The bridge between two equal beads is a surface of revolution, so its shape
//! is a 1-D Young-Laplace problem; the method and conventions are in the
//! `axisym` module docs. What matters to a user:
//!
//! - F12 comes out two ways that must agree: at the neck,
//!   F = 2 pi r_n - pi r_n^2 P, and at the contact line,
//!   F = 2 pi r_c cos(psi_c) - pi r_c^2 P with r_c = sin(beta),
//!   psi_c = pi/2 - beta - theta0 (beta the filling angle). They agree to
//!   about 1e-12.
//! - Branches: at fixed gap and angle the bridges form a one-parameter family
//!   followed by the neck radius. `--branch stable` (default) is the large-neck
//!   branch (dV/dr_n > 0), `--branch unstable` the small-neck one; they meet at
//!   the fold, which is the rupture. Under pressure control `stable` means
//!   dP/dr_n > 0. Where the requested solution does not exist (beyond rupture,
//!   below the pressure fold, no unstable branch at s = 0) the command fails
//!   with `no solution` and the reason; it never returns the other branch.
//! - Domain: the half meridian must be monotone in r and must not cut into a
//!   bead. For theta0 above about 75 degrees and V above about 0.05 the family
//!   ends before its fold (a neck would form beside a central bulge);
//!   `trimer rupture` then reports `end_of_monotone_meridians`, located to
//!   about 1e-4 relative in s.
//! - `trimer rupture` finds the largest gap with a bridge of volume V by
//!   bisection on existence; `trimer table` writes the DEM look-up table (rows
//!   beyond the first ruptured gap of a (V, theta) line are skipped).
//!
//! # Evolver (`evolver::bridge`, `templates/bridge/`)
//!
//! **Formulation.** By default 1/8 of the surface (x, y, z >= 0) is modelled,
//! cut by the mirror planes x = 0, y = 0, z = 0 (plane constraints: 90 degree
//! contact, no energy, no content); `--full` models the whole surface. The
//! contact-line vertices lie on a level-set constraint of their sphere, one per
//! wetted cap, each cap with a pole p (unit vector from the bead centre into the
//! cap). With u = r - c the wetted area is the line integral
//! A_cap = loop integral of R (p x u) . dr / (R + p.u), regular except at the
//! antipode -p and zero along great circles through p, so the mirror planes
//! close the caps exactly. The constraint energy integrand is
//! -cos(theta0) R (p x u)/(R + p.u), the content integrand (with
//! `symmetric_content`) -(1/3) \[(c x u)/(2R) + R^2 (p x u)/(R + p.u)\]. No
//! volconst, no energy constant: evolver's body volume is the true liquid
//! volume and its energy the true E of the modelled part. Checked: evolver's
//! volume and energy of the unrelaxed start surface agree with an independent
//! Rust computation, the difference falling 4x per doubling of the start
//! resolution. The same pieces (`evolver::surface::sphere_constraint`) serve
//! every three-bead morphology.
//!
//! **Start surface.** The toroidal (circle-arc meridian) bridge of the requested
//! volume or pressure, triangulated in Rust, independent of the exact engine.
//!
//! **Special normal.** The datafile sets `hessian_special_normal_vector` radial
//! from the bead axis. With evolver's default normal a contact vertex at
//! 5 degrees can barely move and `hessian` freezes the contact line; with
//! `hessian_normal off` the Hessian is indefinite. With the radial field Newton
//! converges quadratically, contact line included.
//!
//! **Script.** Per refinement level k: `r`, then cycles of grooming (`g`,
//! equiangulation `u`, vertex averaging `V`, `g`; the first three cycles only)
//! and Newton (`hessian_seek`, then `hessian` until a step changes E by less
//! than 1e-12), then a confirming plain `g` block and Newton again; then the
//! `TRIMER` result lines and a dump per level. One evolver run yields levels
//! 0-3; each further level is a continuation run from the previous dump.
//!
//! **Convergence.** A level is converged when the confirming pass changes E by
//! less than max(1e-7 |E|, 1e-3 |E_k - E_{k-1}|) and Newton met its 1e-12 step
//! tolerance, within 20 cycles. Otherwise, or when the log shows `Hessian not
//! positive definite` with index > 1 or evolver warnings 1792/1055, the level is
//! flagged and the result says `converged: false` with the reasons. A contact
//! vertex off its sphere, a free vertex inside a bead or volume drift above
//! 1e-6 relative is an error, not a number.
//!
//! **Forces.** Per level the dump is parsed, the contact edges oriented from
//! their facets and reassembled over the mirror planes into whole contact
//! lines; F = sum over segments of (N_s sin theta0 - n_s cos theta0) plus -P
//! times the vector area of the cap, then the pair decomposition (an
//! independent axial computation agrees to 1e-15). Refinement continues until
//! the estimate (see [`super::accuracy`]) is below `--tol` or
//! `--max-refinements` is reached.
//!
//! **Pressure control.** A fixed body pressure, started on the large-neck
//! toroid. Where no toroid reaches the pressure (near the pressure minimum of
//! the family: at s = 0.1 the toroids reach P = -6.9, the bridges -8.7) the
//! driver finds the volume with that pressure by secant iteration on
//! volume-controlled solves (level 3 first, then at the tolerance, until P
//! matches to tol/10) and adds the residual mismatch times dF12/dP to the error
//! estimate (detail `pressure_control`: `fixed_body_pressure` or
//! `volume_secant`). Under pressure control evolver's energy is E - PV; the
//! driver reports E. Near the pressure minimum the claim is loose: at s = 0.1,
//! V = 0.01 it claims 1.3e-3 against an actual 8e-6 (about 30 s), because F12
//! is ill-conditioned in P there.
//!
//! **Energy route** (`--check-energy`). At the last two levels the converged
//! mesh is moved with bead 2 by ds/2 (contact vertices rigidly, free vertices
//! stretched, mid-plane fixed), re-converged by Newton, and F12 = dE/ds by a
//! central difference (one-sided second order at s = 0). The step is fixed,
//! ds = 5e-4 (`ENERGY_DS`): 2e-3 made Newton diverge at s = 0. At s = 0.1,
//! V = 0.05 the energy route gives 3.173384 at level 4, 3.173912 extrapolated,
//! against the contact line's 3.174101 and the exact 3.174004.
//!
//! # Rust minimizer (`minimizer`, `minimizer::bridge`)
//!
//! The same 1/8 model, toroid start and discrete energy as the evolver
//! datafile, relaxed by projected Polak-Ribiere conjugate gradients (details
//! and stopping rule in the `minimizer` module docs), refined 1-to-4 as
//! evolver's `r`, F12 by virtual work, the estimate by the evolver bridge's
//! rule. Measured (`tests/minimizer.rs`):
//!
//! - E, V and area of all recorded bridge dumps equal evolver's printed values
//!   to 2e-14; gradients match finite differences to 2e-10.
//! - The bridge script's levels are relaxed in the normal directions only
//!   (evolver's `hessian_normal on`): relaxing them fully lowers E by 1e-5 to
//!   1.6e-4 relative. Evolver's own full relaxation (`hessian_normal off`) is
//!   stationary for the Rust energy (|r|/|g_E| 9e-13 and 3e-11 at levels 1, 2),
//!   and from a 1e-2 random perturbation the minimizer returns to it (E 1e-12,
//!   P 1e-8, F12 6e-9).
//! - `--gaps 0.1 --volume 0.05`: F12 3.1739996 (exact 3.1740036, 1.3e-6;
//!   claimed 4.5e-6), 768 facets. Also inside the claim: s = 0 / V = 0.05,
//!   V = 0.003, fixed P, s = 0.05 / V = 0.01, theta0 = 40.
//! - Per level the virtual-work F12 is about 4x closer to the exact value than
//!   evolver's contact-line F12 (768 facets: 5e-4 against 6e-3 at s = 0.1).
//!
//! Limits: CG stalls at |r|/|g_E| ~ 1e-7 (soft tangential modes; energy and
//! forces are converged by then) and its iterations grow about 3x per level
//! (3500-7300 at 768 facets), so level 4 and beyond are slow; no grooming, no
//! three-bead scenes, no Hessian; the toroid start fails where the datafile's
//! does (e.g. theta0 = 70, V = 0.1).
