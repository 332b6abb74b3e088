<?xml version="1.0" encoding="UTF-8"?>
<!-- loopback_only.xml: Fast DDS sends and listens on 127.0.0.1 (UDP) and shared memory only.
     Use it for every ROS 2 process on the yard host, and leave the discovery range at
     its default (measured: test/dds/test_security.py::test_a_stranger_on_another_host):
       export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/loopback_only.xml
       export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT   (or unset it)
     Never combine it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: rmw_fastrtps then adds
     UDP and shared-memory transports of its own beside these, and the node listens on
     0.0.0.0 and every interface's address again. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="loopback_only" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_loopback</transport_id>
        <transport_id>shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
