<?xml version="1.0" encoding="UTF-8" ?>
<!-- Variant of local.xml with the shared-memory transport first.  A
     process started in place of a SIGKILLed one used to take its
     participant id and so its ports, which the kill could leave wedged;
     each process now claims an id unused since the last cleanup
     (common/dds/dds.cc).  Every byte stays on this machine.
     Shared memory, and UDPv4 only on the loopback interface (whitelist
     127.0.0.1: every UDP locator, multicast included, is bound to lo); the
     initial peers on localhost find participants even where lo has no
     multicast.  Fast DDS's default would multicast discovery on every
     interface.  No locator lists are given, so each transport (SHM and
     loopback UDP) contributes its own. -->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tag_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>  <!-- 4 MB: 3x the throughput of 512 KB -->
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>tag_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- participants per host: each process claims a participant id not used
             since the last cleanup (common/dds/dds.cc), so after restarts ids
             go past the first few; 120 is Fast DDS's limit. -->
        <maxInitialPeersRange>120</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tag_participant">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tag_shm</transport_id>
          <transport_id>tag_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- A dead process is unmatched within about a second; ten
                 announcements a lease, so that a live one is dropped only
                 if all ten are lost (at 20 % loss four a lease dropped live
                 actors). -->
            <leaseDuration><sec>1</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
