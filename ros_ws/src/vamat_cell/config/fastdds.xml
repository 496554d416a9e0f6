<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS transports of every cell node (the launcher points FASTRTPS_DEFAULT_PROFILES_FILE and
  FASTDDS_DEFAULT_PROFILES_FILE here unless they are already set).

  Why: one capture is about 1.4 MB on the wire (colour and depth images in the response, the
  response again in its service event, and on the standard camera topics). Fast DDS's default
  shared-memory segment holds 0.5 MB per participant, so most of it fell back to fragmented UDP
  on the loopback: a capture with the recorder listening took 22 ms instead of 10 ms. A larger
  segment keeps the cell's traffic in shared memory; UDPv4 stays for discovery and for any
  participant that cannot map the segment.

  A participant that dies without saying goodbye (kill -9, a segfault) leaves the graph when its
  lease ends: 4 s here instead of Fast DDS's 20 s, announced every second, so that a request lost
  with a crashed server is noticed and sent again soon (vamat_cell.core.service_calls).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>vamat_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>  <!-- bytes: about ten captures in flight -->
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>vamat_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="vamat_cell" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>vamat_shm</transport_id>
          <transport_id>vamat_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
