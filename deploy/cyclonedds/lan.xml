<?xml version="1.0" encoding="UTF-8"?>
<!--
  Parallax multi-machine Cyclone DDS configuration (Cyclone DDS 0.10). NEVER used by tests.

  Usage, on every machine of the team (same domain id on all of them):
      export PARALLAX_DDS_INTERFACE=eth0          # the interface facing the other machines
      export CYCLONEDDS_URI=file://$PWD/deploy/cyclonedds/lan.xml
      parallax-robot --domain 7 ...              # or parallax run ...
  Cyclone expands ${VAR} in configuration files; PARALLAX_DDS_INTERFACE unset is an error
  (Cyclone refuses to start, Parallax exits 2 naming this file). To let Cyclone pick the
  interface itself (first multicast-capable, non-loopback one: right on single-homed
  machines only), delete the <Interfaces> block below.

  Discovery: SPDP multicast (default 239.255.0.1) where the network allows it. On networks
  without multicast (many Wi-Fi access points, cloud VMs), set AllowMulticast to false and
  list every machine in PARALLAX_DDS_PEERS (comma-separated host names or addresses), e.g.
      export PARALLAX_DDS_PEERS=192.168.1.10,192.168.1.11
  and uncomment the <Peers> block below (one <Peer> per machine, or a single Peer with the
  variable when there is only one other machine).

  Message and fragment sizes stay at ~8 KB fragments to avoid IP fragmentation storms on
  lossy links; raise them on a wired gigabit LAN with jumbo frames.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${PARALLAX_DDS_INTERFACE:?set PARALLAX_DDS_INTERFACE to the interface facing the other machines}"/>
      </Interfaces>
      <AllowMulticast>default</AllowMulticast>
      <MaxMessageSize>14720B</MaxMessageSize>
      <FragmentSize>8192B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>
      <!--
      <Peers>
        <Peer address="${PARALLAX_DDS_PEERS}"/>
      </Peers>
      -->
    </Discovery>
  </Domain>
</CycloneDDS>
