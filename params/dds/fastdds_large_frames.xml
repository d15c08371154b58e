<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS 2.14 profile for camera frames up to 1280 x 720 rgb8 (2.76 MB) between processes on one
  computer: shared memory sized for such frames, UDP on the loopback interface only.

  Use: FASTRTPS_DEFAULT_PROFILES_FILE=<this file>, for the camera driver as well as for the nodes.
  Fast DDS reads it once per process, when the process creates its first participant. `ganav-ros
  launch` (where discovery stays on this host), the demo and the benchmarks set it themselves
  (`python -m ganav_ros.latency_bench` measures with and without it). For a robot with several
  computers it does not fit: its UDP transport never leaves this host.

  Why: Fast DDS's built-in shared-memory transport has a 512 kB segment. The segment belongs to the
  SENDER (it writes each message into its own segment; readers map that segment and take it from
  there). Without this profile most raw 640 x 480 rgb8 frames (922 kB) at 10 Hz are lost, and a
  camera driver without it keeps losing large frames even when every node has it. Such a driver
  still finds the nodes (discovery is UDP on 127.0.0.1 either way) and delivers small frames; of
  1280 x 720 rgb8 frames it loses most, on a loaded 2-core machine every one.

  What it sets:
  - Shared memory: a 32 MiB segment. A writer splits every sample into fragments of the smallest
    maxMessageSize among its transports, the UDP one's 65500 bytes (a dump of this transport's
    traffic shows a 1280 x 720 rgb8 frame as 43 messages of 64 kB), and the segment has to hold
    every fragment a reader has not taken yet: 32 MiB is about ten such frames in flight. The port
    queue (messages waiting for one reader) takes 1024 of them, the segment's 512 large fragments
    plus the small messages (odometry, discovery) that share the port. maxMessageSize here is set
    to hold a whole frame so this transport never is the smaller limit.
  - UDPv4 with an interface whitelist of 127.0.0.1: discovery and the fallback, bound to loopback.
    maxInitialPeersRange 32, as rmw_fastrtps sets for its own localhost transport: discovery
    announcements go to the first 32 participant ports on 127.0.0.1, one per ROS process.
  - useBuiltinTransports false: no transport on other interfaces from this profile.
  - Participant announcements every 1 s instead of 3 s (leaseAnnouncement; the lease stays 20 s).
    Two participants normally find each other within 0.1 s, but when the first exchange is missed
    (seen in a process that creates one participant after another, as the tests and `ganav-ros
    replay` do) they wait for the next periodic announcement: then about 1 s, not 3 s.

  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps_cpp (Jazzy) keeps these transports and
  appends two of its own: a default shared-memory transport (512 kB segment) and a UDPv4 transport
  used for sending. Frames still go through this profile's 32 MiB segment (a reader maps it while
  they arrive, see test/test_dds_profile.py), and the receive sockets stay on 127.0.0.1.

  Publication mode: rmw_fastrtps's default, SYNCHRONOUS, is the one to keep (leave
  RMW_FASTRTPS_PUBLICATION_MODE unset). With this profile both modes deliver every 1280 x 720
  frame at 10 and 30 Hz, publish() taking 1 to 4 ms either way; without it, ASYNCHRONOUS loses
  about two thirds of them where SYNCHRONOUS loses a quarter to a third, so SYNCHRONOUS is also the
  better mode for a driver that runs without this profile.
-->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>ganav_shm_large_frames</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
        <port_queue_capacity>1024</port_queue_capacity>
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>ganav_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxMessageSize>65500</maxMessageSize>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="ganav_large_frames" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>ganav_shm_large_frames</transport_id>
          <transport_id>ganav_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
