//! Forces on beads recomputed from the contact lines of a mesh (line force plus
//! pressure force, paper section II.B), reassembly over mirror images, and the
//! decomposition into pair forces F_ij (paper appendix).
