# Tire B (thesis Table A.2). Cam and softening parameters: the thesis' 6700 N set
# (Table 5.2), the tyre's default; the per-load sets are in config/thesis/.
/**:
  ros__parameters:
    tire.unloaded_radius: 0.35  # unloaded radius R0 [m]
    tire.vertical_stiffness: 304693.8  # vertical stiffness C_z0 [N/m]
    tire.nominal_load: 6700.0  # nominal load F_z0 [N]
    tire.q_fz1: 12.31  # linear load-deflection coefficient q_Fz1 (eq. 2.7)
    tire.q_fz2: 25.96  # quadratic load-deflection coefficient q_Fz2 (eq. 2.7)
    tire.q_ra1: 0.83  # square-root term of the contact half length q_Ra1 (eq. 5.1)
    tire.q_ra2: 0.17  # linear term of the contact half length q_Ra2 (eq. 5.1)
    cam.a_e: 0.4419  # ellipse half length a_e [m]
    cam.b_e: 0.2505  # ellipse half height b_e [m]
    cam.c_e: 1.5489  # ellipse power c_e
    cam.p_ls: 0.7003  # tandem base factor p_LS, l_s = 2 a_c p_LS (eq. 5.2)
    enveloping.algorithm: fast  # cam heights: fast (exact basic curve on a grid, Schmeitz) or reference (App. E.2 grid over the ellipse every tick)
    enveloping.d_step: 0.0001  # reference: discretisation of the ellipse contour [m]
    enveloping.grid_step: 0.0001  # fast: spacing of the precomputed basic curve [m]
    enveloping.loop: fixed_point  # a_c / l_s algebraic loop: fixed_point (solved every tick to loop_tolerance) or lowpass (the thesis' first-order filter)
    enveloping.loop_tolerance: 1.0e-10  # fixed_point: tolerance on a_c [m]
    enveloping.max_iterations: 100  # fixed_point: iteration cap per tick
    enveloping.lowpass_cutoff: 1000.0  # lowpass: cut-off w_c of the a_c filter (App. E.2) [rad/s]
    enveloping.deflection: axle  # axle: rho = (w + R0 - z)/cos(beta_y) (eq. 2.5, the thesis'); penetration: rho = R0 - (z - w) cos(beta_y)
    softening.enabled: true  # run the stress-softening model
    softening.form: thesis  # force law: thesis (F = k_z rho + d, eq. 4.9) or nested (F = k_z/k_z0 F_sym + d, equal to the baseline at zero strength)
    softening.a: 5.0412  # A of eq. 4.9
    softening.b: 4.1521  # B of eq. 4.9 (0: no softening)
    softening.c: 2.37  # C of eq. 4.9
    softening.d_kz: 283190.0  # initial stiffness scale D_kz of eq. 4.9 (required by the thesis form) [N/m]
    softening.deadband: 2.0e-05  # deflection deadband of the valley detector (0: App. E.1's rule verbatim) [m]
    softening.recovery_time: 0.0  # time constant of stiffness recovery (0: never recovers, as in the thesis) [s]
    softening.max_speed: 1.5  # above this wheel speed the quasi-static softening model is out of its domain and a warning is given [m/s]
