<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile of `golf-swing track --processes` (golf_tracking.pipeline): a shared
     memory transport whose segment holds whole 640x480 images (the built-in one holds 512 KiB, so a
     bgr8 frame would go over loopback UDP in fragments), UDPv4 on the loopback interface only (the
     localhost-only discovery of the run) for discovery and anything else. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>golf_shm</transport_id>
      <type>SHM</type>
      <segment_size>67108864</segment_size>
      <maxMessageSize>4194304</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>golf_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="golf_swing_processes" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>golf_shm</transport_id>
        <transport_id>golf_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
