procedure settle() {
  relax(2); newton(); squeeze(); relax(2); newton();
  checks(); report(); mirrorcheck();
  {{print_step}};
  if minmirror < 0 then { {{print_burst}}; quit 0; };
  if hcap == 1 then { {{print_fail}}; quit 0; };
  stagecheck();
}
procedure vstep(real vpart) {
  body[1].target := vpart; recalc;
  settle();
}
procedure bstep() {
  move_beads();
  settle();
}
