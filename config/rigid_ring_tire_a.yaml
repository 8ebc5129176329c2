# Reference rigid-ring peer (tire_enveloping.sim.rigid_ring) for Tire A, a 205/60R15-size
# passenger-car tyre (config/tire_a.yaml: R0 = 0.30 m, C_z0 = 202 kN/m). NOT an MF-Swift data set.
# Sources and what is assumed:
#  - ring.mass 7.6 kg: the thesis' belt (ring) mass of Tire A as given in the project's issue 5;
#    of the order of the 205/60R15 rigid-ring belt masses in Zegelaar (1998, PhD thesis, TU
#    Delft) and Pacejka (Tyre and Vehicle Dynamics, ch. 9). Not re-checked against the table.
#  - ring.c_bz / c_bx: ASSUMED, chosen so that the ring's vertical mode on a fixed rim with the
#    node's contact stiffness is ~80 Hz, sqrt((c_bz + C_z0)/m_b)/2pi = 79.6 Hz, the in-plane
#    vertical belt mode range (70-90 Hz) reported for car tyres by Zegelaar (1998) and
#    Schmeitz (2004, PhD thesis, TU Delft); order 1e6 N/m as in those rigid-ring sets.
#  - ring.k_bz / k_bx: ASSUMED, ~5 % of critical damping of that mode.
#  - rim.mass, suspension.*: ASSUMED generic quarter car (unsprung 25 kg incl. hub; body mode
#    ~1.2 Hz with the sprung mass that carries sim.load; ~0.3 damping ratio).
/**:
  ros__parameters:
    ring.mass: 7.6                 # belt (ring) mass m_b [kg]
    ring.c_bz: 1.7e6               # sidewall vertical stiffness [N/m]
    ring.k_bz: 400.0               # sidewall vertical damping [N s/m]
    ring.c_bx: 1.7e6               # sidewall longitudinal stiffness [N/m]
    ring.k_bx: 400.0               # sidewall longitudinal damping [N s/m]
    ring.longitudinal: true        # ring x DOF driven by F_x = -F_z tan(beta_y)
    rim.mass: 25.0                 # quarter car: rim + unsprung mass [kg]
    suspension.stiffness: 2.0e4    # quarter car: c_s [N/m]
    suspension.damping: 1.5e3      # quarter car: k_s [N s/m]
    sim.mode: lockstep             # lockstep | free_running
    sim.axle: rig                  # rig (fixed axle height) | quarter_car
    sim.speed_kmh: 20.0
    sim.load: 3500.0               # static contact force [N]
    sim.x_start: -0.5              # [m], cleat centred at x = 0
    sim.x_end: 0.5
    sim.max_travel: 0.001          # travel per step [m]
    sim.rate_hz: 1000.0            # free_running pace [Hz]
    sim.answer_timeout: 1.0        # [s]
    sim.node_timeout: 10.0         # [s]
    sim.profile: cleat             # cleat (thesis Fig. 2.5) | flat
