# random_family(np.random.default_rng(0))'s draw 49 (bench family trial 49): a 14 x 2 cm sliver
# whose top the tracker loses from the push height; test_reacquire.py
camera:
  cx: 320.0
  cy: 240.0
  fixed_position:
  - 0.55
  - 0.0
  - 0.6
  fx: 554.26
  fy: 554.26
  height: 480
  mount: wrist
  noise: 0.0
  offset:
  - 0.0
  - 0.0
  - -0.3
  rate: 16.7
  width: 640
force_sensor:
  bias_force: 0.3
  bias_torque: 0.01
  noise_force: 0.1
  noise_torque: 0.005
  rate: 100.0
goal:
  angle: -0.5111608628561539
  rotation_centre:
  - 0.2121
  - -0.1332
gripper:
  finger_height: 0.04
  finger_radius: 0.01
  max_stroke: 0.14
  min_stroke: 0.0
mu_g: 0.562
mu_p: 0.343
name: random
object:
  box_mass: 0.25
  feet:
    height: 0.004
    positions:
    - - -0.00222
      - -0.03369
    - - 0.00201
      - -0.00245
    - - 0.00013
      - 0.02128
    - - -0.00448
      - 0.03471
    - - 0.00692
      - -0.01534
    radius: 0.004
  height: 0.05
  initial_pose:
  - 0.5
  - 0.0
  - 0.0
  lead_blocks:
    cells:
    - - 0
      - 2
    grid:
    - 3
    - 4
    mass: 0.2
  polygon:
  - - -0.01025
    - 0.08653
  - - -0.0028
    - -0.05288
  - - 0.01304
    - -0.03365
  texture: procedural
  texture_seed: 0
sim:
  finger_force: 40.0
  finger_speed: 0.1
  friction_model: coulomb
  max_angular_speed: 2.0
  max_force: 80.0
  max_speed: 0.25
  time_step: 0.004166666666666667
workspace:
  x:
  - 0.2
  - 0.85
  y:
  - -0.4
  - 0.4
  z:
  - 0.002
  - 0.5
