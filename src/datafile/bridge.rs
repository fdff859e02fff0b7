//! Datafile and script for a pendular bridge between two beads.
