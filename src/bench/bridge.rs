//! Evolver bridge benchmark: time against error per refinement level.

use crate::driver::EvolverOptions;
use crate::error::{Result, TrimerError};

pub fn run(opts: &EvolverOptions) -> Result<String> {
    let _ = opts;
    Err(TrimerError::NoSolution("bridge bench not implemented yet".into()))
}
