# Default scenario: the paper's first experiment (IV-B, Fig. 6). A 3D-printed grid box on four
# feet at its corners, lead blocks placed so that the CoM is at the centroid (equal foot loads),
# turned by +60 degrees about a fixed rotation centre. SI units; object frame = footprint frame.
name: default
object:
  # Footprint, counter-clockwise or not, convex [m]; its centroid is the object-frame origin here.
  polygon: [[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]]
  height: 0.05            # [m] top surface above the table, feet included
  box_mass: 0.25          # [kg], printed box without lead, uniform over the footprint
  feet:
    positions: [[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]]   # [m]
    radius: 0.006         # [m]
    height: 0.004         # [m]
  lead_blocks:
    grid: [3, 4]          # rows (along y), columns (along x) over the bounding box
    cells: [[1, 1], [1, 2]]   # (row, col) of each block
    mass: 0.2             # [kg] per block
  texture: procedural     # SIFT-trackable top texture, or an image path (share-relative)
  texture_seed: 0         # seed of the procedural texture
  initial_pose: [0.5, 0.0, 0.0]   # table frame [m, m, rad]
mu_g: 0.3                 # object-table Coulomb friction
mu_p: kraft_paper         # pusher-object friction: kraft_paper (0.38), rubber (0.70) or a number
gripper:
  max_stroke: 0.14        # [m]
  min_stroke: 0.0         # [m]; the fingers also never overlap (2 * finger_radius)
  finger_radius: 0.01     # [m]
  finger_height: 0.04     # [m]
camera:
  mount: wrist            # wrist or fixed
  width: 640
  height: 480
  fx: 554.26
  fy: 554.26
  cx: 320.0
  cy: 240.0
  rate: 16.7              # [Hz]
  offset: [0.0, 0.0, -0.30]         # wrist mount: optical centre in the top-down TCP frame [m]
  fixed_position: [0.55, 0.0, 0.60] # fixed mount: above the table [m], looking down
  noise: 0.0              # std of additive colour noise [0-255], seeded
workspace:
  x: [0.20, 0.85]         # table frame [m]: TCP and both finger axes
  y: [-0.40, 0.40]
  z: [0.002, 0.5]         # TCP (fingertip) height [m]; above 0 so the fingers miss the table
sim:
  time_step: 0.004166666666666667  # [s], 1/240
  friction_model: coulomb # coulomb: exact Coulomb at the feet; pybullet: its cone friction
  max_speed: 0.25         # [m/s] TCP speed limit of the arm stand-in
  max_angular_speed: 2.0  # [rad/s]
  max_force: 80.0         # [N] force bound of the arm stand-in
  finger_force: 40.0      # [N] per finger
  finger_speed: 0.1       # [m/s] per finger
force_sensor:             # the wrist force-torque sensor on ft_sensor/wrench (the nodes' force)
  noise_force: 0.1        # [N] white noise std of Fx, Fy (a Robotiq FT 300-S's signal noise)
  noise_torque: 0.005     # [N m] of Tz
  bias_force: 0.3         # [N] std of the constant bias of Fx, Fy, drawn once a world: tare it
  bias_torque: 0.01       # [N m] of Tz
  rate: 100.0             # [Hz]
goal:
  rotation_centre: [0.0, -0.25]   # object frame at the initial pose [m]
  angle: 1.0471975511965976       # signed [rad], +60 degrees
