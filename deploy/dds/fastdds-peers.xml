<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile "hhadp_peers": hosts that cannot use multicast
  (clouds, routed networks, containers). Multicast is off: discovery is unicast
  to the listed peers, on the well-known ports of participant ids 0..31 of the
  domain (maxInitialPeersRange), which is where Cyclone participants listen too,
  so mixed Fast/Cyclone deployments discover each other this way.
  EDIT the initialPeersList: one <locator> per host (include the local host if
  other participants run on it). The two addresses below are the network
  namespace pair of tests/multihost (10.200.0.1 / 10.200.0.2).
  UDP only (no SHM): this is also the profile to use to simulate separate hosts
  with network namespaces on one machine, since /dev/shm is shared between them.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hhadp_udp_peers</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hhadp_peers">
      <rtps>
        <userTransports><transport_id>hhadp_udp_peers</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <!-- An empty unicast locator list (instead of none) switches multicast
               discovery off while letting Fast DDS pick the addresses. -->
          <metatrafficUnicastLocatorList><locator/></metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>10.200.0.1</address></udpv4></locator>
            <locator><udpv4><address>10.200.0.2</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
