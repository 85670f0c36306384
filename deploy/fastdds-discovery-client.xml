<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The site's discovery servers as a Fast DDS XML profile, instead of ROS_DISCOVERY_SERVER:
  every participant of a process that reads this file (FASTDDS_DEFAULT_PROFILES_FILE) is a
  client of the two servers, the primary first (its id 0), then the backup (its id 1).

  Install (docs/site.md): copy to /etc/pipe_conveyor_monitor/fastdds-discovery-client.xml,
  CHANGE the two addresses to the servers' (DISCOVERY_ADDRESS of each server's unit), and in
  /etc/pipe_conveyor_monitor/pipe-conveyor-monitor.env set
    FASTDDS_DEFAULT_PROFILES_FILE=/etc/pipe_conveyor_monitor/fastdds-discovery-client.xml
  and leave ROS_DISCOVERY_SERVER unset. For ros2 introspection on the site PC, a copy with
  SUPER_CLIENT in place of CLIENT.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="pipe_conveyor_site_client" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <locator>
                <udpv4>
                  <address>10.20.0.1</address>
                  <port>11811</port>
                </udpv4>
              </locator>
              <locator>
                <udpv4>
                  <address>10.20.0.2</address>
                  <port>11811</port>
                </udpv4>
              </locator>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
