// Continuation and refinement for three beads (templates/three.cmd, filled by
// src/datafile/three.rs). Continuation: contact angle and volume lowered
// together from the start shape, relaxed and checked after every stage (a
// failed check prints `TRIMER fail` and stops). Then per refinement level:
// converge (groom, Newton with the special normal, confirm), check, print
// `TRIMER level ...` and dump the mesh.
// Procedures shared by the three-bead scripts (templates/three_common.cmd).
quiet on
hessian_quiet on
images := 4
// 1: special normal from the filled triangle of centres (trimer: liquid in the
// throat); 0: from the segments between centres only (dimer: throat empty).
sn_filled := 0
g_block := 20
h_tol := 9.99999999999999980e-13
max_hessian := 10
max_cycles := 3
stage := 0; level := 0; minclear := 0; minpole := 0; dd := 0; it := 0; hsteps := 0; hde := 0; hcap := 0;
e_level := 0; gtol_abs := 0; e_prev := 0; e_newton := 0; gafter := 0; cycles := 0; conv := 0; ghits := 0;
px := 0; py := 0; pz := 0; qx := 0; qy := 0; s1 := 0; s2 := 0; s3 := 0; tt := 0; ex := 0; ey := 0; best := 0;
nx := 0; ny := 0; nz := 0; nn := 0; d1 := 0; d2 := 0; d3 := 0; w1 := 0; w2 := 0; w3 := 0; ww := 0;
m1x := 0; m2x := 0; m3x := 0; m3y := 0;
t1x := 0; t1y := 0; t2x := 0; t2y := 0; t3x := 0; t3y := 0; la := 0; lb := 0; lc := 0; icx := 0; icy := 0; rin := 0; osgn := 0; dinmax := 0; shrink := 1;
ptarget := 0; vprev := 0; pprev := 0; vnew := 0; vcur := 0; pcur := 0; slope := 0; pk := 0;

// Geometry checks: smallest clearance of a free vertex from a bead surface,
// smallest 1 + p.u of a contact vertex (0 at the antipode of its pole), and
// how many free vertices rest on a one-sided guard.
procedure checks() {
  minclear := 1e9;
  foreach vertex vv where not on_constraint 4 and not on_constraint 5 and not on_constraint 3 do {
    dd := sqrt((vv.x-b1x)^2 + (vv.y-b1y)^2 + (vv.z-b1z)^2) - 1; if dd < minclear then minclear := dd;
    dd := sqrt((vv.x-b2x)^2 + (vv.y-b2y)^2 + (vv.z-b2z)^2) - 1; if dd < minclear then minclear := dd;
    dd := sqrt((vv.x-b3x)^2 + (vv.y-b3y)^2 + (vv.z-b3z)^2) - 1; if dd < minclear then minclear := dd;
  };
  minpole := 1e9;
  foreach vertex vv where on_constraint 4 do { dd := 1 + (-5.25000000000000133e-1)*(vv.x-b2x) + (8.51102226527460148e-1)*(vv.y-b2y) + (0)*(vv.z-b2z); if dd < minpole then minpole := dd; };
  foreach vertex vv where on_constraint 5 do { dd := 1 + (0)*(vv.x-b3x) + (-1.00000000000000000e0)*(vv.y-b3y) + (0)*(vv.z-b3z); if dd < minpole then minpole := dd; };
  foreach vertex vv where on_constraint 3 do { dd := 1 + (-1.00000000000000000e0)*(vv.x-b2x) + (0)*(vv.y-b2y) + (0)*(vv.z-b2z); if dd < minpole then minpole := dd; };
  ghits := 0;
  foreach vertex vv where on_constraint 6 and hit_constraint 6 do ghits := ghits + 1;
  foreach vertex vv where on_constraint 7 and hit_constraint 7 do ghits := ghits + 1;
  foreach vertex vv where on_constraint 8 and hit_constraint 8 do ghits := ghits + 1;

}

