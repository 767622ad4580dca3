# Parameters of the pybullet_sim node (ros2 run tecpush_ros pybullet_sim --ros-args
# --params-file config/pybullet_sim.yaml). Keys match the node's declared parameters.
pybullet_sim:
  ros__parameters:
    scenario: default                 # name or file in config/scenarios or scenario_directories
    scenario_directories: ''          # more directories to read scenarios from, ':'-separated
    seed: 0
    friction_model: coulomb           # coulomb (at the feet, exact) or pybullet (cone friction)
    camera_mount: ''                  # wrist, fixed, or '' for the scenario's
    time_step: 0.004166666666666667   # [s], 1/240
    real_time_factor: 1.0             # 0 = as fast as the processes keep up
    fast:
      max_tracker_lead: 0.15          # [s] at 0, wait while ahead of the live tracker by more
    camera_rate: 16.7                 # [Hz]
    state_rate: 50.0                  # [Hz]
    clock_rate: 50.0                  # [Hz] /clock, the sim-time nodes' clock resolution
    table_frame: table
    camera_frame: camera_color_optical_frame
    diagnostics_period: 1.0           # [s] of wall time: /diagnostics with the real-time factor
    tcp_tilt_tolerance: 0.017453292519943295   # [rad] (1 deg) pusher/command z axis from straight down
