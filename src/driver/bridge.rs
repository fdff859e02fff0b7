//! Evolver engine for a two-bead pendular bridge.
