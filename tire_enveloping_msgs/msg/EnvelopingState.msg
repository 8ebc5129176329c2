std_msgs/Header header
float64 fz              # vertical force, with every enabled effect [N]
float64 fz_symmetric    # vertical force of the symmetric (MF-Swift-like) baseline [N]
float64 stiffness       # instantaneous vertical stiffness k_z [N/m]
float64 cycle_count     # N_t, deflection-cycle counter of the softening model
float64 stiffness_scale # D_kz [N/m]
