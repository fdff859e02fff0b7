quiet on
r; g 10; quadratic; g 5
printf "TRIMER energy %.17g\n", total_energy
printf "TRIMER volume %.17g\n", body[1].volume
printf "TRIMER pressure %.17g\n", body[1].pressure
printf "TRIMER area %.17g\n", total_area
printf "TRIMER facets %d\n", facet_count
dump "drop_quadratic.dmp"
quit 0
