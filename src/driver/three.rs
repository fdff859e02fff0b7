//! Evolver engine for three beads.
