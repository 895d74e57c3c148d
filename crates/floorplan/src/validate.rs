//! Floor-plan validation: errors and warnings naming the feature and level (owner: prior engineer).
