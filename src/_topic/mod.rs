//! Long-form documentation: design notes and the measurements behind the
//! defaults, one topic per module (read with `cargo doc --open`).
