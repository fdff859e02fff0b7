//! Parsing evolver output: the labelled `TRIMER key value...` result lines a
//! command script prints, and evolver's dump files into a [`crate::mesh::Mesh`].
