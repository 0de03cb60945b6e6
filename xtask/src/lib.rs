//! Project automation behind `cargo xtask` (a plain workspace member, P3 of the style
//! guide): `reproduce` reruns the paper's study, redraws its figures and checks its claims.

pub mod plot;
pub mod reproduce;
