//! One interface for every engine (exact axisymmetric, Surface Evolver, the
//! built-in Rust minimizer): what scenes and options it supports, checked
//! before any work starts, and how it solves one. (Being built: see issue 9.)
