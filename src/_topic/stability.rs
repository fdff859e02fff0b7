//! Stability of evolver states (`evolver::stability`; the probe's mechanics are
//! in its module docs): what is measured, how it compares with the exact
//! engine, and what it cannot see.
//!
//! - The lowest eigenvalues and the index (number of negative eigenvalues) of
//!   the energy Hessian at a converged state, in the volume ensemble (fixed V)
//!   or the pressure ensemble (fixed P, energy E - PV). A fixed-V state is also
//!   probed at fixed P without relaxing again (the body is switched to the
//!   pressure equal to its volume multiplier and back): this gives the fixed-P
//!   index of a state that relaxing at fixed P could not reach.
//! - `hessian_normal on`: with it off the tangential modes give spurious
//!   eigenvalues of either sign (1098 negative ones on the converged quarter
//!   trimer). `linear_metric on`: eigenvalues of the L2-metric problem converge
//!   with refinement; the index does not depend on the metric.
//! - Index from `eigenprobe 0` (an exact inertia count), values from `ritz`
//!   with a shift below every eigenvalue; disagreement between the two is a
//!   not-converged error.
//! - Which level: the two-bead bridge probes its finest converged level with at
//!   most 1600 facets (level 3 of the 1/8 model, level 2 of `--full`; 0.4-0.8 s
//!   per probe), three bridges at most 6000 facets, the trimer its last level.
//!   No verdict on an unconverged finest level.
//!
//! Against the exact engine (s = 0.1, 1/8 bridge; the exact prediction is
//! volume index 0 on the large-neck side of the fold, and pressure index =
//! volume index + 1 where dP/dV < 0 along the family):
//!
//! | V | level (facets) | fixed V: index, lowest | fixed P: index, lowest | exact (V, P) |
//! |---|---|---|---|---|
//! | 0.05 | 2 (192) | 0, 43.32 | 0, 21.15 | (0, 0) |
//! | 0.003 | 3 (768) | 0, 159.3 | 1, -34.9 | (0, 1) |
//! | 0.003, full | 2 (1536) | 0, 29.37 | 1, -33.903 | (0, 1) |
//! | 0.002 / 0.004 / 0.005 | 3 | 0 | 1: -72.4 / -16.6 / -5.63 | (0, 1) |
//! | 0.006 / 0.009 / 0.02 | 3 | 0 | 0: 1.80 / 14.05 / 24.76 | (0, 0) |
//!
//! The indices agree in every case; the fixed-P lowest eigenvalue crosses zero
//! at V = 0.00576 (level 3; 0.00579 at level 4) against the exact pressure fold
//! 0.005860. Eigenvalues are not converged at these levels (+10% from level 2
//! to 3) and depend on the perturbation field: use the sign and the index.
//!
//! **Mirror models see symmetric modes only** (`stability_symmetric_modes_only`),
//! so `stable` is then a necessary condition: the quarter trimer cannot show
//! the exchange instability between the mirror bridges 13 and 23, nor a state
//! becoming asymmetric, and its symmetric modes do not see the burst (the
//! lowest eigenvalue stays above 23 down to it). `--full` sees every mode; the
//! full three-bridge model includes the liquid exchange between bridges 13 and
//! 23 (index 0 in both ensembles on the reference scene).
