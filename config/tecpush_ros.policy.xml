<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access-control policy of tecpush_ros (policy format 0.2.0, as sros2's policy.xsd).

  One enclave a process: each node with its helper node (the same context, so the same DDS
  participant).  Each profile lists exactly what the node publishes, subscribes to, serves
  and calls when the nodes run as `make demo` runs them (ns "/", the launch file's remapping
  pusher/wrench:=ft_sensor/wrench); test/test_reorient_node.py checks it against the graph
  the running nodes create, recording included (reorient subscribes to bag.topics while a
  trial is recorded).  /tf is published where tf2_ros is installed.  The demo enclave is the
  client that calls reorient (tools/demo.py, tecpush_ros.ros.client.Reorienter).

  Relative names are resolved in the profile's namespace, ~/ in the node's.  A deployment
  that remaps topics (the arm's controller instead of pybullet_sim) or adds clients (rviz2,
  ros2 bag record, the ros2 CLI) edits or adds profiles.  Usage: doc/security.md.
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/tecpush_ros/pybullet_sim">
      <profiles>
        <profile ns="/" node="pybullet_sim">
          <topics publish="ALLOW">
            <topic>/clock</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>/tf</topic>
            <topic>camera/color/camera_info</topic>
            <topic>camera/color/image_raw</topic>
            <topic>camera/depth/camera_info</topic>
            <topic>camera/depth/image_raw</topic>
            <topic>camera/pose</topic>
            <topic>ft_sensor/wrench</topic>
            <topic>gripper/joint_states</topic>
            <topic>joint_states</topic>
            <topic>pusher/pose</topic>
            <topic>sim/contact_wrench</topic>
            <topic>sim/object_pose</topic>
            <topic>sim/slip</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>gripper/command</topic>
            <topic>object/pose</topic>
            <topic>pusher/command</topic>
          </topics>
          <services reply="ALLOW">
            <service>sim/pause</service>
            <service>sim/reset</service>
            <service>sim/resume</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/tecpush_ros/pose_tracker">
      <profiles>
        <profile ns="/" node="pose_tracker">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>object/pose</topic>
            <topic>object/pose_in_gripper</topic>
            <topic>~/debug_image</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>camera/color/camera_info</topic>
            <topic>camera/color/image_raw</topic>
            <topic>camera/depth/image_raw</topic>
            <topic>camera/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/reacquire</service>
            <service>~/register_reference</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/tecpush_ros/tec_selector">
      <profiles>
        <profile ns="/" node="tec_selector">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>tec/candidates</topic>
            <topic>tec/selected</topic>
            <topic>tec/stroke</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>friction/support_points</topic>
            <topic>friction/support_samples</topic>
            <topic>goal_pose</topic>
            <topic>object/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/select</service>
            <service>~/select_next</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/tecpush_ros/pusher">
      <profiles>
        <profile ns="/" node="pusher">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>gripper/command</topic>
            <topic>pusher/command</topic>
            <topic>pusher/plan</topic>
            <topic>pusher/state</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>friction/support_points</topic>
            <topic>goal_pose</topic>
            <topic>gripper/joint_states</topic>
            <topic>object/pose</topic>
            <topic>pusher/pose</topic>
            <topic>tec/selected</topic>
            <topic>tec/stroke</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/stop</service>
          </services>
        </profile>
        <profile ns="/" node="_pusher_motion_services">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <services reply="ALLOW">
            <service>pusher/execute_tec</service>
            <service>pusher/go_to</service>
            <service>pusher/push_straight</service>
            <service>pusher/translate</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/tecpush_ros/friction_estimator">
      <profiles>
        <profile ns="/" node="friction_estimator">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>friction/com</topic>
            <topic>friction/markers</topic>
            <topic>friction/push</topic>
            <topic>friction/result</topic>
            <topic>friction/support_points</topic>
            <topic>friction/support_samples</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>ft_sensor/wrench</topic>
            <topic>gripper/joint_states</topic>
            <topic>object/pose</topic>
            <topic>pusher/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
        <profile ns="/" node="_friction_estimator_routine">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <services reply="ALLOW">
            <service>friction_estimator/cancel</service>
            <service>friction_estimator/estimate</service>
            <service>~/get_type_description</service>
          </services>
          <services request="ALLOW">
            <service>pose_tracker/reacquire</service>
            <service>pusher/push_straight</service>
            <service>pusher/set_parameters</service>
            <service>pusher/stop</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/tecpush_ros/reorient">
      <profiles>
        <profile ns="/" node="reorient">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>reorient/result</topic>
            <topic>reorient/state</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>camera/color/camera_info</topic>
            <topic>camera/color/image_raw</topic>
            <topic>camera/depth/image_raw</topic>
            <topic>camera/pose</topic>
            <topic>friction/com</topic>
            <topic>friction/markers</topic>
            <topic>friction/push</topic>
            <topic>friction/result</topic>
            <topic>friction/support_points</topic>
            <topic>friction/support_samples</topic>
            <topic>ft_sensor/wrench</topic>
            <topic>goal_pose</topic>
            <topic>gripper/command</topic>
            <topic>gripper/joint_states</topic>
            <topic>object/pose</topic>
            <topic>object/pose_in_gripper</topic>
            <topic>pusher/command</topic>
            <topic>pusher/plan</topic>
            <topic>pusher/pose</topic>
            <topic>pusher/state</topic>
            <topic>reorient/state</topic>
            <topic>sim/contact_wrench</topic>
            <topic>sim/object_pose</topic>
            <topic>sim/slip</topic>
            <topic>tec/candidates</topic>
            <topic>tec/selected</topic>
            <topic>tec/stroke</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
        <profile ns="/" node="_reorient_trial">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <services reply="ALLOW">
            <service>reorient</service>
            <service>reorient/cancel</service>
            <service>~/get_type_description</service>
          </services>
          <services request="ALLOW">
            <service>friction_estimator/cancel</service>
            <service>friction_estimator/estimate</service>
            <service>pose_tracker/register_reference</service>
            <service>pusher/execute_tec</service>
            <service>pusher/go_to</service>
            <service>pusher/set_parameters</service>
            <service>pusher/stop</service>
            <service>pusher/translate</service>
            <service>tec_selector/select</service>
            <service>tec_selector/select_next</service>
            <service>tec_selector/set_parameters</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/tecpush_ros/demo">
      <profiles>
        <profile ns="/" node="demo">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>friction/push</topic>
            <topic>pusher/pose</topic>
            <topic>reorient/state</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
          <services request="ALLOW">
            <service>friction_estimator/estimate</service>
            <service>reorient</service>
            <service>reorient/cancel</service>
            <service>reorient/set_parameters_atomically</service>
            <service>tec_selector/select</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
