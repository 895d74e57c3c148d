//! NavShoe: foot-mounted inertial navigation from raw IMU samples (pure)
