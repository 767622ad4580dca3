# Parameters of the pose_tracker node (ros2 run tecpush_ros pose_tracker --ros-args
# --params-file config/pose_tracker.yaml). Keys match the node's declared parameters; the
# values suit the pybullet_sim wrist camera; the object comes from the scenario.
pose_tracker:
  ros__parameters:
    # The world (footprint, height, gripper, pusher friction, workspace, arm, goal) is not
    # here: it comes from the scenario (ros2 launch tecpush_ros reorient.launch.py
    # scenario:=NAME, demo --scenario, or python -m tecpush_ros.ros.world NAME for
    # ros2 run); without one, the node's defaults are the default scenario's.
    ratio: 0.75                       # Lowe's ratio test
    ransac_reproj_px: 3.0
    min_inliers: 15
    min_inlier_ratio: 0.25
    max_rms_px: 2.0
    n_features: 80                    # strongest SIFT keypoints per frame (0 = all)
    scale: 0.0                        # SIFT image scale, 0 = from the top's size at registration
    max_rigid_residual: 0.002         # [m] rigid-fit RMS on the top plane; more is lost
    max_speed: 0.5                    # [m/s] fastest plausible motion between tracked frames
    max_angular_speed: 4.0            # [rad/s]
    margin_px: 20                     # margin of the predicted search region
    predict: true
    refine: true                      # full resolution: dense alignment, LK from the prediction
    dense: true                       # finish each pose by dense alignment of the top
    predict_first: true               # LK from the predicted pose first, SIFT when it fails
    min_agreement: 0.3                # share of the top's cells that must match the reference
    coast: 0.5                        # [s] searched where the last motion leads after a loss
    full_fallback: true               # the paper's full-resolution SIFT on frames all else lost
    min_feature_spread: 0.35          # refuse a top whose keypoints cover too little of it
    matcher: bf                       # bf or flann (bench tracker measures both)
    robust: rho                       # homography estimator: rho, ransac or usac
    sync_tolerance: 0.002             # [s] colour/depth/camera-pose pairing
    max_pending: 4
    camera_on_wrist: true
    camera_in_tcp: [0.0, 0.0, -0.3, 0.0, 0.0, 0.0, 1.0]  # optical frame in the top-down TCP frame
    table_frame: table
    tcp_frame: tcp
    diagnostics_period: 1.0           # [s], wall clock
    camera_qos:
      reliability: reliable           # reliable (pybullet_sim) or best_effort (most drivers)
      depth: 10