procedure report() {
  printf "TRIMER stage %d %.17g %.17g %.17g %.17g %.17g %.17g %d %.3f\n", stage, acos(ctheta)*180/pi, images*total_energy, images*body[1].volume, body[1].pressure, minclear, minpole, facet_count, clock;
}

procedure stagecheck() {
  if minclear < -1e-3 or minpole < 0.05 or abs(body[1].volume - body[1].target) > 1e-4*abs(body[1].target) then {
    printf "TRIMER fail %d %.17g %.17g %.17g\n", stage, minclear, minpole, images*body[1].volume;
    quit 0;
  };
}

// Segment helper for setsn: nearest point of the segment (ax,ay)-(bx,by).
procedure segnear(real ax, real ay, real bx, real by) {
  tt := ((px-ax)*(bx-ax) + (py-ay)*(by-ay))/((bx-ax)^2 + (by-ay)^2);
  tt := tt < 0 ? 0 : (tt > 1 ? 1 : tt);
  ex := ax + tt*(bx-ax); ey := ay + tt*(by-ay);
  dd := (px-ex)^2 + (py-ey)^2;
  if dd < best then { best := dd; qx := ex; qy := ey; };
}

// Special normal: from the nearest point of the (filled) triangle t1 t2 t3,
// or of its sides 13 and 23 only (dimer). The trimer's triangle is that of the
// centres, shrunk about its incentre (every side moved inwards by the same
// amount) just enough that every vertex in the mirror plane z = 0 lies at
// least sn_margin outside it. Unshrunk, a meniscus in z = 0 that reaches the
// line of centres of two beads (the outer 12 meniscus receding through the
// narrowest part of its gap) gets the vertical normal, tangent to it: on the
// mirror its only freedom is lost, and Newton's Hessian is singular (ERROR
// 2552, s12 = 0.25 below V = 0.33). The shrink is 0 while every z = 0 vertex
// is sn_margin outside, so such states keep the unshrunk field.
sn_margin := 5.00000000000000028e-2
procedure setsn() {
  t1x := b1x; t1y := b1y; t2x := b2x; t2y := b2y; t3x := b3x; t3y := b3y; shrink := 1;
  if sn_filled then {
    la := sqrt((b3x-b2x)^2 + (b3y-b2y)^2); lb := sqrt((b1x-b3x)^2 + (b1y-b3y)^2); lc := sqrt((b2x-b1x)^2 + (b2y-b1y)^2);
    icx := (la*b1x + lb*b2x + lc*b3x)/(la + lb + lc); icy := (la*b1y + lb*b2y + lc*b3y)/(la + lb + lc);
    s1 := (b2x-b1x)*(b3y-b1y) - (b2y-b1y)*(b3x-b1x);
    osgn := s1 > 0 ? 1 : -1;
    rin := abs(s1)/(la + lb + lc);
    dinmax := -1e30;
    foreach vertex vv where on_constraint 1 do {
      d1 := osgn*((b2x-b1x)*(vv.y-b1y) - (b2y-b1y)*(vv.x-b1x))/lc;
      d2 := osgn*((b3x-b2x)*(vv.y-b2y) - (b3y-b2y)*(vv.x-b2x))/la;
      d3 := osgn*((b1x-b3x)*(vv.y-b3y) - (b1y-b3y)*(vv.x-b3x))/lb;
      dd := minimum(d1, minimum(d2, d3));
      if dd > dinmax then dinmax := dd;
    };
    if dinmax + sn_margin > 0 then {
      shrink := 1 - (dinmax + sn_margin)/rin;
      if shrink < 0.1 then shrink := 0.1;
      t1x := icx + shrink*(b1x-icx); t1y := icy + shrink*(b1y-icy);
      t2x := icx + shrink*(b2x-icx); t2y := icy + shrink*(b2y-icy);
      t3x := icx + shrink*(b3x-icx); t3y := icy + shrink*(b3y-icy);
    };
  };
  foreach vertex vv do {
    px := vv.x; py := vv.y; pz := vv.z;
    s1 := (t2x-t1x)*(py-t1y) - (t2y-t1y)*(px-t1x);
    s2 := (t3x-t2x)*(py-t2y) - (t3y-t2y)*(px-t2x);
    s3 := (t1x-t3x)*(py-t3y) - (t1y-t3y)*(px-t3x);
    if sn_filled and ((s1 >= 0 and s2 >= 0 and s3 >= 0) or (s1 <= 0 and s2 <= 0 and s3 <= 0)) then { qx := px; qy := py; }
    else { best := 1e30; if sn_filled then segnear(t1x, t1y, t2x, t2y); segnear(t2x, t2y, t3x, t3y); segnear(t3x, t3y, t1x, t1y); };
    nx := px - qx; ny := py - qy; nz := pz; nn := sqrt(nx^2 + ny^2 + nz^2);
    if nn < 1e-9 then { nx := 0; ny := 0; nz := 1; nn := 1; };
    vv.snv[1] := nx/nn; vv.snv[2] := ny/nn; vv.snv[3] := nz/nn;
  };
}

