//! Floor plans -> diffusion -> angular PDFs -> hexagonal-prism prior counters (pure: no I/O).
//!
//! CONTRACT used by `lantern eval` and the server (the owner may add, not change):
//! `build_from_plan(&plan, &PriorConfig::default(), &mut |fraction| ..) -> Result<PriorMap, PriorError>`
//! and `combine(&[(&prior, weight), ...]) -> PriorMap`.
