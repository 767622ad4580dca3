# Parameters of the reorient node (one re-orientation trial a call of reorient).
# ros2 run tecpush_ros reorient --ros-args --params-file config/reorient.yaml -p use_sim_time:=true
reorient:
  ros__parameters:
    # The world (footprint, height, gripper, pusher friction, workspace, arm, goal) is not
    # here: it comes from the scenario (ros2 launch tecpush_ros reorient.launch.py
    # scenario:=NAME, demo --scenario, or python -m tecpush_ros.ros.world NAME for
    # ros2 run); without one, the node's defaults are the default scenario's.
    goal:
      source: parameters              # or goal_pose (the latest) or pose (goal.pose): pusher/go_to
      pose: [0.5, 0.0, 0.0]           # [m, m, rad] table frame, with source pose
      token: ''                       # a client's, set with its goal (ros/client.py)
      hold: 10.0                      # [s] a goal set with a token waits this long for its trial
    estimate: auto                    # auto (when no estimate is held), always, never
    register: auto                    # register the tracker first, unless it is tracking
    max_pose_age: 1.0                 # [s] a fresher object/pose means it is tracking
    success:
      max_yaw_error_deg: 5.0          # the paper's criteria
      max_slip_mm: 5.0
    settle_time: 1.0                  # [s] at most, for the object to come to rest
    progress_period: 0.5              # [s] wall clock: reorient/state during a trial
    max_configurations: 3             # pusher refused the plan: the next configurations in turn
    max_corrections: 2                # pusher/go_to the goal again while it is missed (0: open loop)
    correction:
      yaw_tolerance_deg: 0.3          # a larger tracked yaw error is corrected
      position_tolerance_mm: 0.7      # a larger tracked position error is corrected
    nodes:
      tracker: pose_tracker
      estimator: friction_estimator
      selector: tec_selector
      pusher: pusher
    timeouts:                         # [s], wall clock
      register: 30.0
      estimate: 900.0
      select: 60.0
      execute: 600.0
    table_frame: table
    bag:
      directory: bags                 # each trial a rosbag2 here (empty: no recording)
      storage: mcap                   # or sqlite3
      image_every: 50                 # one camera image in 50, 3 s apart (0: none)
      topics: [camera/color/image_raw, camera/depth/image_raw, camera/color/camera_info,
               camera/pose, object/pose, object/pose_in_gripper, sim/object_pose,
               sim/contact_wrench, sim/slip, ft_sensor/wrench, pusher/pose, pusher/command, pusher/state,
               pusher/plan, gripper/joint_states, gripper/command, tec/selected, tec/stroke,
               tec/candidates, friction/support_points, friction/support_samples,
               friction/com, friction/markers, friction/push, friction/result, goal_pose,
               reorient/state, reorient/result, /clock]
    output_directory: ''              # files written go under it ('': the working directory)
