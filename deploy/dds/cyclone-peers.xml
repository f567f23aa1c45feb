<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS config for hosts without multicast: unicast discovery to the listed
  peers on the ports of participant indices 0..31 (the same well-known ports as
  deploy/dds/fastdds-peers.xml, so mixed-vendor deployments discover each other).
  EDIT the peers (one per host; include this host if other participants run on
  it). The addresses below are the netns pair of tests/multihost.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="10.200.0.1"/>
        <Peer address="10.200.0.2"/>
      </Peers>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="1MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
