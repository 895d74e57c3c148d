//! IMDF venue archives -> FloorPlan (owner: prior engineer).
