//! Models of the papers' hardware, and a reference arm, as values the
//! caller can change.

pub mod arms;
pub mod extra_fingers;
pub mod soft_hand;
pub mod telesar;
