quiet on
g 5; r; g 10
printf "TRIMER energy %.17g\n", total_energy
printf "TRIMER volume %.17g\n", body[1].volume
printf "TRIMER pressure %.17g\n", body[1].pressure
printf "TRIMER area %.17g\n", total_area
printf "TRIMER facets %d\n", facet_count
dump "cube.dmp"
quit 0
