//! What makes Surface Evolver converge in this project, what did not work, and
//! how to look at a run by hand. Morphology-specific findings are in
//! [`super::trimer`], [`super::dimer`], [`super::chimera`].
//!
//! # What works
//!
//! - **Formulation without constants**: caps as pole-based line integrals, no
//!   volconst and no energy constant, so evolver's volume and energy are the
//!   true ones of the modelled part (see [`super::bridge`]). Mirror planes
//!   through every centre and pole they cut close the caps exactly.
//! - **A special normal for Newton** (`hessian_special_normal_vector`): radial
//!   from the bead axis for bridges, away from the triangle of centres for the
//!   trimer, radial from the nearest line of centres for three bridges. The
//!   default normal freezes a 5-degree contact line; `hessian_normal off` is
//!   indefinite.
//! - **Grooming then Newton, with a confirming pass**: cycles of `g`, `u`, `V`
//!   and Newton until the confirming pass changes E by less than a bar relative
//!   to |E| and to the last level's change. A level that never meets its bar
//!   (the trimer's level 0, which creeps tangentially) is run one cycle and
//!   reported with that issue.
//! - **Newton first on refined levels, grooming first as the retry**: faster
//!   when it works; evolver ERROR 2552 (Hessian setup) is common enough that
//!   the retry is automatic. An unstable Newton-first level is also redone
//!   grooming first (a saddle at V = 0.12, see [`super::trimer`]).
//! - **Merging squeezed vertices** (`squeeze`, and the mirror-aware
//!   `squeeze_m` for the dimer): a receding small-angle contact line sweeps
//!   into the first row of free vertices, which Newton cannot move sideways.
//! - **Weeding slivers** (`w 1e-5`) and extra grooming before the first Newton
//!   in the half and full trimer models: an "ear" facet on a mirror made the
//!   Hessian singular.
//! - **Newton steps instead of long continuations**: a continuation can pass
//!   every check and still end off equilibrium; small Newton steps from a
//!   converged state stay on the branch.
//! - **Typed stops in the script**: a script that stops on purpose prints
//!   `TRIMER fail` or `TRIMER burst` and is read for its reason, not taken for
//!   a crash.
//!
//! # What did not work
//!
//! - `hessian_normal off`: indefinite Hessians, spurious negative eigenvalues
//!   (1098 on the converged quarter trimer; index 324 on the chimera).
//! - Newton straight after `r` (refinement): diverges on the dimer (E to 1e25);
//!   six relaxation blocks first fix it.
//! - Full 3-dof `hessian_seek`, more vertex averaging, gradient steps and the
//!   surface normal as Newton direction, against squeezed vertices.
//! - Continuations on coarser meshes or with fewer grooming blocks per stage
//!   (faster, but a later Newton diverges or a vertex ends inside a bead).
//! - The energy route with a large step: ds = 2e-3 made Newton diverge at
//!   s = 0 for the bridge; 1e-3 met an indefinite Hessian at trimer level 2.
//!
//! # Looking at a run
//!
//! - `--keep DIR` keeps every job in `DIR/NAME` (a second job of the same name
//!   in `DIR/NAME-2`, ...): `NAME.fe`, `NAME.cmd`, `NAME.log` (stdout and
//!   stderr), `NAME.status` (`exit N`, `signal N` or `timeout S`, and the wall
//!   time), the dumps, and once per tree `DIR/VERSION`. The JSON's
//!   `provenance.kept_in` points there. Rerun one by hand with
//!   `evolver -x -f NAME.cmd NAME.fe < /dev/null`.
//! - A kept tree is also a recording: `evolver::runner::ReplayRunner::new(DIR)`
//!   serves the k-th run of `NAME` from the k-th directory, failures included,
//!   so a driver reruns bit for bit without evolver (the tests' fixtures in
//!   `tests/data/` are such recordings).
//! - `fe/` holds one reference job per three-bead morphology, kept equal to the
//!   generator's output by `tests/fe_sync.rs`
//!   (`TRIMER_WRITE_FE=1 cargo test --release --test fe_sync` rewrites them).
//! - A missing evolver names `apt-get install -y evolver-nox` (or `--evolver
//!   PATH`, `TRIMER_EVOLVER`). A hanging evolver and its children are killed at
//!   `--timeout` (process-group kill), and evolver dies with its parent.
