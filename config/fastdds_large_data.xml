<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for 640x480 rgb8 + 32FC1 camera frames (0.9-1.2 MB each) between processes
  on one machine: shared memory with a 32 MB segment (the default 0.5 MB segment cannot hold a
  frame, so Fast DDS falls back to fragmented UDP and loses frames), UDPv4 beside it for other
  hosts.  The nodes of tecpush_ros load it themselves when FASTRTPS_DEFAULT_PROFILES_FILE is not
  set (TECPUSH_DDS_PROFILE=0 turns that off); other processes that should see the camera at its
  full rate (rviz2, ros2 bag record) need it too.  A participant's lease is 3 s (announced every
  0.5 s): one that dies without leaving is out of the graph then.  Load it with:
    export FASTRTPS_DEFAULT_PROFILES_FILE=$(ros2 pkg prefix tecpush_ros)/share/tecpush_ros/config/fastdds_large_data.xml
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>tecpush_shm</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>tecpush_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="tecpush_large_data" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- a process that dies without leaving (SIGKILL) is out of the graph after 3 s, not
             Fast DDS's default 20 s: the pusher and the estimator stop a motion whose
             requester has gone (RequesterWatch); announced every 0.5 s, six chances a lease -->
        <discovery_config>
          <leaseDuration>
            <sec>3</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
      <userTransports>
        <transport_id>tecpush_shm</transport_id>
        <transport_id>tecpush_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
