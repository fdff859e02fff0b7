//! `trimer bench`: speed against error, measured in one run and printed as tables.
