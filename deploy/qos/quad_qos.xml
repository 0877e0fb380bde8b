<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The one place QoS is decided (docs/architecture.md#topics-and-qos). Generated once
  by hand from a table; edit here, code only picks profiles by name
  (components/dds/topics.hpp).

  Network: every participant uses loopback UDP only (whitelist 127.0.0.1) and
  discovers peers by unicast on 127.0.0.1: nothing multicasts on other
  interfaces, and no two processes share memory through Fast DDS.
  quad_participant_shm adds the shared-memory transport (transport
  comparisons only).

  Data-sharing is OFF for every topic and the default participant has no SHM
  transport: in Fast DDS 2.9.1 a writer killed with -9 while it holds a lock
  inside a reader's shared segment leaves that lock held for good, and the
  reading process dies 10 s later (docs/fault-tolerance.md#crash-containment).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>quad_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <!-- Every participant announces itself each leaseAnnouncement (1 s) to the
             discovery port of every participant id in this range on each initial peer,
             whether a participant is there or not. At 64 that was 64+ datagrams at once
             from each process's event thread (0.6-1.2 ms of CPU on this VM, traced;
             docs/realtime.md#scheduling). 20 covers the largest deployment (11 processes with
             the standbys, restarts reuse their id) and the tools beside it; a
             participant with a higher id is still discovered: its own announcements
             reach every id below 20. -->
        <maxInitialPeersRange>20</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>quad_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="quad_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports><transport_id>quad_udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- Tools (quadctl): short-lived participants that join and leave during a flight.
         leaseDuration 60 s: the stack's participants check a remote participant's lease
         first one lease after discovering it, and Fast DDS 2.9.1 aborts (PDP.cpp:1140
         assertion, kept on in Debian's build) when that check races the removal of a
         participant that just left. With a 5 s lease, a 5 s `quadctl status` left exactly
         then, and quad-attitude aborted in hover_test. A tool lives seconds, so its clean
         exit never meets the check. UDP only, like every participant. -->
    <participant profile_name="quad_participant_tool">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>60</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports><transport_id>quad_udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- The default plus the shared-memory transport, preferred by Fast DDS 2.9.1 for
         same-host peers (cost 0 against UDP 1): for transport comparisons only. -->
    <participant profile_name="quad_participant_shm">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>quad_shm</transport_id>
          <transport_id>quad_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- 1 kHz streams (true_state, imu, measured_state, disturbance_estimate): best effort, keep last 1.
         Their 3 ms deadline (components/dds/topics.hpp) is checked by every reader and writer itself, to the
         microsecond, and not configured here: Fast DDS 2.9.1 re-arms a DDS deadline on every sample by waking its
         event thread (DataReaderImpl::on_new_cache_change_added, DataWriterImpl), one wake-up per sample per
         endpoint, ~12 % of the stack's CPU at 1 kHz (docs/timing.md#deadlines). The slower topics keep theirs. -->
    <data_writer profile_name="stream_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- 1 kHz streams, reader side: keep last 32 so a burst after a stall reaches the listener whole (writers keep last 1) -->
    <data_reader profile_name="stream_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- trajectory reference, 100 Hz: reliable, transient local so a late joiner gets the newest, 20 ms deadline -->
    <data_writer profile_name="reference_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20900000</nanosec></period></deadline>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- trajectory reference, 100 Hz: reliable, transient local so a late joiner gets the newest, 20 ms deadline -->
    <data_reader profile_name="reference_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20900000</nanosec></period></deadline>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- attitude setpoint, 200 Hz: best effort, one owner chosen by the readers (hot standby; docs/fault-tolerance.md#hot-standby), 10 ms deadline, MANUAL_BY_TOPIC liveliness 100 ms (AUTOMATIC fails over only after ~2 s on 2.9.x) -->
    <data_writer profile_name="setpoint_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>10900000</nanosec></period></deadline>
        <ownership><kind>SHARED</kind></ownership>
        <ownershipStrength><value>10</value></ownershipStrength>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- attitude setpoint, 200 Hz: best effort, one owner chosen by the readers (hot standby; docs/fault-tolerance.md#hot-standby), 10 ms deadline, MANUAL_BY_TOPIC liveliness 100 ms (AUTOMATIC fails over only after ~2 s on 2.9.x) -->
    <data_reader profile_name="setpoint_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>10900000</nanosec></period></deadline>
        <ownership><kind>SHARED</kind></ownership>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration></liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- actuator commands, 1 kHz: best effort, one owner chosen by the readers (docs/fault-tolerance.md#hot-standby); its 3 ms deadline checked by our own code (see the streams); AUTOMATIC liveliness: the readers hand over on the owner's silence themselves, and MANUAL_BY_TOPIC re-armed a liveliness timer on every write and every sample -->
    <data_writer profile_name="actuator_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <ownershipStrength><value>10</value></ownershipStrength>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- actuator commands, reader side: as the writer -->
    <data_reader profile_name="actuator_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- every controller instance's output (SHARED) for the recorder: best effort, no deadline -->
    <data_writer profile_name="diag_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- every controller instance's output (SHARED) for the recorder: best effort, no deadline -->
    <data_reader profile_name="diag_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- control/select requests: reliable, transient local (a controller started later still sees them) -->
    <data_writer profile_name="command_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- control/select requests: reliable, transient local (a controller started later still sees them) -->
    <data_reader profile_name="command_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- control/status, 10 Hz: reliable, transient local. Depth 8 (0.8 s): a sample
         the reader's socket dropped (a stalled recorder: the hover_test of a fresh CI
         clone lost 1) is still in the history when the repair asks for it; with depth 1
         the next write replaced it first. A late joiner gets up to 8, newest last. -->
    <data_writer profile_name="status_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- control/status, 10 Hz: reliable, transient local, newest per writer. The topic
         is keyless with one writer per controller instance (up to four with standbys):
         depth 1 would let one writer's sample overwrite another's before the reader
         takes it (the recorder counted ~200 "lost" per flight); 8 holds them all. -->
    <data_reader profile_name="status_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- health, 2 Hz per component: reliable, volatile -->
    <data_writer profile_name="health_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- health, 2 Hz per component: reliable, volatile -->
    <data_reader profile_name="health_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
