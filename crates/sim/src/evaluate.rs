//! Accuracy evaluation: errors of fused positions at ground-truth points (owned by the engine).
