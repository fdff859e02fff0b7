// Continuation and gradient flow of the chimera (templates/chimera_flow.cmd,
// filled by src/datafile/chimera.rs). The continuation stages are the
// dimer's (datafile::three::script), each followed by `TRIMER stage_seam
// stage y z` for the vertices on both mirror planes. Then blocks of
// relax(10) at fixed total V and theta0. After each block: `TRIMER flow E P
// minclear ghits sep` (sep: smallest distance between the gap bridge's and
// the dimer's contact vertices on bead 2) and `TRIMER seam y z` for every
// vertex on both mirror planes (the dimer's throat meniscus and the gap
// bridge's neck, top and bottom). Then a dump, the guards released and the
// stability probe.
kk := 0; sepmin := 0; sdd := 0;
procedure seam_out() {
  foreach vertex vv where on_constraint 1 and on_constraint 2 do printf "TRIMER seam %.17g %.17g\n", vv.y, vv.z;
}
procedure stage_seam_out() {
  foreach vertex vv where on_constraint 1 and on_constraint 2 do printf "TRIMER stage_seam %d %.17g %.17g\n", stage, vv.y, vv.z;
}
procedure capsep() {
  sepmin := 1e9;
  foreach vertex va where on_constraint {{gap_cap}} do {
    foreach vertex vb where on_constraint {{dimer_cap}} do {
      sdd := sqrt((va.x-vb.x)^2 + (va.y-vb.y)^2 + (va.z-vb.z)^2);
      if sdd < sepmin then sepmin := sdd;
    };
  };
}
{{stages}}
for (kk := 0; kk < {{blocks}}; kk++) {
  relax(10); checks(); capsep();
  printf "TRIMER flow %.17g %.17g %.17g %d %.17g\n", images*total_energy, body[1].pressure, minclear, ghits, sepmin;
  seam_out();
};
dump "{{dump}}";
{{release_guards}}
{{probe}}
printf "TRIMER done 1\n";
quit 0
