//! How the tests check the physics. The default suite (`cargo test --release`,
//! what `.ci/run` runs) holds the unit tests, the integration tests under
//! `tests/`, and a few small real evolver runs; the drivers are otherwise
//! exercised by replaying recorded runs from `tests/data/`. Long physics runs
//! (acceptance matrices, refined trimer levels, real sweeps) are `#[ignore]`d.
//! Speed is measured by `trimer bench`, never by timed tests.
//!
//! - **Exact limits.** Catenoid at P = 0 and the theta0 = 90 sphere to 1e-10;
//!   at s = 0, F -> 2 pi cos(theta0) as V -> 0 (extrapolated from V = 1e-6 ...
//!   1e-8 to 2e-4); a circle's contact-line force converges at second order to
//!   the exact value; the pressure part equals the exact polygon vector area;
//!   a free drop on a real evolver sphere exerts no net force; any cut through
//!   a free drop transmits no force.
//! - **Independent routes.** Neck against contact-line force (1e-12); an
//!   independent arc-length shot reproduces filling angle, volume and area;
//!   F12 = dE/ds at fixed V (1e-6) and P = dE/dV by central differences; the
//!   mean curvature of the sampled profile equals P (1e-5); evolver's start
//!   volume and energy against a Rust computation of the same surface;
//!   contact-line against energy-route forces in evolver; the trimer reached by
//!   Newton volume steps against the direct continuation (V = 0.195, default
//!   suite); pressure control from the anchor gives back the volume run's V and
//!   forces (ignored); at s12 = 0 F12 = F13 from differently reassembled pairs
//!   (ignored); 1/8 against full model; evolver's three-bridge volumes and
//!   forces against the exact engine; the three-bridge solver against the
//!   single-bridge solver at the common pressure; sweep events against
//!   `axisym::rupture` and the three-bridge solve.
//! - **Refinement convergence.** Contact-line and neck routes on real evolver
//!   dumps converge to the exact F12 from below; the per-level ratios of the
//!   trimer lie in the bounds its claim assumes.
//! - **Evolver against exact.** A touching-beads bridge to level 3 matches the
//!   exact engine within its own claimed error (default suite, real evolver);
//!   the acceptance matrices in both controls require F12 and P within 1e-3
//!   with honest claims (ignored); the stability index against the exact
//!   prediction, and the fixed-P index flip at the exact pressure fold.
//! - **Failure handling.** Missing evolver, non-zero exit, death by signal, an
//!   error message with exit 0, a script error, a missing output file and
//!   garbage output are typed errors quoting the log tail, never numbers; a
//!   hanging evolver is killed at `--timeout`. Doctored replays: a relaxation
//!   cap or a Hessian index means `converged: false`; volume drift or a vertex
//!   inside a bead is an error; a trimer level with absurd finite numbers is a
//!   blow-up error. The trimer's burst is a typed no-solution error naming the
//!   bracketing volumes. Truncated, garbage and randomly corrupted dumps are
//!   parse errors and never panic. Bad input is refused before anything runs,
//!   naming the field. Sweeps: bad specs fail before any point; crashes after
//!   every k-th solver call, truncation in the middle of every line, and a real
//!   SIGKILL of a running `trimer sweep` all resume to a byte-identical file.
