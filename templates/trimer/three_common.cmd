// Procedures shared by the three-bead scripts (templates/three_common.cmd).
quiet on
hessian_quiet on
images := {{images}}
// 1: special normal from the filled triangle of centres (trimer: liquid in the
// throat); 0: from the segments between centres only (dimer: throat empty).
sn_filled := {{sn_filled}}
g_block := {{g_block}}
h_tol := {{h_tol}}
max_hessian := {{max_hessian}}
max_cycles := {{max_cycles}}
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
{{checks}}
}

procedure report() {
  {{print_stage}};
}

procedure stagecheck() {
  if minclear < -1e-3 or minpole < 0.05 or abs(body[1].volume - body[1].target) > 1e-4*abs(body[1].target) then {
    {{print_fail}};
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
sn_margin := {{sn_margin}}
procedure setsn() {
  t1x := b1x; t1y := b1y; t2x := b2x; t2y := b2y; t3x := b3x; t3y := b3y; shrink := 1;
  if sn_filled then {
    la := sqrt((b3x-b2x)^2 + (b3y-b2y)^2); lb := sqrt((b1x-b3x)^2 + (b1y-b3y)^2); lc := sqrt((b2x-b1x)^2 + (b2y-b1y)^2);
    icx := (la*b1x + lb*b2x + lc*b3x)/(la + lb + lc); icy := (la*b1y + lb*b2y + lc*b3y)/(la + lb + lc);
    s1 := (b2x-b1x)*(b3y-b1y) - (b2y-b1y)*(b3x-b1x);
    osgn := s1 > 0 ? 1 : -1;
    rin := abs(s1)/(la + lb + lc);
    dinmax := -1e30;
    foreach vertex vv where on_constraint {{plane_z}} do {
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
  {{print_level}};
}

// Moves the beads by (m1x, 0), (m2x, 0), (m3x, m3y) and the mesh with them:
// contact-line vertices rigidly with their bead, free vertices by a blend of
// the bead displacements weighted by 1/(clearance^2).
procedure move_beads() {
{{move_contacts}}
  foreach vertex vv where {{free_where}} do {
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
