<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS (11.x) configuration for the interop test peer: loopback only.

  Use:  CYCLONEDDS_URI=file:///abs/path/to/cyclonedds-loopback.xml
  (peer.py and fake_node.py set this themselves when CYCLONEDDS_URI is unset.)

  - Only interface `lo`; no multicast at all (SPDP goes unicast to the peer list).
  - Peer 127.0.0.1 without a port: Cyclone sends SPDP to the standard RTPS unicast
    metatraffic ports of participant indices 0..MaxAutoParticipantIndex on 127.0.0.1,
    i.e. 7400 + 250*domain + 10 + 2*i, which is where RustDDS (and other Cyclone
    instances with ParticipantIndex auto) listen.
  - Domain Id="any": the domain id comes from the application (peer.py - -domain N).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
