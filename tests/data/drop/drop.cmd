quiet on
r; g 20; r; g 30; u; V; g 30; hessian; hessian
printf "TRIMER energy %.17g\n", total_energy
printf "TRIMER volume %.17g\n", body[1].volume
printf "TRIMER pressure %.17g\n", body[1].pressure
printf "TRIMER area %.17g\n", total_area
printf "TRIMER facets %d\n", facet_count
dump "drop.dmp"
quit 0
