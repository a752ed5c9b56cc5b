<?xml version="1.0" encoding="UTF-8"?>
<!--
  Used by scripts/run_demo.sh (as FASTRTPS_DEFAULT_PROFILES_FILE, unless one is set already).
  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (no multicast), Fast DDS connects a newly started participant
  to an older one only at the older one's next periodic announcement: every 3 s by default, so a node could
  miss the first seconds of a run. Announcing every 0.25 s makes a late joiner see every running node within
  ~0.3 s. The discovery range stays what ROS sets. Other RMWs ignore this file.
  Reliable writers send a heartbeat every 50 ms instead of every 3 s: a reader acknowledges (and asks for what
  it missed) on a heartbeat, so a sample that reached a reader before that reader had matched its writer (sample
  0, published once the plant's writer has matched, the reader's own match may lag) is resent within ~50 ms,
  not after 3 s (a lockstep timeout); the KEEP_ALL writers release acknowledged messages 60 times sooner; and
  wait_for_all_acked returns in ~50 ms (measured: 0.05 s against 2.6-3.0 s).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="flexjoint_demo_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="flexjoint_demo_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
