// Continuation and refinement for three beads (templates/three.cmd, filled by
// src/datafile/three.rs). Continuation: contact angle and volume lowered
// together from the start shape, relaxed and checked after every stage (a
// failed check prints `TRIMER fail` and stops). Then per refinement level:
// converge (groom, Newton with the special normal, confirm), check, print
// `TRIMER level ...` and dump the mesh.
{{common}}
{{pre}}
