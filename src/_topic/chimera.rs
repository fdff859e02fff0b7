//! The chimera (paper III.A: a dimer at the contacts 13, 23 plus a separate
//! pendular bridge across the gap 12, one liquid body at one pressure) in
//! evolver (`evolver::chimera`, `templates/chimera/`). Quarter model only
//! (s12 > 0, s13 = s23 = 0), volume control only. It is a gradient-flow state
//! (`converged: false`), and at the reference scene it is not resolved as a
//! separated chimera; this page says why.
//!
//! # Start and flow
//!
//! - Start: the dimer's start surface (caps 40/20 deg) plus the two-bead
//!   toroidal patch across the 12 gap, one body. Bead 2 carries two caps with
//!   their own constraints and poles (dimer: pole to bead 3; gap bridge: pole
//!   to bead 1). Start split: one pressure P with
//!   2 V_bridge(s = 0, P) + V_gap(s12, P) = V by the exact engine; the toroid
//!   gets V_gap unless its contact line would come within 2 deg of the dimer's
//!   on bead 2, in which case its filling angle is capped there (s12 = 0.1:
//!   16.3 deg, V 0.025 instead of about 0.065; the flow moves the rest in).
//!   Without the cap the two start contact lines overlapped on bead 2, which
//!   evolver does not see. Start checks are typed no-solution errors.
//! - Run: the dimer's continuation from 20 deg, 60 gradient-flow blocks at
//!   fixed V, the guards released, a probe (fixed V, symmetric modes only);
//!   then guards on, one refinement, 20 more blocks (`CHIMERA_L1_BLOCKS`),
//!   dump and probe. The error estimate is the raw two-level difference, not
//!   an extrapolation.
//! - Tracked per block: the dimer's throat meniscus on the seam, the gap
//!   bridge's neck, the distance between the two contact lines on bead 2.
//!   Outcome: `chimera` (both necks open, stationary within 2e-3 over the
//!   second half), `dimer` (gap neck drained), `bridges` (dimer meniscus
//!   within 2e-3 of bead 3: de-coalesced), `trimer` (the caps on bead 2
//!   overlap by a winding test, or the meniscus reached the gap neck),
//!   `touching` (stationary, necks open, contact lines on bead 2 nearer than
//!   5e-3 without crossing; morphology `other`), `other` (still moving).
//!
//! # Measured (theta0 = 5 deg, level 0, 2048 facets)
//!
//! At s12 = 0.1, V = 0.23 the level-0 flow is a chimera: E = -2.05534,
//! F12 = 3.4713, F13 = F23 = 5.0455, index 0 (lowest 11.67), contact lines on
//! bead 2 0.015 apart. It still creeps (over the last 30 blocks the meniscus
//! moved 5e-4 and E fell by 4.2e-4: energies good to about 1e-3). Its gap
//! bridge against the exact bridge at the same P: V -1.0%, F12 -0.4%.
//! Changing V from there: 0.20 de-coalesces into bridges (the neck closes onto
//! bead 3 within 8 blocks), 0.25 becomes a trimer (the contact lines on bead 2
//! cross). Earlier runs (before the start cap) at s12 = 0.05 and 0.15 found no
//! metastable chimera in the volumes tried (bridges, trimer, or index 1). The
//! window at s12 = 0.1 lies between about V = 0.20 and 0.25 (the paper: "a
//! small region").
//!
//! # Why it is not resolved
//!
//! | level | facets | E | P | F12 (vw) | F13 (vw) | contact lines on bead 2 | outcome | index (lowest) |
//! |---|---|---|---|---|---|---|---|---|
//! | 0 | 2048 | -2.055342 | -3.44045 | 3.47127 | 5.04550 | 0.015 apart | chimera | 0 (11.67) |
//! | 1 | 8192 | -2.061033 | -3.44616 | 3.47130 | 5.04927 | 2.4e-3 apart | touching | 0 (11.27) |
//!
//! At level 1 the two contact lines on bead 2 come to 2.4e-3. Evolver does not
//! see the other cap, so it cannot merge them, and `solve` reports morphology
//! `other`, `stable: false`. Newton with the dimer's mirror squeeze, tried by
//! hand on the same dumps, converges (index 0 at levels 0-2, lowest 11.93,
//! 11.59, 11.43) but from level 1 on the converged caps on bead 2 overlap
//! (winding test): the discrete equilibrium evolver finds is not a separated
//! chimera either, so the driver stays with the gradient flow. Newton with the
//! plain normal leaves the contact lines frozen; `hessian_normal off` is
//! indefinite (index 324) and diverges.
//!
//! Pressure control is refused: at the V = 0.23 run's P, the fixed-P flow gives
//! back V = 0.22937 after 150 blocks (not 0.23), F12 off by 1.2e-2, and
//! pressure-ensemble index 1; its replay and acceptance test are ignored with
//! that reason.
//!
//! `fe/chimera_V0.23_s12_0.1.{fe,cmd}` is the solve job (about 22 minutes of
//! wall time under load).
