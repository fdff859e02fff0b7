nmerge_level := 0; nsteps_first := 0; neckz := 0;
procedure dimer_level(integer ncyc) {
  newton_sq(); nmerge_level := nmerge_newton; nsteps_first := nsteps;
  cycles := 0; conv := 0; gafter := 1e30;
  while (cycles < ncyc) and (conv == 0) and (hcap == 0) do {
    relax(2); newton_sq(); nmerge_level := nmerge_level + nmerge_newton;
    e_newton := total_energy;
    if hcap == 0 then { g g_block; newton_sq(); nmerge_level := nmerge_level + nmerge_newton; gafter := abs(total_energy - e_newton); };
    gtol_abs := maximum(1e-9*abs(total_energy), 1e-2*abs(total_energy - e_level));
    if (gafter <= gtol_abs) and (hcap == 0) then conv := 1;
    cycles := cycles + 1;
  };
  checks();
  foreach vertex vv where {{neck}} do neckz := vv.z;
  {{print_dlevel}};
  e_level := total_energy;
}
e_level := total_energy;
