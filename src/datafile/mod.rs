//! Generation of Surface Evolver datafiles (.fe) and command scripts (.cmd) for
//! each bead geometry, from the templates under `templates/`.
pub mod bridge;
pub mod three;
