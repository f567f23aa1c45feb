<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile "hhadp_lan": coordinator and workers on several
  hosts of one LAN segment where IP multicast works. Discovery by multicast
  (239.255.0.1, the DDS default), data by unicast UDP between hosts and shared
  memory between processes on the same host.
  Buffers: 4 MB UDP send/receive (docs/DDS.md, vendor note 4). Set
  net.core.rmem_max/wmem_max >= 4194304 on every host or the kernel clamps them.
  Note: SHM leaves fastrtps_* files in /dev/shm when a process is killed; clean
  them with `fastdds shm clean`.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hhadp_udp_lan</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>hhadp_shm_lan</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hhadp_lan">
      <rtps>
        <userTransports>
          <transport_id>hhadp_shm_lan</transport_id>
          <transport_id>hhadp_udp_lan</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
