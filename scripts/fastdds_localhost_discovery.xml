<?xml version="1.0" encoding="UTF-8"?>
<!--
  Used by scripts/run_demo.sh (as FASTRTPS_DEFAULT_PROFILES_FILE, unless one is set already).
  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (no multicast), Fast DDS connects a newly started participant
  to an older one only at the older one's next periodic announcement: every 3 s by default, so a node could
  miss the first seconds of a run. Announcing every 0.25 s makes a late joiner see every running node within
  ~0.3 s. Only the announcement period changes; the discovery range stays what ROS sets. Other RMWs ignore
  this file.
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
  </profiles>
</dds>
