params: config/thesis/tire_a_5000.yaml
effects:
- softening
cleat:
  height_m: 0.01
  base_m: 0.05
  bevel_deg: 45.0
runs:
- bag: tire_a_3500N_0.01mps.mcap
  load_n: 3500.0
  speed_mps: 0.01
  axle_height_m: 0.2820924752115215
  load_definition: force
  noise_n: 5.0
  seed: 42
- bag: tire_a_5000N_0.01mps.mcap
  load_n: 5000.0
  speed_mps: 0.01
  axle_height_m: 0.2747998254678557
  load_definition: force
  noise_n: 5.0
  seed: 43
- bag: tire_a_6000N_0.01mps.mcap
  load_n: 6000.0
  speed_mps: 0.01
  axle_height_m: 0.270051004897228
  load_definition: force
  noise_n: 5.0
  seed: 44
- bag: tire_a_3500N_0.05mps.mcap
  load_n: 3500.0
  speed_mps: 0.05
  axle_height_m: 0.2820924752115215
  load_definition: force
  noise_n: 5.0
  seed: 45
- bag: tire_a_5000N_0.05mps.mcap
  load_n: 5000.0
  speed_mps: 0.05
  axle_height_m: 0.2747998254678557
  load_definition: force
  noise_n: 5.0
  seed: 46
- bag: tire_a_6000N_0.05mps.mcap
  load_n: 6000.0
  speed_mps: 0.05
  axle_height_m: 0.270051004897228
  load_definition: force
  noise_n: 5.0
  seed: 47
