//! How each engine estimates its error, and what was measured: accuracy against
//! exact answers and speed, with the numbers that justify the defaults.
//!
//! All times were measured on the development machine: 2 cores shared by
//! several developers running builds, tests and evolver at once, so absolute
//! times vary 2-5x between runs; compare ratios within one `trimer bench` run.
//! Evolver 2.70a (Debian, double precision), theta0 = 5 deg unless noted.
//!
//! # Error estimators
//!
//! Every level-by-level solver (evolver bridge, three bridges, trimer, dimer,
//! chimera; the Rust minimizer) runs through the one refinement executor,
//! `trimer::refine`, whose module doc states the one rule: the error left
//! after the finest level is its last change d times a factor S in
//! \[1/(hi - 1), 1/(lo - 1)\] when every later per-level ratio lies in
//! \[lo, hi\]. With three or more levels whose ratio r lies in \[1.8, 9\]
//! the value is Richardson's (S = 1/(r - 1)) and the bracket r -+ sigma,
//! sigma growing with how much the ratio itself moved over the last levels
//! (or its distance from the nominal 4 with three), with a floor for mesh
//! noise; the constants are fitted per engine on `trimer bench calibrate`'s
//! matrix (`refine::RatioSpread`). With two levels, a bracket measured for
//! the morphology (the trimer's virtual-work forces: \[3, 6\], measured
//! 3.68-4.01 over levels 0-2 on four scenes with V in \[0.2, 0.25\], s12 in
//! \[0.05, 0.15\], on one path: continuation, one level-0 cycle at 1536
//! facets; changing the path invalidates it until re-measured) gives the
//! interval's centre and half-width; otherwise the finest value with its
//! last change as the
//! error. `error_estimate` is relative to each force for the bridges and the
//! Rust minimizer, and to the largest force for the three-bead morphologies.
//! JSON `F12_method` names the branch of the rule, and
//! `convergence_ratio_in_bounds` says whether a scene's own measured ratio
//! lies in the assumed bracket.
//!
//! # Exact engine (`trimer bench axisym`)
//!
//! | quantity | value |
//! |---|---|
//! | reference bridge s = 0, V = 0.05 | F12 = 5.1464459 |
//! | neck against contact-line force | < 1e-12; volume on target to 1e-12 |
//! | one stable bridge | 0.1-1 ms (4-6 profile integrations); near rupture a few ms |
//! | one unstable-branch bridge | 2-40 ms |
//! | rupture gap | 0.1-0.6 s (up to 5 s at theta0 = 80 deg) |
//! | 10,000-bridge look-up table | 2-9 s |
//!
//! # Closed forms (`trimer bench closed-form`, V = 1e-4 ... 0.1, theta0 = 0 ... 40 deg)
//!
//! - Full Willett fit: within about 2% at contact, 1% at s*/2 (s* the exact
//!   rupture gap), up to about 10% near rupture at tiny volumes.
//! - Simplified Willett and Rabinovich: 2 pi cos(theta0) at contact for every
//!   V, which the exact force reaches only as V -> 0: +3.7% at V = 1e-4,
//!   theta0 = 0, up to +27% at V = 0.1 (+45% at 40 deg); 10-15% low at s*/2
//!   for small theta0, about 30% low at 40 deg.
//! - Lian's and Willett's rupture distances: within about 4% for theta0 <= 20
//!   deg; Lian's 5-7% short at 40 deg and V >= 0.05.
//!
//! # Evolver two-bead bridge (`trimer bench bridge`, 1/8 model, level 4 = 3072 facets)
//!
//! | scene | time | F12 error, raw level 4 | F12 error, reported | claimed |
//! |---|---|---|---|---|
//! | s = 0, V = 0.05 | 3.8 s | 1.6e-3 | 1.0e-6 | 6.8e-4 |
//! | s = 0.1, V = 0.05 | 4.6 s | 1.8e-3 | 3.1e-5 | 7.6e-4 |
//! | s = 0.05, V = 0.01 | 4.2 s | 1.5e-3 | 1.6e-5 | 8.8e-4 |
//!
//! The whole surface without symmetry or extrapolation reaches 2.7e-4 at 32k
//! facets in 54 s. The acceptance matrix (s = 0, 0.05, 0.1; V = 0.01, 0.05,
//! 0.1; `--tol 1e-3`) passes with F12 errors 1e-6 ... 1.2e-4 and P errors
//! 1e-5 ... 1e-4; 8 of 9 scenes stop at level 4, the touching-beads V = 0.01
//! bridge needs level 6 (about 150 s). Pressure control at the exact
//! pressures: F12 errors 1e-5 ... 1.4e-4, levels 4-6. The 1/8 and full models
//! agree at level 3 to 5e-4 and their extrapolations within the claims; the
//! full surface costs 8x the facets and about 10x the time.
//!
//! # Evolver trimer (`trimer bench trimer`; reference V = 0.2, s12 = 0.1, quarter model)
//!
//! Evolver's CPU clock, continuation included:
//!
//! | level | facets | CPU s (cum.) | contact line F12 / F13 error | virtual work F12 / F13 error | extrapolated F12 | extrapolated F13 | claimed |
//! |---|---|---|---|---|---|---|---|
//! | 0 | 1536 | 7.0 | 2.6e-2 / 2.9e-2 | 9.1e-3 / 5.2e-3 | | | |
//! | 1 | 6144 | 12.2 | 8.4e-3 / 1.1e-2 | 2.4e-3 / 1.3e-3 | 3.901731 | 6.028851 | 7.2e-4 |
//! | 2 | 24576 | 34.4 | 2.7e-3 / 4.2e-3 | 6.0e-4 / 3.3e-4 | 3.902709 | 6.028922 | 1.6e-4 |
//! | 3 | 98304 | 126.4 | 7.8e-4 / 1.4e-3 | 1.5e-4 / 8.4e-5 | 3.902434 | 6.028935 | 4.6e-5 |
//!
//! Errors relative to the level 0-3 extrapolation (F12 = 3.902434 +- 2.8e-4,
//! F13 = 6.028935 +- 1.3e-5; measured ratios 4.01, 3.95). E converges at
//! second order (3.8x per level), the virtual-work forces about 4x, the
//! contact-line forces only 2.2-3x. The actual error of the two-level values
//! is 1.8e-4 (claim 7.2e-4); on V = 0.25, s12 = 0.15 and V = 0.2, s12 = 0.05
//! it is 5e-5 and 2.1e-4 against claims of 6.8e-4 and 8.7e-4: the two-level
//! claim is 3-5x conservative. Hence the defaults: `--tol 1e-3` stops after
//! level 1 (about 12 s CPU); 1e-4 is reached in actual error at level 2
//! (7e-5 at 34 s) but claimed only at level 3 (a two-level-style claim of
//! 1e-4 at level 2 would need the ratio bounded to about \[3.5, 4.6\], too
//! close to the lowest measured ratio). Levels 0-1 extrapolated (12 s) are as
//! good as raw level 3 (126 s).
//!
//! Three routes over levels 0-3 (`acceptance_reference_trimer_forces_agree_with_energy_route`,
//! ignored, 9 min):
//!
//! | route | F12 | F3y = -dE/dy3 | ratio F12 / F3y |
//! |---|---|---|---|
//! | energy route | 3.902461 +- 2.0e-4 | 10.263014 +- 1.2e-3 | 3.34 / 2.63 |
//! | virtual work | 3.902434 +- 2.8e-4 | 10.262497 +- 6.1e-5 | 4.01 / 4.28 |
//! | contact line | 3.902980 +- 2.5e-3 | 10.267218 +- 7.7e-3 | 3.05 / 2.55 |
//!
//! Virtual work against the energy route: 6.9e-6 (F12) and 5.0e-5 (y3). Net
//! force on the three beads at 25k facets: 4.9e-3 from the contact line,
//! 1.4e-4 from the virtual work. Why the contact line converges slowly at the
//! touching contacts is not established: the meniscus wedge at the contact
//! point is not resolved (the free surface stays 0.388 from the 23 contact
//! point at every level), but the smallest clearances lie elsewhere, at bead
//! 2's contact line on top of the throat.
//!
//! # Other engines
//!
//! Three separate bridges: [`super::three_bridges`]. Dimer and chimera:
//! [`super::dimer`], [`super::chimera`]. Rust minimizer: [`super::bridge`]
//! (F12 to about 1e-6 in 1-4 s; `trimer bench minimizer` compares it with
//! evolver level by level: the Rust engine 1.3-1.9 s wall for levels 0-3,
//! the evolver driver 2.3-2.6 s CPU).