procedure relax(integer nblk) {
  for (it := 0; it < nblk; it++) { g g_block; u; V; };
  g g_block;
}

procedure newton() {
  setsn();
  hessian_special_normal on;
  hessian_seek;
  hsteps := 0;
  hde := 1e30;
  while (hsteps < max_hessian) and (hde > h_tol) do {
    e_prev := total_energy;
    hessian;
    hde := abs(total_energy - e_prev);
    hsteps := hsteps + 1;
  };
  hcap := 0;
  if hde > h_tol then hcap := 1;
  hessian_special_normal off;
}

// Groom, Newton, then a confirming g block and Newton again; converged when
// the confirming pass changes E by less than max(1e-9 |E|, 1e-2 |E - E_prev
// level|) (incomplete tangential relaxation far below the discretisation
// change the error estimate works with) and Newton met h_tol.
procedure converge_level() {
  cycles := 0;
  conv := 0;
  if e_level == 0 then e_level := total_energy;
  while (cycles < max_cycles) and (conv == 0) do {
    relax(2);
    newton();
    e_newton := total_energy;
    g g_block;
    newton();
    gafter := abs(total_energy - e_newton);
    gtol_abs := maximum(1e-9*abs(total_energy), 1e-2*abs(total_energy - e_level));
    if (gafter <= gtol_abs) and (hcap == 0) then conv := 1;
    cycles := cycles + 1;
  };
  e_level := total_energy;
}

procedure level_out() {
  printf "TRIMER level %d %.17g %.17g %.17g %.17g %.17g %d %d %.6g %.6g %d %d %d %.3f\n", level, images*total_energy, images*body[1].volume, body[1].pressure, minclear, minpole, facet_count, hsteps, images*hde, images*gafter, cycles, conv, ghits, clock;
}

// Moves the beads by (m1x, 0), (m2x, 0), (m3x, m3y) and the mesh with them:
// contact-line vertices rigidly with their bead, free vertices by a blend of
// the bead displacements weighted by 1/(clearance^2).
procedure move_beads() {
  set vertex x x + m2x where on_constraint 4;
  set vertex x x + m3x where on_constraint 5;
  set vertex y y + m3y where on_constraint 5;
  set vertex x x + m2x where on_constraint 3;

  foreach vertex vv where not on_constraint 4 and not on_constraint 5 and not on_constraint 3 do {
    d1 := sqrt((vv.x-b1x)^2 + (vv.y-b1y)^2 + (vv.z-b1z)^2) - 1; w1 := 1/(d1*d1 + 1e-8);
    d2 := sqrt((vv.x-b2x)^2 + (vv.y-b2y)^2 + (vv.z-b2z)^2) - 1; w2 := 1/(d2*d2 + 1e-8);
    d3 := sqrt((vv.x-b3x)^2 + (vv.y-b3y)^2 + (vv.z-b3z)^2) - 1; w3 := 1/(d3*d3 + 1e-8);
    ww := w1 + w2 + w3;
    vv.x := vv.x + (w1*m1x + w2*m2x + w3*m3x)/ww;
    vv.y := vv.y + w3*m3y/ww;
  };
  b1x := b1x + m1x; b2x := b2x + m2x; b3x := b3x + m3x; b3y := b3y + m3y;
  recalc;
}

