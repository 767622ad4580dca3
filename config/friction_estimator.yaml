# Parameters of the friction_estimator node, matching config/scenarios/default.yaml.
# ros2 run tecpush_ros friction_estimator --ros-args --params-file config/friction_estimator.yaml
#   -p use_sim_time:=true
friction_estimator:
  ros__parameters:
    object:
      polygon: [0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06]   # [m], object frame
    grid: 15                          # hypothesised supports: 15 x 15 over the footprint
    method: qp                        # qp (the paper's, piqp) or lp (Lynch's, HiGHS)
    pushes: 8                         # single-contact pushes along the perimeter
    push_distance: 0.05               # [m]
    edge_margin: 0.01                 # [m] contacts this far from the vertices
    mu_g_weight: 1.912                # [N] mu_g m g (0.3 x 0.65 kg x g): the weights' sum
    regularisation: 1.0e-6            # relative to the mean diagonal of the QP
    window: 2                         # finite-difference half window [frames]
    max_gap: 0.5                      # [s] longest gap in the tracked poses of a push
    time_limit: 1.0                   # [s] solver
    gripper:
      finger_radius: 0.01
      joints: [finger_1_joint, finger_2_joint]
    pusher: pusher                    # the pusher node's name
    push_timeout: 120.0               # [s] wall clock, per push
    frame_id: object
