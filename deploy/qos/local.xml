<?xml version="1.0" encoding="UTF-8" ?>
<!-- The local deployment and the tests: every byte stays on this machine.
     UDPv4 on the loopback interface only (whitelist 127.0.0.1: every UDP
     locator, multicast included, is bound to lo); the initial peers on
     localhost find participants even where lo has no multicast.  Fast DDS's
     default would multicast discovery on every interface.

     Why no shared memory here: with the SHM transport, a process started in
     place of one that was SIGKILLed (a restarted learner or actor) was seen
     to miss messages for a long time - a restarted learner never received
     the envsim's data (tests/integration/distributed_test, 2 failures in
     8 runs), and its SHM port, left by the dead process, is the likely
     cause.  Loopback UDP passed the same tests 10 times in 10 at the same
     speed (obs -> action round trip p50 1.2 ms either way).  local_shm.xml
     keeps the SHM + loopback variant; since each process claims a fresh
     participant id (common/dds/dds.cc) it survives the fault soaks too
     (docs/operations.md), but UDP keeps the longer record. -->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tag_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>  <!-- participants per host -->
        <!-- Rollout bursts are megabytes; small default buffers drop datagrams
             (the kernel caps these at net.core.[rw]mem_max). -->
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tag_participant">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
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