r;
r;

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
  foreach vertex vv where on_constraint 1 and on_constraint 2 do printf "TRIMER seam %d %.17g %.17g\n", vv.id, vv.y, vv.z;
}
procedure stage_seam_out() {
  foreach vertex vv where on_constraint 1 and on_constraint 2 do printf "TRIMER stage_seam %d %d %.17g %.17g\n", stage, vv.id, vv.y, vv.z;
}
procedure capsep() {
  sepmin := 1e9;
  foreach vertex va where on_constraint 3 do {
    foreach vertex vb where on_constraint 4 do {
      sdd := sqrt((va.x-vb.x)^2 + (va.y-vb.y)^2 + (va.z-vb.z)^2);
      if sdd < sepmin then sepmin := sdd;
    };
  };
}
procedure flow_blocks(integer nb) {
  for (kk := 0; kk < nb; kk++) {
    relax(10); checks(); capsep();
    printf "TRIMER flow %.17g %.17g %.17g %d %.17g %d\n", images*total_energy, body[1].pressure, minclear, ghits, sepmin, leg;
    seam_out();
  };
}
procedure flow1_blocks(integer nb) {
  for (kk := 0; kk < nb; kk++) {
    relax(10); checks(); capsep();
    printf "TRIMER flow1 %.17g %.17g %.17g %d %.17g %d\n", images*total_energy, body[1].pressure, minclear, ghits, sepmin, leg;
    foreach vertex vv where on_constraint 1 and on_constraint 2 do printf "TRIMER seam1 %d %.17g %.17g\n", vv.id, vv.y, vv.z;
  };
}
stage := 1; ctheta := 9.39692620785908428e-1; body[1].target := 2.99549689112018139e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 2; ctheta := 9.55536052301472316e-1; body[1].target := 3.51885248180734689e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 3; ctheta := 9.67709170481971248e-1; body[1].target := 3.98711801031691598e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 4; ctheta := 9.76859298345140847e-1; body[1].target := 4.40029347664888937e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 5; ctheta := 9.83571470813385917e-1; body[1].target := 4.75837888080326565e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 6; ctheta := 9.88361510467760662e-1; body[1].target := 5.06137422278004553e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 7; ctheta := 9.91671162383090388e-1; body[1].target := 5.30927950257922901e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 8; ctheta := 9.93864815743533803e-1; body[1].target := 5.50209472020081677e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 9; ctheta := 9.95227399981831184e-1; body[1].target := 5.63981987564480744e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 10; ctheta := 9.95963111247987309e-1; body[1].target := 5.72245496891120239e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();
stage := 11; ctheta := 9.96194698091745545e-1; body[1].target := 5.75000000000000025e-2; recalc; relax(8); checks(); report(); stagecheck(); stage_seam_out();


leg := 0; flow_blocks(60);

dump "chimera_flow.dmp";
unset vertex constraint 6;
unset vertex constraint 7;
unset vertex constraint 8;
unset edge constraint 6;
unset edge constraint 7;
unset edge constraint 8;
unset facet constraint 6;
unset facet constraint 7;
unset facet constraint 8;

