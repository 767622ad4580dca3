# Parameters of the tec_selector node that are its own (the world: the scenario).
# ros2 run tecpush_ros tec_selector --ros-args --params-file config/tec_selector.yaml
tec_selector:
  ros__parameters:
    # The world (footprint, height, gripper, pusher friction, workspace, arm, goal) is not
    # here: it comes from the scenario (ros2 launch tecpush_ros reorient.launch.py
    # scenario:=NAME, demo --scenario, or python -m tecpush_ros.ros.world NAME for
    # ros2 run); without one, the node's defaults are the default scenario's.
    supports:
      points: [0.07, 0.05, -0.07, 0.05, -0.07, -0.05, 0.07, -0.05]    # [m], object frame
      weights: [0.478074, 0.478074, 0.478074, 0.478074]               # mu_g N_i [N]
    sampling:
      resolution: 0.005
      edge_margin: 0.005
    concurrency_tolerance: 0.002
    require_normal_span: true
    verdict:                          # when a pair is achievable (README, "Sweeps")
      min_margin: 0.0                 # sticking margin at least this
      mu_p_factor: 1.0                # the test with mu_p times this
      max_concurrency_ratio: 0.0      # l_n1 ∩ l_n2 within this times L of l_g (0: no bound)
      max_force_ratio: 8.5            # least sticking contact force over the wrench (0: none)
    selection: point                  # point (the paper's) or robust (worst margin over the
                                      # point estimate and friction/support_samples)
    robust:
      mu_p_factors: [0.5]             # each distribution also at mu_p times these, in (0, 1]
    next:
      min_separation: 0.02            # [m] ~/select_next skips configurations this close
    frame_id: object
    png_path: ''
    output_directory: ''              # files written go under it ('': the working directory)
