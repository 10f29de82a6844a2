<?xml version="1.0" encoding="UTF-8"?>
<!--
  Parallax default Cyclone DDS configuration (Cyclone DDS 0.10): this machine only.
  Used whenever CYCLONEDDS_URI is unset (parallax::dds::configure_environment()), by every
  test, benchmark and ddsperf run. Nothing leaves the loopback interface:
    * only interface lo, multicast disabled, discovery by unicast to 127.0.0.1;
    * participant index "auto" with room for 64 participants on one domain (agents, tests,
      tools), which fixes the unicast discovery ports a peer probes;
    * MaxMessageSize / FragmentSize raised to ~64 KB (defaults 14720 B / 1344 B): a 300 KB
      raw image then goes out in 5 fragments instead of ~230, which on loopback halves the
      latency of image-sized samples (see README, "DDS transport benchmark").
  Sockets: a transmit socket on 127.0.0.1 and Cyclone's two unicast receive sockets on 0.0.0.0
  (0.10.2 cannot bind those to the interface address; docs/DEVELOPING.md, "Sockets", and the
  test Sockets.AgentsListenOnlyWhereLoopbackXmlSays).
  For several machines use lan.xml instead.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <MaxRexmitMessageSize>65500B</MaxRexmitMessageSize>
      <FragmentSize>64000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
