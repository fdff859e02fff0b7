//! Three separate pendular bridges between three beads, exchanging liquid at a
//! common pressure (paper section III.C.1), in the exact engine and in evolver.
//!
//! # Exact engine (`axisym::bridges`)
//!
//! Each bridge is the exact two-bead bridge at the common P (method, stability
//! conditions and coalescence test in the module docs). Pressure control: a
//! bridge below its pressure fold is sucked up by the reservoir and the command
//! says so. Volume control: the common P with V12 + V13 + V23 = V, followed
//! along the neck of the bridge at the widest gap, which may legitimately sit
//! between its own volume and pressure folds. The stability verdict needs every
//! bridge on its large-neck branch and, with k_i = dP/dV_i,
//! k12 + k13 + k23 > 0 and k12 k13 + k12 k23 + k13 k23 > 0. On that boundary
//! dV/dP of the ensemble passes through zero (the gap bridge is sucked up); it
//! can also change sign through infinity at a bridge's own pressure fold
//! without loss of stability. `coalescence_margin_deg` is, per bead,
//! alpha_i - beta_ij - beta_ik (the contact circles touch at zero).
//!
//! # Evolver (`evolver::bridges`, `templates/bridges/`)
//!
//! - One datafile holds the three bridges, each the two-bead bridge's toroidal
//!   start patch at the target contact angle along its pair's line of centres;
//!   each cap has its own sphere constraint with its pole along that line
//!   (z = 0 contains every centre and pole, so the closures are exact).
//! - **One body** of all bridge facets: under volume control its Lagrange
//!   multiplier is the common pressure and evolver itself moves liquid between
//!   the bridges; with a fixed pressure it is the pressure ensemble. The start
//!   split comes from the toroids at a common toroid pressure; evolver relaxes
//!   it to the exact split (V12 = 0.0290 at the start, 0.030485 at the end on
//!   the reference scene).
//! - Models: quarter (s13 = s23: mirrors z = 0 and x = 0), half (z = 0 only,
//!   any gaps), `--full`; all three converge (unlike the trimer's, the half
//!   model needs no extra grooming).
//! - Script: the two-bead relaxation script (same cycles, convergence test and
//!   result keys) with a per-vertex special normal radial from the nearest
//!   line-of-centres segment; no angle continuation.
//! - Per-level checks: contact vertices on their sphere, nothing inside a bead,
//!   volume on target, every bridge volume positive, the two contact lines on
//!   each bead apart, and the per-bridge volumes (from the dump: each connected
//!   piece plus its caps' content) adding up to evolver's body volume. A bridge
//!   that loses its liquid or two contact lines that overlap give morphology
//!   `other` and `converged: false`; coalescence is reported, not followed into
//!   a dimer.
//! - Forces and error as for the two-bead bridge; `error_estimate` is the
//!   largest relative claim of F12, F13, F23. No energy route (the exact engine
//!   is the reference).
//! - Stability: the finest converged level with at most 6000 facets
//!   (`STABILITY_MAX_FACETS`): ritz on the 74k-facet level took about 5 minutes
//!   and the signs settle on coarse meshes. As the bridges are one body, the
//!   volume-ensemble probe includes the liquid-exchange mode.
//!
//! Measured on the reference scene (V = 0.116, s12 = 0.1, s13 = s23 = 0, quarter
//! model, volume control):
//!
//! | level | facets | F12 | F13 = F23 | P | evolver clock (s) |
//! |---|---|---|---|---|---|
//! | 0 | 72 | 2.344520 | 4.457203 | -5.195423 | 0.5 |
//! | 2 | 1152 | 2.661862 | 5.108658 | -5.698945 | 9.4 |
//! | 4 | 18432 | 2.705233 | 5.183460 | -5.735150 | 33.9 |
//! | 5 | 73728 | 2.708696 | 5.189407 | -5.737593 | 140.1 |
//! | estimate (levels 3-5) | | 2.710043 +- 2.4e-4 | 5.191740 +- 4.0e-4 | -5.738513 +- 2.1e-4 | |
//! | exact engine | | 2.710008 | 5.191702 | -5.738510 | |
//!
//! Relative errors F12 1.3e-5, F13 7e-6, P 5e-7 against claims of 9e-5, 8e-5,
//! 4e-5 (about 7x conservative); observed ratio 3.25 per level. At the default
//! `--tol 1e-3` the quarter model stops at level 4 (claim 7.7e-4, actual 5e-5,
//! 33 s); the full model reaches the same accuracy at 73728 facets in 135 s
//! (quarter and full agree to 5e-6 on F12). The asymmetric half model at
//! s = (0.1, 0.05, 0) has relative errors 4.6e-5, 1.2e-5, 6e-6 (F12, F13, F23)
//! and bridge volumes within 4e-6 of exact. Pressure control at the exact
//! ensemble's P: F12 1.7e-5, F13 1.0e-5 from exact; the volume converges to
//! 0.116 from below. Stability, quarter: fixed V index 0 (lowest 31.5), fixed P
//! index 0 (26.1); full model, every mode including liquid exchange between
//! bridges 13 and 23: index 0 in both ensembles, as the exact engine says.
