# Default scenario: the paper's first experiment (IV-B, Fig. 6). A 3D-printed grid box on four
# feet at its corners, lead blocks placed so that the CoM is at the centroid (equal foot loads),
# turned by +60 degrees about a fixed rotation centre. SI units; object frame = footprint frame.
name: default
object:
  # Footprint, counter-clockwise or not, convex [m]; its centroid is the object-frame origin here.
  polygon: [[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]]
  height: 0.05            # [m]
  box_mass: 0.25          # [kg], printed box without lead, uniform over the footprint
  feet:
    positions: [[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]]   # [m]
    radius: 0.006         # [m]
    height: 0.004         # [m]
  lead_blocks:
    grid: [3, 4]          # rows (along y), columns (along x) over the bounding box
    cells: [[1, 1], [1, 2]]   # (row, col) of each block
    mass: 0.2             # [kg] per block
  texture: procedural     # SIFT-trackable top texture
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
workspace:
  x: [0.25, 0.85]         # table frame [m]
  y: [-0.40, 0.40]
goal:
  rotation_centre: [0.0, -0.25]   # object frame at the initial pose [m]
  angle: 1.0471975511965976       # signed [rad], +60 degrees
