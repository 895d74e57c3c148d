//! Synthetic buildings, walks, NavShoe drift models, synthetic scans and accuracy evaluation (pure).

pub mod evaluate;
