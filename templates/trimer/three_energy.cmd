// Energy route for three beads (templates/three_energy.cmd), loaded on a
// converged level dump: the beads and the mesh are moved together and each
// state is re-converged with Newton only (no grooming, same connectivity).
// F12: s12 -> s12 +- ds with bead 3 kept touching beads 1 and 2.
// y3: bead 3 moved by +dy, +2dy along y (one-sided, s13 = s23 = 0 would overlap).
{{common}}
{{unset_guards}}newton();
{{print_e0}};
{{moves}}
printf "TRIMER done 1\n";
quit 0
