//! The trimer (liquid filling the throat of three beads) in evolver
//! (`evolver::trimer`, `templates/trimer/`): how a scene is reached, the
//! models, the levels, the end of the branch, and what failed on the way.
//! Accuracy and the error rule are in [`super::accuracy`].
//!
//! # Models and start surface
//!
//! - Same formulation as the bridge (caps as line integrals with a pole per
//!   cap). Poles point from each centre to the throat centre (the incentre of
//!   the centres), so the mirror planes contain every centre and pole they cut
//!   and the closures are exact.
//! - Mirror z = 0 always, plus x = 0 when s13 = s23 (quarter model); half model
//!   otherwise; `--full` the whole surface. The half and full scripts groom 40
//!   more blocks and weed facets below 1e-5 (`w 1e-5`) before level 0's first
//!   Newton step: a sliver "ear" facet (area ~1e-6) on the z = 0 mirror made the
//!   Hessian singular and Newton's first step diverge. With that both converge
//!   to level 1: on the reference scene (forced half) the half model agrees
//!   with the quarter to 6.6e-4 on F12 and 5.6e-5 on F13, F13 = F23 to 6e-5
//!   (`acceptance_quarter_and_half_model_agree`); the full model (24k facets
//!   at level 1) to 4.0e-4 on F12, 1.0e-4 on F13, F13 = F23 to 3.5e-5
//!   (`acceptance_quarter_and_full_model_agree`, about 3 minutes). Ears that
//!   could form after a refinement are not weeded (none seen at level 1).
//! - The start surface is already a trimer: contact lines as "ellipses in
//!   angle" around each pole, Coons patches for the free surface, free vertices
//!   0.03 outside every bead; its volume, computed independently, matches
//!   evolver's line-integral volume to 4e-4 on a fine start mesh.
//!
//! # Continuation, the anchor and Newton steps
//!
//! The continuation starts at theta0 = 50 degrees (`THETA_START_DEG`) with the
//! start volume, two refinements, then 10 stages down to theta0 while moving
//! the volume to the target; each stage relaxes and checks free-vertex
//! clearance, contact lines and volume, and a failed check stops the run with
//! the stage table. One-sided guard constraints keep free vertices outside the
//! beads early on; they are removed before level 0.
//!
//! The continuation runs only at the **anchor** (`TRIMER_ANCHOR`: s12 = 0.1,
//! bead 3 touching, V = 0.2). Every other scene is reached from the anchor's
//! converged level-0 surface by Newton steps: first the volume (steps of at
//! most 0.005 and 2% of V), then the gaps (at most 0.0025 per step in any gap;
//! the mesh moves with the beads), then level 0 is converged again. Each step
//! grooms, runs Newton, squeezes, grooms, runs Newton and checks.
//!
//! Why not the direct continuation to the scene: it passes all its stage
//! checks but ends off equilibrium, and level 0's Newton then diverges. At
//! s12 = 0.1, V = 0.15 it ended at E = -1.5887, P = -7.55, where the
//! equilibrium reached by Newton steps is E = -1.6702, P = -6.90; level 0's
//! Hessian was indefinite from the first step (index 1, 4, 13, ..., 408) and
//! evolver aborted (ERROR 2552). Grooming first did not help, nor Newton at
//! every stage (at 50 degrees the relaxed start already has index 3). At
//! s12 = 0.15, V = 0.2 the continuation ended at E = -1.8016 against -1.8202
//! and level 0 blew up to E = 6e12.
//!
//! **Squeeze.** As V falls, the throat lamella thins and its receding
//! 5-degree contact lines sweep into the first row of free vertices (clearance
//! 7.5e-4 at V = 0.195 down to 5.9e-5 at 0.18: a 0.14 degree wedge). Newton
//! moves each vertex only along its special normal, so such a vertex cannot
//! slide away, lands inside the sphere, and the next Hessian is indefinite.
//! More vertex averaging, gradient steps, the surface normal as the Newton
//! direction and a full 3-dof `hessian_seek` (index 258-268) all failed.
//! `squeeze()` merges every free vertex within 3e-4 of a bead into its nearest
//! contact-line neighbour on that bead (the contact vertex survives; 0-9
//! merges per step, 1536 facets at V = 0.2 become 1378 at V = 0.12). With it,
//! steps of 0.005 reach V = 0.12 and steps of 2% of V reach the burst. The
//! squeeze runs only in the level-0 steps (3e-4 is a level-0 figure); the
//! energy route's Newton moves do not squeeze.
//!
//! Step sizes, measured: steps of 0.01 in V failed at the first Newton step
//! from V = 0.2, steps of 0.005 below V = 0.12, steps of 0.01 in s12 at
//! s12 = 0.14; the sizes above passed. A level whose numbers are finite but
//! absurd (|E| > 1e3, or V off target by 1e-3) is a blow-up error.
//!
//! **Pressure control** goes the same way: continuation and level 0 at the
//! anchor's volume, the gap steps, then Newton volume steps as a secant in P
//! until P is within 1e-4 of the target, then the body is switched to fixed
//! pressure and level 0 relaxes there. At s12 = 0.1, P = -6.90927 (the
//! V = 0.15 run's pressure; 17 steps, 85 s wall): V = 0.149978 back, F12
//! 3.57432 (volume run 3.57260, within both claims), F13 6.10568 (6.10584),
//! stable at fixed P. A pressure outside the branch's range fails after 80
//! steps as not converged; it is not recognised as such. Refined levels under
//! pressure control groom before Newton (Newton first met an indefinite
//! Hessian, index 166, at level 1).
//!
//! # Scenes reached from the anchor
//!
//! `trimer solve --gaps S,0,0 --volume V --max-refinements 1` (quarter model,
//! theta0 = 5 deg, levels 0-1, extrapolated virtual-work forces; wall times on
//! the shared machine):
//!
//! | s12 | V | steps | F12 | F13 | P | E | d | h | lowest eigenvalue (fixed V) | claimed | wall |
//! |---|---|---|---|---|---|---|---|---|---|---|---|
//! | 0.1 | 0.2 | (anchor) | 3.90173 | 6.02885 | -5.8126 | -1.99567 | 0.952 | 0.361 | 26.46 | 7.2e-4 | 14 s |
//! | 0.1 | 0.25 | 12 in V | 4.07611 | 5.89598 | -4.9265 | -2.26444 | 0.985 | 0.480 | 25.32 | 5.3e-4 | 99 s |
//! | 0.1 | 0.15 | 15 in V | 3.57260 | 6.10584 | -6.9093 | -1.67918 | 0.915 | 0.214 | 26.68 | 4.9e-4 | 138 s |
//! | 0.1 | 0.12 | 26 in V | 3.26010 | 6.09782 | -7.6462 | -1.46097 | | | 25.50 | | 138 s |
//! | 0 | 0.2 | 40 in s12 | 5.96098 | 5.96145 | -5.8884 | -2.49188 | 1.118 | 0.459 | 32.44 | 6.6e-4 | 228 s |
//! | 0.05 | 0.2 | 20 in s12 | 4.96821 | 6.01395 | -5.9561 | -2.21836 | 1.042 | 0.402 | 30.49 | 6.0e-4 | 151 s |
//! | 0.15 | 0.2 | 20 in s12 | 2.76379 | 6.00737 | -5.4700 | -1.82974 | 0.827 | 0.335 | 16.66 | 4.1e-4 | 171 s |
//! | 0.2 | 0.25 | 12 in V, 40 in s12 | 1.99366 | 5.83543 | -4.2943 | -1.95469 | 0.700 | | 5.33 | 3.1e-4 | 346 s |
//!
//! At s12 = 0 the three pairs are equivalent and F12 = F13 to 8e-5 although the
//! quarter model reassembles them differently. F12 falls steeply with the gap
//! and F13 stays near 6 (2 pi cos 5 deg = 6.26), as in the paper; the lowest
//! eigenvalue falls towards the snap-in/cusp region (s12 = 0.2).
//!
//! **V = 0.12, s12 = 0.1: a saddle redone.** Level 1 converged Newton first to
//! a saddle (index 1, lowest -45.77). When the probe says unstable and the
//! level was converged Newton first, the driver redoes the level from the
//! previous dump grooming first (`regroom_unstable`, job `three_L{k}_groomed`)
//! and reports the minimum there (lowest 25.50, E lower by 8.3e-6; the numbers
//! in the table); the levels JSON records the Newton-first lowest eigenvalue
//! and why. A failed redo keeps the Newton-first level and verdict.
//!
//! # The end of the branch: the burst
//!
//! A step that crosses a mirror plane (a free vertex on the wrong side) stops
//! the run with `TRIMER burst`: for z = 0 this is the throat lamella closing,
//! h -> 0, the paper's burst, and the result is a typed no-solution error
//! carrying the volumes that bracket it, never a number. Along V at
//! s12 = 0.1 the lamella thickness h (level 0) goes 0.349 (V = 0.195), 0.292
//! (0.175), 0.214 (0.15), 0.107 (0.12), 0.048 (0.105), 0.0057 (0.095): the
//! menisci meet near V = 0.094, P = -8.3 (the driver's crossing was bracketed
//! between 0.09412 and 0.09224 in the sweep, between 0.0947 and 0.0928 in a
//! direct solve with its own steps). The paper: for s12 below about 0.125
//! trimers end by a burst as h -> 0, its kink point at V = 0.09, s12 = 0.125,
//! P about -8 to -8.5. d stays 0.87 (no de-coalescence) and the lowest
//! eigenvalue stays above 23: the quarter model's symmetric modes do not see
//! the burst, which is a topological end. The driver checks mirror crossings
//! only in its level-0 Newton steps (no refined level was found below z = 0).
//!
//! # Levels
//!
//! - The first job runs the continuation (at the anchor), the steps and level
//!   0; every refined level is its own job from the previous dump
//!   (`continue_level`, job `three_L{k}`), so `--tol` can stop refinement.
//!   `solve` runs levels 0-1, then further levels up to
//!   min(`--max-refinements`, 3) while `error_estimate > --tol`.
//! - A level converges by cycles of grooming and Newton (per-vertex special
//!   normal pointing away from the triangle of centres) until the confirming
//!   pass changes E by less than max(1e-9 |E|, 1e-2 |E - E_prev|). Level 0 runs
//!   one cycle only: it creeps tangentially (E falls about 1.5e-4 and the
//!   virtual-work F12 rises about 1e-3 per cycle) and never met the bar in 5
//!   cycles; it only feeds the extrapolation, and is reported with that issue.
//! - Refined levels start with Newton (`converge_refined`; faster than two
//!   grooming blocks first, same bar). When that job fails (evolver ERROR 2552,
//!   seen on several paths) the level is redone from the same dump grooming
//!   first (`levels[k].groomed_first`). An abort in the Newton steps from the
//!   anchor is not retried groomed: grooming before level 0 does not touch
//!   them, and the retry repeated the whole path to the same step.
//! - Descriptors: d (where the interface crosses the seam line, as distance to
//!   bead 3's surface), h (twice the lowest free-vertex height above the
//!   triangle of centres), and trimer/dimer from where the seam crossing lies.
//! - Forces per level by two routes from the same dump: virtual work (the exact
//!   derivative of the discrete energy under a rigid move of a bead with its
//!   contact vertices; about 4x per level: the reported forces) and the
//!   contact line (line plus pressure force, reassembled over the mirrors;
//!   2.2-3x per level: in the details).
//! - Energy route (`--check-energy`): dE/ds12 with bead 3 kept touching and
//!   dE/dy3, from shifted meshes re-converged by Newton; guards removed, step
//!   halved per level (`ThreeSettings::energy_step`: 1e-3 at level 2 met an
//!   indefinite Hessian).
//! - Path dependence: levels depend on the relaxation path by more than their
//!   convergence bar (level-2 F12 3.90098 on an old path with three level-0
//!   cycles and grooming first, 3.90009 on the current one); the level 0-2
//!   extrapolations agree (3.90271 both) and the claims cover it.
//!
//! # What did not work
//!
//! - Continuation on 384 facets (one refinement less): passes its checks in
//!   1.7 s instead of 5.6 s, but Newton at level 0 diverges (E to 8e8) and
//!   level 1 aborts with Newton or grooming first.
//! - Stages 1-8 on 384 facets and 9-11 on 1536
//!   (`ThreeSettings::refine_before_stage`, default None): level 0 at 3.7 s,
//!   but level 1 costs 11 s and leaves a free vertex 1.3e-4 inside a bead.
//! - Three grooming blocks per stage instead of five: the reference reaches
//!   level 1 at 8.5 s CPU, but V = 0.25, s12 = 0.15 then aborts in level 0's
//!   Newton: the default stays at five.
//! - s12 = 0.15, V = 0.12 (near the paper's snap-in line, which at V = 0.12
//!   lies at about s12 = 0.14) fails in the gap step to s12 = 0.135 (Hessian
//!   index 341, ERROR 2552) and again grooming first: a typed error naming the
//!   last step. Whether that is the snap-in is not established; a fixed path
//!   (volume first, then gaps) can cross an instability lying between the
//!   anchor and a stable scene, and no other path is searched.
//!
//! # By hand
//!
//! `fe/trimer_V0.2_s12_0.1.{fe,cmd}` is the reference job:
//! `cd fe && evolver -x -f trimer_V0.2_s12_0.1.cmd trimer_V0.2_s12_0.1.fe`.
//! `TRIMER_WRITE_FE=1 cargo test --release --test fe_sync` regenerates it; the
//! test checks it is in sync with the generator.
