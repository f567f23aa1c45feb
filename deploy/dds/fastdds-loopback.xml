<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile "hhadp_loopback": everything on one host, UDP only,
  no multicast (the loopback interface has no MULTICAST flag), no SHM (so no
  /dev/shm files are left behind by killed processes and the path is the same
  one Cyclone uses, which keeps mixed-vendor runs working).
  Use: TransportOptions{participant_profiles_file = this file,
                        participant_profile = "hhadp_loopback"}.
  Discovery: unicast to 127.0.0.1 on the well-known ports of participant ids
  0..31 (maxInitialPeersRange), so up to 32 participants per domain and host.
  Buffers: 4 MB UDP send/receive (docs/DDS.md, vendor note 4: large samples from Cyclone
  take seconds with the 208 KB kernel default; net.core.rmem_max must allow it).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hhadp_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hhadp_loopback">
      <rtps>
        <userTransports><transport_id>hhadp_udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
