//! Sweeps (`trimer sweep`, module `sweep`): what a row and an event mean, the
//! decay kinds, warm starts, and the measured trimer branch. The file format,
//! the resume guarantee and the `SweepSolver` interface are in the `sweep`
//! module docs.
//!
//! # Semantics
//!
//! A sweep walks the N + 1 grid values, each point started from the previous
//! converged one. Where the morphology stops being a stable solution it records
//! a decay event, locates it by bisection to `--bisect-tol` (default 1e-6
//! |B - A|, each step warm-started from the stable side) and ends that
//! direction; `both` walks back from the last stable point (hysteresis). A gap
//! sweep needs a fixed `--volume` or `--pressure`; a three-bead gap sweep moves
//! the gap picked by `--pair`. Rows carry no wall times, so the same sweep gives
//! the same bytes, also after a crash and resume (tested by crashes after every
//! k-th solver call, truncation in every line, and a real SIGKILL).
//!
//! Decay kinds: `rupture` (no solution: past the rupture gap, below the
//! minimum volume or the pressure fold), `coalescence` (unstable with a contact
//! margin <= 0), `volume_exchange` (other unstable verdict, or sucked up),
//! `snap_in`, `pop_out`, `burst`, `de_coalescence`, `morphology_changed`
//! (evolver), and `solver_failed` (a point that failed numerically warm and
//! cold: never a physical decay). A solver that names the new morphology and
//! supports it lets the leg continue on it.
//!
//! Exact-engine events against independent checks (theta0 = 5 deg unless noted):
//!
//! | sweep | event | located at | independent check |
//! |---|---|---|---|
//! | gap, V = 0.05 | rupture | s = 0.388160 | `axisym::rupture` inside the bracket (1e-7) |
//! | gap, V = 0.01, 20 deg | rupture | s = 0.2496519 | `axisym::rupture`: 0.24965191 |
//! | pressure down, s = 0.2 | pressure fold | P = -2.50640292 | dP/dV there < 1e-2 of its value at P = 0.5 |
//! | volume down, gaps (0.05, 0, 0) | volume_exchange | V = 0.0125960 | three-bridge solve stable just above, sucked up just below |
//! | volume up, gaps (0, 0, 0) | coalescence | V = 0.187627 | all filling angles 30 +- 1e-4 deg |
//!
//! Backward sweeps and the way back of `both` reproduce the forward points to
//! 1e-9.
//!
//! # Evolver: two-bead bridge (`sweep::evolver`)
//!
//! Each point restarts from the previous point's level-k dump,
//! k = max(1, finest - 3), so the estimator sees the same four levels as after
//! a cold start. A failed warm start is retried cold; a cold failure too is a
//! `rupture`; a neck below 0.01 is `morphology_changed`. Measured (V = 0.05):
//!
//! | sweep | per point, warm | per point, cold | F12 against exact |
//! |---|---|---|---|
//! | gap 0.1 -> 0.3, 2 steps, tol 1e-3 | 12.4 s | 13.7 s | warm 4.5e-5, 4.7e-5; cold 8.6e-5, 6.2e-5 |
//! | gap 0 -> 0.3, 3 steps, tol 1e-2 | 3.7, 5.3 s (s = 0 -> 0.1 fails warm, cold retry) | 4.9 s | warm 5.9e-3, 6.1e-3 (claimed 7.5e-3, 7.3e-3) |
//! | pressure -4.3 -> -5.3 at s = 0.1, tol 1e-2 | 1.8 s | 2.2 s | |
//!
//! So warm starts save about 10% per point at the default tolerance (the time
//! is in the finest level) and nothing at tol 1e-2. A rupture gap sweep
//! 0.3 -> 0.5 (tol 1e-2) brackets \[0.38125, 0.3875\] against the exact 0.38816:
//! evolver fails at level 0-1 just before the exact fold. Warm starts of
//! `--full` and of the pressure volume-secant route are untested (those points
//! start cold); large steps from touching beads and volume steps of about -40%
//! fail warm and fall back to cold.
//!
//! # Evolver: trimer (`sweep::trimer`)
//!
//! Each point after the first restarts from the previous point's level-0 dump
//! with the driver's own Newton volume and bead steps (see [`super::trimer`]),
//! converges level 0 as the cold path does, then refines the same way, so
//! warm and cold points have the same levels and estimate. A numerically failed
//! warm start is redone with each volume step split in four, then cold. A
//! burst is the driver's (a step's surface crossed its z = 0 mirror image) or a
//! converged level-1 surface with h < 0.02 (`H_BURST`); d < 0.01 is
//! `de_coalescence`, a dimer surface `snap_in`.
//!
//! Warm = cold: at V = 0.195 the two give the same surface (F12 to 1e-13);
//! 0.2 -> 0.195 -> 0.19 in two warm jobs gives F12 3.852754 against cold
//! 3.852984 (6e-5), inside the claims. A gap sweep s12 0.1 -> 0.12 at V = 0.2
//! gives F12 3.46373 warm.
//!
//! The branch at s12 = 0.1 (`real_trimer_volume_sweep_finds_the_end_of_the_branch`,
//! ignored: V from 0.2 to 0.08 in 12 steps, levels 0-1, about 9 minutes):
//!
//! | V | F12 | F13 | d | h | P | lowest eigenvalue | claimed |
//! |---|---|---|---|---|---|---|---|
//! | 0.200 | 3.90173 | 6.02885 | 0.9523 | 0.3613 | -5.8126 | 26.46 | 7.2e-4 |
//! | 0.180 | 3.79486 | 6.06929 | 0.9383 | 0.3060 | -6.2285 | 26.82 | 5.8e-4 |
//! | 0.160 | 3.65559 | 6.09765 | 0.9233 | 0.2457 | -6.6752 | 26.82 | 5.0e-4 |
//! | 0.140 | 3.47952 | 6.10913 | 0.9073 | 0.1797 | -7.1503 | 26.39 | 4.7e-4 |
//! | 0.120 | 3.25788 | 6.09775 | 0.8904 | 0.1068 | -7.6480 | 25.69 | 4.3e-4 |
//! | 0.100 | 2.99046 | 6.05752 | 0.8727 | 0.0271 | -8.1481 | 23.93 | 5.1e-4 |
//! | 0.0975 | burst: level-1 h = 0.0164 < 0.02 | | 0.8705 | 0.0164 | | | |
//!
//! The event is `burst`, bisected to (0.1, 0.0975) where h crosses 0.02; h
//! falls about linearly, so h -> 0 near V = 0.094, where the driver's steps see
//! the lamella cross its mirror image (between 0.09412 and 0.09224). The sweep
//! locates the burst at the h = 0.02 threshold, about 0.004 in V above that
//! crossing. Gap sweeps have been run for one step; trimer pressure sweeps are
//! not offered; dimer, chimera and three-bridge evolver sweeps are refused
//! before anything runs.
