<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS config for everything on one host (CYCLONEDDS_URI=file://<this file>
  or TransportOptions::cyclone_config_uri). Loopback only, no multicast (lo has
  no MULTICAST flag); unicast discovery to 127.0.0.1 on the ports of participant
  indices 0..99 (a coordinator and up to 64 workers), the same well-known ports Fast DDS uses, so this matches
  deploy/dds/fastdds-loopback.xml for mixed-vendor runs. Loopback carries 64 KB
  datagrams, so a sample up to ~64 KB goes out as one datagram instead of fragments
  packed into 14,720-byte messages (Cyclone's default for Ethernet): every datagram
  wakes a receive thread on the other core (docs/PERFORMANCE.md).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>64000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>99</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="1MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
