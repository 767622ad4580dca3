# Parameters of the pusher node that are its own (the world comes from the scenario).
# Keys match the node's declared parameters (SI units, radians).
# ros2 run tecpush_ros pusher --ros-args --params-file config/pusher.yaml -p use_sim_time:=true
pusher:
  ros__parameters:
    # The world (footprint, height, gripper, pusher friction, workspace, arm, goal) is not
    # here: it comes from the scenario (ros2 launch tecpush_ros reorient.launch.py
    # scenario:=NAME, demo --scenario, or python -m tecpush_ros.ros.world NAME for
    # ros2 run); without one, the node's defaults are the default scenario's.
    supports:                         # replaced by friction/support_points when it arrives
      points: [0.07, 0.05, -0.07, 0.05, -0.07, -0.05, 0.07, -0.05]    # [m], object frame
      weights: [0.478074, 0.478074, 0.478074, 0.478074]               # mu_g N_i [N]
    gripper:
      joints: [finger_1_joint, finger_2_joint]   # gripper/joint_states summed to the stroke
    max_speed: 0.25                   # [m/s] no plan moves the TCP faster
    max_angular_speed: 2.0            # [rad/s]
    motion:
      push_speed: 0.02                # [m/s] farthest footprint vertex (TEC), finger (others)
      travel_speed: 0.25              # [m/s] free travel, approach to slow_distance, retreat
      approach_speed: 0.02            # [m/s] the last slow_distance of the approach
      slow_distance: 0.005            # [m]
      angular_speed: 1.5              # [rad/s] free motions (3/4 of the turn-rate limit)
      stroke_speed: 0.05              # [m/s] jaw
      contact_gap: 0.002              # [m] last closing done at contact_speed
      contact_speed: 0.004            # [m/s]
      settle_time: 0.3                # [s] hold in contact before the push
      approach_distance: 0.03         # [m]
      retreat_distance: 0.03          # [m]
      clearance: 0.01                 # [m] per finger while approaching
      push_height: 0.012              # [m] fingertips above the table: TEC arcs, translations
      straight_push_height: 0.005     # [m] and straight (estimation) pushes
      transfer_height: 0.09           # [m] fingertips while travelling (above the top)
      transfer_clearance: 0.01        # [m] no lift where fingers keep this far off; 0: lift
    control_rate: 50.0                # [Hz] of setpoints, wall clock; start-up only
    straight:                         # ~/push_straight
      contact_point: [0.0, -0.06]     # [m], object frame, on the footprint's boundary
      distance: 0.05                  # [m] along the edge's inward normal
    translate:                        # ~/translate (ZMTEP)
      displacement: [0.05, 0.0]       # [m], table frame
    se2:                              # ~/go_to: any SE(2) goal by planned steps
      source: latest                  # of goal_pose and a set of se2.goal; goal_pose; parameters
      goal: [0.5, 0.0, 0.0]           # [m, m, rad], table frame
      min_margin: 0.05                # every step's sticking margin at least this
      margin_enough: 0.1              # a weakest margin above this scores no more
      step_cost: 0.05                 # score lost by each step after the first
      length_cost: 0.1                # score lost per metre of the object's path [1/m]
    watch:
      enabled: true                   # false: open loop (no tracker)
      abort_position: 0.005           # [m] object against the gripper
      abort_yaw: 0.08726646259971647  # [rad] (5 deg)
      abort_lost: 0.5                 # [s] without object/pose during a push
      max_pose_age: 0.5               # [s] an older object/pose cannot start a motion
      pose_wait: 2.0                  # [s] wall clock: a motion waits this long for a fresh one
      requester: true                 # stop a motion when a client of its service leaves
    table_frame: table