// stability probe (generated by trimer)
hessian_normal on;
linear_metric on;
eigenprobe 0;
stab_neg := eigenneg;
stab_zero := eigenzero;
stab_dof := eigenneg + eigenzero + eigenpos;
printf "TRIMER L0_stability_ensemble 0\n";
printf "TRIMER L0_hessian_index %g\n", stab_neg;
printf "TRIMER L0_hessian_zero %g\n", stab_zero;
printf "TRIMER L0_hessian_dof %g\n", stab_dof;
stab_c := -1.00000000000000000e0;
stab_tries := 0;
eigenprobe stab_c;
while ((eigenneg > 0) or (eigenzero > 0)) and (stab_tries < 60) do { stab_c := 4*stab_c; eigenprobe stab_c; stab_tries := stab_tries + 1 };
printf "TRIMER L0_ritz_shift %.17g\n", stab_c;
stab_n := minimum(5, stab_dof);
printf "TRIMER L0_ritz_begin 1\n";
quiet off;
ritz(stab_c, stab_n);
quiet on;
printf "TRIMER L0_ritz_end 1\n";
printf "TRIMER L0_eigenvalues";
stab_k := 1;
stab_low := eigenvalues[1];
while stab_k <= stab_n do { printf " %.17g", eigenvalues[stab_k]; if eigenvalues[stab_k] < stab_low then stab_low := eigenvalues[stab_k]; stab_k := stab_k + 1 };
printf "\n";
printf "TRIMER L0_lowest_eigenvalue %.17g\n", stab_low;
linear_metric off;

// level 1: the guards back on the free elements, one refinement, the flow
set vertex constraint 6 where not on_constraint 4 and not on_constraint 5 and not on_constraint 3;
set edge constraint 6 where not on_constraint 4 and not on_constraint 5 and not on_constraint 3;
set facet constraint 6;
set vertex constraint 7 where not on_constraint 4 and not on_constraint 5 and not on_constraint 3;
set edge constraint 7 where not on_constraint 4 and not on_constraint 5 and not on_constraint 3;
set facet constraint 7;
set vertex constraint 8 where not on_constraint 4 and not on_constraint 5 and not on_constraint 3;
set edge constraint 8 where not on_constraint 4 and not on_constraint 5 and not on_constraint 3;
set facet constraint 8;
recalc;
r;
flow1_blocks(20);
dump "chimera_L1.dmp";
unset vertex constraint 6;
unset vertex constraint 7;
unset vertex constraint 8;
unset edge constraint 6;
unset edge constraint 7;
unset edge constraint 8;
unset facet constraint 6;
unset facet constraint 7;
unset facet constraint 8;
// stability probe (generated by trimer)
hessian_normal on;
linear_metric on;
eigenprobe 0;
stab_neg := eigenneg;
stab_zero := eigenzero;
stab_dof := eigenneg + eigenzero + eigenpos;
printf "TRIMER stability_ensemble 0\n";
printf "TRIMER hessian_index %g\n", stab_neg;
printf "TRIMER hessian_zero %g\n", stab_zero;
printf "TRIMER hessian_dof %g\n", stab_dof;
stab_c := -1.00000000000000000e0;
stab_tries := 0;
eigenprobe stab_c;
while ((eigenneg > 0) or (eigenzero > 0)) and (stab_tries < 60) do { stab_c := 4*stab_c; eigenprobe stab_c; stab_tries := stab_tries + 1 };
printf "TRIMER ritz_shift %.17g\n", stab_c;
stab_n := minimum(5, stab_dof);
printf "TRIMER ritz_begin 1\n";
quiet off;
ritz(stab_c, stab_n);
quiet on;
printf "TRIMER ritz_end 1\n";
printf "TRIMER eigenvalues";
stab_k := 1;
stab_low := eigenvalues[1];
while stab_k <= stab_n do { printf " %.17g", eigenvalues[stab_k]; if eigenvalues[stab_k] < stab_low then stab_low := eigenvalues[stab_k]; stab_k := stab_k + 1 };
printf "\n";
printf "TRIMER lowest_eigenvalue %.17g\n", stab_low;
linear_metric off;

printf "TRIMER done 1\n";
quit 0
