std_msgs/Header header
float64 x                    # wheel-centre longitudinal position [m]
float64 height               # effective road height w [m]
float64 slope                # effective forward slope beta_y [rad], positive when the road rises ahead
float64 curvature            # effective road curvature [1/m]
float64 deflection           # vertical tyre deflection rho_z [m]
float64 contact_half_length  # a_c [m]
float64 tandem_base          # l_s [m]
float64 front_cam_z          # Z_f, height of the front ellipse centre [m]
float64 rear_cam_z           # Z_r, height of the rear ellipse centre [m]
float64 y                    # wheel-centre lateral position, road frame [m]
float64 heading              # psi [rad]
float64 inclination          # gamma [rad]
float64 banking              # phi [rad]
float64 normal_x             # n, road frame
float64 normal_y
float64 normal_z
float64[] row_heights        # effective height of each cam row, right to left [m]
