procedure converge_refined() {
  cycles := 0;
  conv := 0;
  while (cycles < max_cycles) and (conv == 0) do {
    {{first_cycle_groom}}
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
