// Continuation and gradient flow of the chimera (templates/chimera_flow.cmd,
// filled by src/datafile/chimera.rs). The continuation stages are the
// dimer's (datafile::three::script), each followed by `TRIMER stage_seam
// stage id y z` for the vertices on both mirror planes (the dimer's throat
// meniscus and the gap bridge's neck, top and bottom). Then legs of
// relax(10) blocks at fixed total V and theta0 (the first at the scene's V,
// then any volume steps). After each block: `TRIMER flow E P minclear ghits
// sep leg` (sep: smallest distance between the gap bridge's and the dimer's
// contact vertices on bead 2) and `TRIMER seam id y z` per mirror-corner
// vertex. Then a dump, the guards released and the stability probe. With a
// second level (empty for the level-0 job): the guards set again,
// one refinement, relax(10) blocks printing `TRIMER flow1 ...` and `TRIMER
// seam1 ...` (as above), its dump, the guards released and its probe.
kk := 0; sepmin := 0; sdd := 0; leg := 0;
procedure seam_out() {
  foreach vertex vv where on_constraint 1 and on_constraint 2 do {{print_seam}};
}
procedure stage_seam_out() {
  foreach vertex vv where on_constraint 1 and on_constraint 2 do {{print_stage_seam}};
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
procedure flow_blocks(integer nb) {
  for (kk := 0; kk < nb; kk++) {
    relax(10); checks(); capsep();
    {{print_flow}};
    seam_out();
  };
}
procedure flow1_blocks(integer nb) {
  for (kk := 0; kk < nb; kk++) {
    relax(10); checks(); capsep();
    {{print_flow1}};
    foreach vertex vv where on_constraint 1 and on_constraint 2 do {{print_seam1}};
  };
}
{{stages}}
{{legs}}
dump "{{dump}}";
{{release_guards}}
{{probe}}
{{level1}}printf "TRIMER done 1\n";
quit 0
