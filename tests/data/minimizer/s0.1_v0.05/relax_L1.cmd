// Full relaxation of a converged bridge level: tangential motions included
// (hessian_normal off), gradient descent then Newton.
quiet on
hessian_special_normal off
hessian_normal off
printf "TRIMER start_energy %.17g\n", 8*total_energy
g 3000
printf "TRIMER g_energy %.17g\n", 8*total_energy
hessian
hessian
hessian
printf "TRIMER h3_energy %.17g\n", 8*total_energy
hessian
hessian
hessian
printf "TRIMER energy %.17g\n", 8*total_energy
printf "TRIMER volume %.17g\n", 8*body[1].volume
printf "TRIMER pressure %.17g\n", body[1].pressure
printf "TRIMER area %.17g\n", 8*total_area
dump "relaxed_L1.dmp"
quit 0
