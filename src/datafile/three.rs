//! Datafiles and scripts for three beads: trimer, dimer, bridges, chimera.
