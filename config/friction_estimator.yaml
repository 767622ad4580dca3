# Parameters of the friction_estimator node that are its own (the world: the scenario).
# ros2 run tecpush_ros friction_estimator --ros-args --params-file config/friction_estimator.yaml
#   -p use_sim_time:=true -r pusher/wrench:=ft_sensor/wrench
friction_estimator:
  ros__parameters:
    # The world (footprint, height, gripper, pusher friction, workspace, arm, goal) is not
    # here: it comes from the scenario (ros2 launch tecpush_ros reorient.launch.py
    # scenario:=NAME, demo --scenario, or python -m tecpush_ros.ros.world NAME for
    # ros2 run); without one, the node's defaults are the default scenario's.
    grid: 15                          # hypothesised supports: 15 x 15 over the footprint
    method: qp                        # qp (the paper's, piqp) or lp (Lynch's, HiGHS)
    pushes: 8                         # single-contact pushes along the perimeter
    push_distance: 0.05               # [m]
    edge_margin: 0.005                # [m] the finger this far clear of the ends of its edge
    mu_g_weight: 1.912                # [N] mu_g m g (0.3 x 0.65 kg x g) without a force signal
    scale:
      source: auto                    # mu_g m g from pusher/wrench where it comes, else above
    force:
      tare_window: 0.5                # [s] pusher/wrench tared on its mean before the routine
    cone:
      enabled: false                  # keep each pushing force in the pusher's friction cone
    regularisation: 1.0e-6            # relative to the mean diagonal of the QP
    window: 5                         # half window of the local slope fit of the twists [frames]
    max_gap: 0.5                      # [s] longest gap in the tracked poses of a push
    max_separation: 0.002             # [m] the finger's travel off its edge in a push
    time_limit: 5.0                   # [s] solver, wall clock (the LP: 0.3 s on 2 busy cores)
    bootstrap:                        # the estimate's uncertainty: friction/support_samples
      samples: 16                     # fits to the pushes resampled with replacement (0: none)
      seed: 0
    gripper:
      joints: [finger_1_joint, finger_2_joint]
    pusher: pusher                    # the pusher node's name
    tracker: pose_tracker             # the tracker node, asked to reacquire a lost object
    push_timeout: 120.0               # [s] wall clock, per push
    frame_id: object
    bag:
      directory: ''                   # record each routine as a rosbag2 here (empty: off)
      storage: mcap                   # or sqlite3
    figure: ''                        # PNG like the paper's Fig. 7 (empty: none)
    output_directory: ''              # files written go under it ('': the working directory)
