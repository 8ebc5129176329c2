std_msgs/Header header
float64[] x        # strictly increasing [m]
float64[] z        # road height at x [m]
