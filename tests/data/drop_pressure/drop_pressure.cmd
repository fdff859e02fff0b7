quiet on
define vertex attribute vmark real
define facet attribute fmark integer[2]
r; g 20
set vertex[5] fixed
set vertex[6] vmark 2.5
set facet[3] color red
set facet[4] fmark[1] 7
set edge[6] density 2
printf "TRIMER energy %.17g\n", total_energy
printf "TRIMER volume %.17g\n", body[1].volume
printf "TRIMER pressure %.17g\n", body[1].pressure
printf "TRIMER area %.17g\n", total_area
printf "TRIMER facets %d\n", facet_count
dump "drop_pressure.dmp"
quit 0
