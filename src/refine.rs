//! The refinement executor shared by every level-by-level solver. (Being
//! built: see issue 9.)
