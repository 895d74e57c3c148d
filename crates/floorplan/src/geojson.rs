//! Lantern GeoJSON: reading and writing the floor-plan format (owner: simulator engineer).
