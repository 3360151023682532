//! Pore-space analyses built on the morphology crate, in physical units: pore-size distributions
//! from local thickness, and capillary-pressure curves from morphological drainage and imbibition.
//! Each takes the squared distance map so that a caller computes it once.

pub mod pore_size;
