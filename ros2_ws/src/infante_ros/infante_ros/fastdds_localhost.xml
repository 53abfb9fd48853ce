<?xml version="1.0" encoding="UTF-8" ?>
<!-- The INFANTE stack's "localhost only" for Fast DDS: every socket of every participant on the loopback.

     Why a profile: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps (Jazzy) keeps discovery on
     this machine but still opens two UDP sockets per participant on 0.0.0.0 and on the machine's own
     address. This profile replaces the built-in transports by a UDPv4 transport on 127.0.0.1 alone (its
     unicast sockets bound there, its multicast group joined on the loopback only) and shared memory; the
     scripts then run with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so that rmw applies it as it is
     (infante_ros.discovery.localhost_only). Checked by tests/test_sockets.py, which reads the sockets. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>infante_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>infante_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="infante_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>infante_udp_loopback</transport_id>
          <transport_id>infante_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
