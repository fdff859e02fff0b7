//! The engine- and morphology-specific keys of `trimer solve --json`, flattened
//! into the same object as the top-level fields listed in README.md. The
//! source of truth is the typed structs of `trimer::solution::details` (one
//! per engine and morphology; its module doc lists the keys renamed when the
//! map became typed); this page is the overview.
//!
//! | engine / morphology | keys |
//! |---|---|
//! | axisym bridge | `neck_radius`, `filling_angle_deg`, `branch`, `F12_neck`, `F12_contact`, `area_lv`, `area_wetted`, `dV_dP` |
//! | axisym bridges | `bridges` (per pair `12`, `13`, `23`: gap, volume, pressure, neck radius, filling angle, `F_neck`, `F_contact`, `dV_dP`, branch), `volumes`, `stable`, `stability` (`"stable"` or the reason), `dV_dP` of the ensemble, `coalescence_margin_deg`, `branch` |
//! | evolver bridge | `model` (`eighth`/`full`), `levels` (per level: `level`, `facets`, `F12`, `F12_axial`, `pressure`, `energy`, `volume`, `contact_radius`, `converged`, `issues`, `wall_s`), `F12_method` (`richardson`/`assumed_ratio`/`last_level`, the rule of `trimer::refine`), `F12_last_level`, `F12_richardson_ratio`, `pressure_last_level`, `energy_last_level`, `branch`, `warm_start`; with `--check-energy`: `F12_energy`, `F12_energy_level`, `F12_energy_ds`, `F12_energy_return_error`, `F12_energy_richardson`; under pressure control: `pressure_control` (`fixed_body_pressure`/`volume_secant`) |
//! | rust bridge | `model`, `levels`, `F12_method`, `F12_last_level`, `pressure_last_level` |
//! | evolver trimer | `model`, `force_route` (`virtual_work`), `F12_error`, `F13_error`, `F23_error`, `F12_last_level`, `F13_last_level`, `convergence_ratio_F12`, `convergence_ratio_F13`, `convergence_ratio_measured`, `convergence_ratio_bounds`, `convergence_ratio_in_bounds`; the contact-line route `F12_contact`, `F12_contact_error`, `F12_contact_last_level`, ..., `error_estimate_contact`, `force_vectors_contact`, `net_force_contact`; `decomposition_residual`, `out_of_plane`, `net_force`, `d`, `h`, `cpu_s`, `levels` (per level both routes, `cpu_s`, `groomed_first`, `newton_first_error`, `newton_first_unstable_lowest_eigenvalue`, `regroom_error`), `continuation` (stage table), the stability keys; with `--check-energy`: `F12_energy`, `dE_dy3`, `F3y_contact`, `energy_route_back_error`. `volume`, `pressure`, `energy` are the finest level's |
//! | evolver dimer | `model`, `state` (what the solve found: `dimer`, `neck_closed`, `throat_filled`, `not_converged`), `levels` (per Newton level), `flow` (the gradient-flow state: `dimer_outcome`, `d`, `seam_y`, `flow_energy`, `guard_hits`, its probe), `merges`, `newton_steps`, `newton_failed_at`, `F*_error`, `F*_contact`, `F*_contact_error`, `energy_extrapolated`, `convergence_ratio_F12`, `convergence_ratio_F13`, `convergence_ratio_measured`, `convergence_ratio_in_bounds`, the stability keys |
//! | evolver chimera | `model`, `chimera_outcome` (`Chimera`/`Dimer`/`Bridges`/`Trimer`/`Touching`/`Other`), `levels` (per level: facets, blocks, E, P, both force routes, d, component volumes, outcome, index), `volume_dimer`, `volume_gap_bridge`, `F12_gap`, `F*_contact`, `F12_error`, `F13_error`, `energy_error`, `pressure_error`, `d`, the stability keys |
//! | evolver bridges | `model`, `volumes` (per bridge), `volumes_last_level`, `start_volumes`, `filling_angles_deg`, `coalescence_margin_deg`, `F12_method`, `F12_last_level` (and F13, F23), `F12_error`, `F13_error`, `F23_error`, `decomposition_residual`, `out_of_plane`, `levels`, `stability_level`, the stability keys |
//! | stability keys | `stable`, `lowest_eigenvalue`, `hessian_index`, `eigenvalues`, `stability_ensemble`, `stability_symmetric_modes_only`, `stability_level`, `stability_error` (a probe that failed), and `other_ensemble` (the same keys, unprefixed) for a state probed in the other ensemble too |
//!
//! Under `converged`: the chimera's gradient-flow state, and a dimer whose
//! Newton failed, are `converged: false`; `converged: true` with
//! `termination: max_refinements` is possible (the finest level relaxed but the
//! estimate is above `--tol`).
//!
//! `trimer rupture --json`: `engine`, `rupture_gap`, `rupture_kind` (`fold` or
//! `end_of_monotone_meridians`), `F12`, `F12_contact`, `pressure`, `energy`,
//! `neck_radius`, `filling_angle_deg`, `volume`, `theta0_deg`,
//! `error_estimate`, `wall_s`. `trimer closed-form --json`: `engine` =
//! `closed-form`, `model`, `F12`, `gap`, `volume`, `theta0_deg`, `radius` (the
//! effective R), `s_plus`, `beyond_rupture`, `rupture_gap_lian`,
//! `rupture_gap_willett`, and with `--compare` `F12_exact`, `relative_error`.
