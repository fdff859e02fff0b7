//! Three communicating pendular bridges: each bridge an exact axisymmetric
//! bridge, all at one Laplace pressure (issue #3).
