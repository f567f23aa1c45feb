<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS config for several hosts on one LAN segment with working IP
  multicast (the Cyclone default discovery). Pick the interface if the host has
  several (<NetworkInterface name="eth0"/>); "auto" takes the first usable one.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface autodetermine="true"/></Interfaces>
      <AllowMulticast>true</AllowMulticast>
    </General>
    <Internal>
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="1MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
