<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile "hhadp_discovery_client": discovery through a Fast
  DDS discovery server instead of multicast or peer lists; scales to many workers
  because participants learn about each other from the server only. Fast DDS
  only: Cyclone participants cannot use a discovery server (use the peers
  profiles for mixed deployments).
  Start the server first (fastdds-tools):   deploy/dds/discovery-server.sh
  (= fastdds discovery -i 0 -l 127.0.0.1 -p 11811). EDIT the address below to the
  server's host. The prefix is the one `fastdds discovery -i 0` uses
  (44.53.<id>.5f.45.50.52.4f.53.49.4d.41).
  Equivalent without this file: ROS_DISCOVERY_SERVER=127.0.0.1:11811.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hhadp_udp_ds</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hhadp_discovery_client">
      <rtps>
        <userTransports><transport_id>hhadp_udp_ds</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
