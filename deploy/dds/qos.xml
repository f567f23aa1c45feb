<?xml version="1.0" encoding="UTF-8"?>
<!--
  hhadp per-topic QoS: the ONE source of DDS QoS for every transport.
  * Fast DDS loads this file natively (DomainParticipantFactory::load_XML_profiles_file)
    and creates each endpoint from the named data_writer / data_reader profile.
  * Cyclone DDS 0.10 has no XML QoS profiles; transport/qos_profile.cpp parses the
    subset used here (reliability kind + max_blocking_time, durability kind, history
    kind/depth, resource limits) and builds a dds_qos_t from it. Anything else in
    this file affects Fast DDS only (publishMode, historyMemoryPolicy,
    allocated_samples).
  * The in-process transport honours durability and history depth (late joiners
    get the transient-local history).
  Rules:
  * Every profile states reliability, durability, history and resource limits
    explicitly (the parser refuses a profile that does not): the vendors' defaults
    differ (Fast DDS readers default to BEST_EFFORT, Fast writers to
    TRANSIENT_LOCAL, Fast allows 10 instances only).
  * depth <= max_samples_per_instance, max_instances * max_samples_per_instance <=
    max_samples, allocated_samples <= max_samples (Fast DDS refuses the endpoint otherwise).
  * historyMemoryPolicy stays PREALLOCATED_WITH_REALLOC: fastddsgen sizes unbounded
    sequences as 100 elements, and a fixed preallocation would refuse large samples.
  * publishMode SYNCHRONOUS: write() serializes and hands the datagrams to the
    kernel in the caller's thread (tens of microseconds for a 5 KB batch); it only
    waits when a KEEP_ALL history is full, and that is bounded by
    max_blocking_time. Only workers own KEEP_ALL writers, so the coordinator
    never waits longer than a send.
  * The partition (= run id) is set in code from TransportOptions::run_id.
  Topic names: hhadp_<Type>; type names hhadp::idl::<Type> (idl/hhadp.idl).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- RunAnnouncement (coordinator -> all). One unkeyed instance; a late-joining worker
         must get the announcement of the current run, so TRANSIENT_LOCAL + KEEP_LAST 1:
         the writer keeps only the latest announcement, never blocks. -->

    <!-- writer: latest announcement only -->
    <data_writer profile_name="hhadp.run_announcement.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>50000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader: a few, so a restart (new incarnation) between two takes is seen -->
    <data_reader profile_name="hhadp.run_announcement.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>4</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>50000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- WorkRequest (worker -> coordinator), @key worker_id. Credits are additive, so a
         lost request would lose credit: KEEP_ALL on both sides, nothing is evicted.
         The worker's writer may block up to 1 s when the coordinator falls 64
         requests behind (back-pressure on the worker, never on the coordinator). -->

    <!-- writer (worker): 64 unacknowledged requests per worker_id, up to 64 worker ids per transport (Fast DDS refuses to write a 65th key) -->
    <data_writer profile_name="hhadp.work_request.writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <!-- Fast DDS only: heartbeats every 20 ms (default 3 s). A KEEP_ALL writer keeps
           every sample until it is acknowledged, and readers acknowledge in answer to
           heartbeats; with the 3 s default the history filled and write() waited, which
           held a Fast DDS lease round trip at ~20-40 ms (ingest benchmark, 1 worker:
           1,600 -> 11,000-14,000 paths/s with this setting). Cyclone needs nothing. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader (coordinator): 4096 workers x 16 untaken requests each; the coordinator takes every loop, and a full instance only back-pressures that worker -->
    <data_reader profile_name="hhadp.work_request.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>16</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Lease (coordinator -> worker), @key worker_id. The coordinator must never block,
         so KEEP_LAST 64 per worker: a lease is evicted only when a worker has 64
         unacknowledged leases, i.e. it is dead or hopelessly slow, and the coordinator
         re-issues those paths after deadline_unix_ms anyway (so no work is lost). -->

    <!-- writer (coordinator): 4096 workers x 64 leases -->
    <data_writer profile_name="hhadp.lease.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>262144</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>50000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader (worker): sees every worker's leases (acts on its own worker_id) -->
    <data_reader profile_name="hhadp.lease.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>262144</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- ObservationBatch (worker -> coordinator). This is the bulk data (~3,300 batches/s
         of ~300 observations at full rate). KEEP_ALL both sides: observations are
         never evicted. The coordinator's reader holds 16384 batches (~5 s at full
         rate, ~80 MB worst case); when it is full the reliable protocol stops
         acknowledging, the worker's writer fills (1024 batches) and its write()
         blocks up to 2 s: back-pressure lands on the workers, not on the coordinator.
         A write that still times out is counted in TransportStats.publish_failures
         and the lease is re-issued after its deadline. -->

    <!-- writer (worker) -->
    <data_writer profile_name="hhadp.observation_batch.writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <!-- Fast DDS only: heartbeats every 20 ms (default 3 s). A KEEP_ALL writer keeps
           every sample until it is acknowledged, and readers acknowledge in answer to
           heartbeats; with the 3 s default the history filled and write() waited, which
           held a Fast DDS lease round trip at ~20-40 ms (ingest benchmark, 1 worker:
           1,600 -> 11,000-14,000 paths/s with this setting). Cyclone needs nothing. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader (coordinator) -->
    <data_reader profile_name="hhadp.observation_batch.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>16384</max_samples_per_instance>
          <allocated_samples>1024</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- TableChunk (coordinator -> workers). TRANSIENT_LOCAL so a late-joining worker gets
         the latest table. Unkeyed, KEEP_LAST 512 on the writer: the durable history
         must hold the newest full snapshot (chunk_count chunks) plus every delta
         published since. With 32 KB chunks 512 samples are 16 MB; a table of up to
         256 chunks (1M cells of 8 bytes) leaves room for 256 deltas, so the
         coordinator must publish a new snapshot at least every 256 deltas (or fewer
         if its snapshot has more chunks: snapshot chunks + deltas since <= 512).
         KEEP_LAST means the coordinator never blocks; a reader that falls more than
         512 chunks behind loses the oldest ones, which it sees as a version gap
         (from_version != its replica version) and it then waits for the next
         snapshot. The eviction is therefore never silent to the application. -->

    <!-- writer (coordinator) -->
    <data_writer profile_name="hhadp.table_chunk.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>512</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>512</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>512</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>50000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <!-- Fast DDS only: heartbeats every 50 ms (default 3 s), so readers acknowledge
           within a few tens of ms and the coordinator's paced snapshot windows
           (Transport::table_chunks_acknowledged) follow each other without waiting for
           a 3 s heartbeat. Cyclone's writers need no setting. -->
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader (worker): KEEP_ALL, at most 512 samples, so a late joiner can hold the
         whole durable history. KEEP_ALL, not KEEP_LAST: a reader acknowledges a sample
         when it is in its history, not when the worker has taken it, so a KEEP_LAST
         reader of a worker busy for a moment would overwrite acknowledged chunks of a
         paced snapshot it has not taken yet (seen: 4573 of 5000 chunks). A full KEEP_ALL
         reader refuses the sample instead, the writer keeps it unacknowledged and
         resends it, and the coordinator holds the next snapshot window back. -->
    <data_reader profile_name="hhadp.table_chunk.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>512</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>512</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Heartbeat (everyone -> everyone), @key sender_id. Periodic state: only the latest
         per sender matters and the next one replaces a lost one, so BEST_EFFORT,
         VOLATILE, KEEP_LAST 1 per sender. Never blocks, never retransmits. -->

    <!-- writer -->
    <data_writer profile_name="hhadp.heartbeat.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16</max_samples>
          <max_instances>16</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader: the latest heartbeat of up to 4096 senders -->
    <data_reader profile_name="hhadp.heartbeat.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Control (coordinator or operator -> all). Rare and important: RELIABLE. VOLATILE,
         so a worker that joins later does not act on an old stop/checkpoint.
         KEEP_LAST 32: the writer never blocks. -->

    <!-- writer -->
    <data_writer profile_name="hhadp.control.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>32</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>50000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <!-- reader -->
    <data_reader profile_name="hhadp.control.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>32</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
