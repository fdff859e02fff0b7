// Continuation and refinement for three beads (templates/three.cmd, filled by
// src/datafile/three.rs). Prints `TRIMER key numbers...` lines.
quiet on
hessian_quiet on
stage := 0; level := 0; minclear := 0; minpole := 0; dd := 0; laste := 0; it := 0; hsteps := 0;

procedure relax(integer nblk) {
  for (it := 0; it < nblk; it++) { g 20; u; V; };
  g 20;
}

procedure checks() {
{{checks}}
}

procedure report() {
  printf "TRIMER stage %d %.17g %.17g %.17g %.17g %.17g %.17g %d\n", stage, acos(costh)*180/pi, total_energy, body[1].volume, body[1].pressure, minclear, minpole, facet_count;
}

procedure stagecheck() {
  if minclear < -1e-3 or minpole < 0.05 or abs(body[1].volume - body[1].target) > 1e-4*abs(body[1].target) then {
    printf "TRIMER fail %d %.17g %.17g %.17g\n", stage, minclear, minpole, body[1].volume;
    quit 0;
  };
}

procedure converge() {
  hessian_seek;
  hsteps := 0;
  for (it := 0; it < 20; it++) { laste := total_energy; hessian; hsteps := hsteps + 1; if abs(total_energy - laste) < 1e-12 then break; };
  laste := total_energy; g 5; 
}

procedure edges_out() {
{{edge_prints}}
}

procedure level_out() {
  printf "TRIMER level %d %.17g %.17g %.17g %.17g %.17g %d %d %.17g\n", level, total_energy, body[1].volume, body[1].pressure, minclear, minpole, facet_count, hsteps, total_energy - laste;
  edges_out();
}

{{pre}}
{{stages}}
converge(); checks(); level_out();
for (level := 1; level <= {{levels}}; level++) {
  r; relax(4); converge(); checks(); level_out();
};
{{dump}}
printf "TRIMER done 1\n";
quit 0
