//! Models of the papers' hardware, as values the caller can change.

pub mod soft_hand;
