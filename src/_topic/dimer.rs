//! The dimer at s12 = 0 (two bridges coalesced at the contacts 13 and 23, the
//! throat empty) in evolver (`evolver::dimer`): its stability window by
//! gradient flow, and the Newton-converged dimer `trimer solve --morphology
//! dimer` reports. Three touching beads, theta0 = 5 deg, volume control,
//! quarter model.
//!
//! # The window, by gradient flow
//!
//! Continuation from 20 degrees (`DIMER_THETA_START_DEG`; from 50 the throat
//! meniscus runs into the throat), then blocks of `g`/`u`/`V` at fixed V while
//! the seam position, E, P and guard contacts are recorded; then the guards are
//! released and the state is probed. Outcome: `SnapIn` (seam past the line of
//! centres of beads 1, 2), `PopOut` (seam within 2e-3 of bead 3: the neck
//! closed), `Stationary` (seam moves less than 2e-3 over the second half) or
//! `Moving`. Level 0, 1536 facets (`dimer_window_replay`):
//!
//! | V | blocks | outcome | E | P | Hessian index (lowest) |
//! |---|---|---|---|---|---|
//! | 0.10 | 5 | pop-out | -1.42983 | -4.95 | 3: not an equilibrium |
//! | 0.13 | 50 | stationary | -1.56655 | -4.137 | 0 (17.93) |
//! | 0.17 | 5 | snap-in | -2.2667 (falling) | -6.55 | 9: not an equilibrium |
//!
//! By hand V = 0.115 pops out and V = 0.15 moves towards snap-in, so the window
//! edges lie in (0.115, 0.13) and (0.13, 0.15); the paper gives about 0.115 and
//! 0.15.
//!
//! # Newton-converged levels
//!
//! `solve` runs one job: the continuation and the level-0 flow (50 blocks;
//! outcome and flow probe in `details.flow`), then Newton levels 0, 1, 2
//! (`DIMER_MAX_LEVEL`, capped by `--max-refinements`): level 0 from the flow
//! state, level k > 0 after `r` and `relax(6)` (`DIMER_REFINE_RELAX`: Newton
//! straight after `r` diverges, E to 1e25; after six relaxation blocks it
//! converges in 5 steps). Each level: `newton_sq()` and confirming cycles with
//! the trimer's bar (one cycle at level 0, up to 3 above), dump, probe.
//!
//! The neck's receding contact line on bead 3 lies in the mirror x = 0, so the
//! trimer's squeeze is not enough: `squeeze_m()` merges every free vertex
//! within 3e-4 of a bead, or inside it, into its nearest contact-line neighbour
//! on that bead lying on every mirror the free vertex lies on (a mirror vertex
//! merges only along its mirror; a seam vertex on both mirrors never merges);
//! `squeeze_all()` repeats it until nothing merges, and `newton_sq()` runs it
//! after every Newton step (a step that merged does not count as converged; at
//! most 20 steps). A single pass was not enough: at level 1 it left a mirror
//! vertex 2.7e-4 inside and the next step diverged (E to 1e4).
//!
//! The default run, levels 0-2 (session 8; 427 s wall on a loaded machine,
//! about 265 s CPU; the ignored `acceptance_dimer_solve_newton_levels`):
//!
//! | level | facets | merges | E | P | F12 (vw) | F13 = F23 (vw) | F13 contact | confirm dE | index (lowest) |
//! |---|---|---|---|---|---|---|---|---|---|
//! | flow | 1536 | - | -1.566552 | -4.1368 | 0.03385 | 5.101953 | 5.0320 | - | 0 (17.93) |
//! | 0 | 1530 | 4 | -1.566590 | -4.1406 | 0.03233 | 5.103228 | 5.0492 | 1.6e-5 (bar not met) | 0 (18.61) |
//! | 1 | 6110 | 6 | -1.570547 | -4.1440 | 0.02954 | 5.108112 | 5.0899 | 5.0e-7 | 0 (18.12) |
//! | 2 | 24405 | 19 | -1.571541 | -4.1446 | 0.02852 | 5.108896 | 5.1038 | 3.8e-8 | 0 (17.96) |
//!
//! - Reported: F13 = F23 = 5.10905 +- 6.9e-4, F12 = 0.02795 +- 6.6e-4,
//!   `error_estimate` 1.36e-4; E extrapolated -1.571874 +- 7.6e-6
//!   (`energy` is level 2's). The contact-line route extrapolated gives F13
//!   5.1111 +- 0.013, 2.0e-3 from the virtual work.
//! - The claim rests on the trimer's three-level rule with the ratios measured
//!   here (F13 6.23, F12 2.75, E 3.98); the F13 and F12 ratios lie outside the
//!   trimer's bounds \[3, 6\] (`convergence_ratio_in_bounds: false`), and the
//!   change from the two-level estimate dominates the claim. Grooming creep
//!   (more cycles on the recorded dumps: F13 moves by 1e-4 to 2e-4 per level)
//!   moves the extrapolated F13 to 5.10902, well inside the claim.
//! - The replay's recording (`tests/data/three/dimer_solve_V0.13`) is the
//!   same solve stopped at level 1 (`--max-refinements 1`, session 9; its
//!   flow and level 0-1 dumps byte-identical to the run above; level 2's
//!   dump alone was 1.4 MB): F13 = 5.10982 +- 7.3e-4 on the assumed ratio
//!   bracket (ratio not measured), 7.7e-4 from the three-level F13, within
//!   the two claims; F12 0.02856 +- 4.2e-4; contact-line F13 5.1069 +-
//!   0.017; `error_estimate` 8.2e-3 (F12's bar over its floor).
//! - Not a pop-out: the neck's contact line settles with refinement (z 0.2289,
//!   0.2210, 0.2177) and d stays 0.027-0.028.
//! - The flow state's forces are off by more than a flow-based claim would
//!   say: level-1 flow F13 5.10457 against Newton 5.10811.
//! - Energy: two separate bridges of V = 0.065 each (exact engine) have
//!   E = -1.571327; the dimer's extrapolated -1.571874 +- 8e-6 is lower by
//!   5.5e-4. (The level-0 flow energy alone could not decide this.)
//!
//! # Where Newton fails
//!
//! - V = 0.145: the flow snaps in (seam to y = -2.2, flow index 2) and Newton
//!   diverges at level 0: `converged: false`, morphology `other`.
//! - V = 0.12: the flow ends with the seam 3.1e-3 from bead 3, held by a guard;
//!   Newton's first step puts the seam vertex (on both mirrors, never merged)
//!   1.0e-3 inside bead 3, i.e. the neck closes, and the steps diverge (E to
//!   1e11): `converged: false`. A failure of the method at a nearly closed
//!   neck, not a proof that no dimer exists there.
//! - V = 0.125 (session 9's diagram run): the flow settles (seam drift 1e-3
//!   over the second half, d 0.013, flow probe index 0, lowest eigenvalue
//!   7.4), then the squeeze merges 520 vertices at the nearly closed neck
//!   in Newton's level 0, which diverges (E to 3e13): `converged: false`,
//!   `state: not_converged`.
//! - V = 0.1325-0.14: the flow still creeps after 50 blocks (seam 2.2-2.5e-3
//!   over the second half; a 200-block flow at 0.14 plateaus by block 60,
//!   1.4e-3 short of Newton's seam), Newton converges at levels 0 and 1 in
//!   4-5 steps and the probe is stable (lowest eigenvalue 15.7, 13.5, 9.0):
//!   converged dimers (`dimer_outcome: Moving`, `state: dimer`). The flow
//!   only prepares Newton's start: Newton after 5 blocks diverges (E 1e14).
//! - An evolver error inside Newton fails the whole job (no fallback to the
//!   flow state); a Newton that misses its tolerance ends the job and `solve`
//!   reports the completed levels with `converged: false`. The default
//!   `--timeout` (600 s) leaves little margin on a loaded machine.
//!
//! `fe/dimer_V0.13_s12_0.{fe,cmd}` is the solve job for running by hand.
