# Kubernetes TEMPLATE for one hhadp training run (not applied on this machine:
# there is no cluster here; checked with python3 yaml and kubectl --dry-run=client).
#   kubectl apply -f deploy/k8s/hhadp.yaml        # then: kubectl logs deploy/hhadp-coordinator
# EDIT before use: image (must hold /usr/local/bin/hhadp and the tree's deploy/ and
# scenarios/ under /usr/local/share/hhadp, see docs/DEPLOY.md), HHADP_RUN_ID, the
# worker replicas, the storage class.
#
# Discovery: pod networks almost never carry IP multicast, so both vendors' configs
# below switch it off and use unicast to the coordinator's headless Service name
# (DNS -> the coordinator pod's IP). Workers only need the coordinator: it answers
# every worker it hears from (tests/multihost runs exactly this, "peers
# coordinator"). Fast DDS is UDP-only: pods do not share /dev/shm, and SHM between
# them would silently fail. Data then flows pod IP to pod IP on the ports in
# docs/DEPLOY.md; the Service's port list is documentation, a headless Service does
# no forwarding. UDP buffers: set net.core.rmem_max/wmem_max=4194304 on the nodes
# (deploy/sysctl/90-hhadp-udp.conf); it is not a namespaced "safe" sysctl.
apiVersion: v1
kind: ConfigMap
metadata:
  name: hhadp-config
  labels: {app.kubernetes.io/name: hhadp}
data:
  HHADP_RUN_ID: case1-k8s-1      # new run => new id (the DDS partition)
  HHADP_DOMAIN: "0"
  HHADP_DDS: fastdds             # or cyclone (then set HHADP_DDS_ARGS below)
  HHADP_DDS_ARGS: "--participant-profiles /etc/hhadp/dds/fastdds-peers.xml --participant-profile hhadp_peers"
  # HHADP_DDS_ARGS: "--cyclone-config file:///etc/hhadp/dds/cyclone-peers.xml"
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: hhadp-dds
  labels: {app.kubernetes.io/name: hhadp}
data:
  # The same content deploy/dds/make-peers-profiles.sh writes for the peer
  # "hhadp-coordinator" (the Service below, resolved by both vendors at start-up).
  fastdds-peers.xml: |
    <?xml version="1.0" encoding="UTF-8"?>
    <dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
      <profiles>
        <transport_descriptors>
          <transport_descriptor>
            <transport_id>hhadp_udp_peers</transport_id>
            <type>UDPv4</type>
            <sendBufferSize>4194304</sendBufferSize>
            <receiveBufferSize>4194304</receiveBufferSize>
            <maxInitialPeersRange>32</maxInitialPeersRange>
          </transport_descriptor>
        </transport_descriptors>
        <participant profile_name="hhadp_peers">
          <rtps>
            <userTransports><transport_id>hhadp_udp_peers</transport_id></userTransports>
            <useBuiltinTransports>false</useBuiltinTransports>
            <builtin>
              <metatrafficUnicastLocatorList><locator/></metatrafficUnicastLocatorList>
              <initialPeersList>
                <locator><udpv4><address>hhadp-coordinator</address></udpv4></locator>
              </initialPeersList>
            </builtin>
          </rtps>
        </participant>
      </profiles>
    </dds>
  cyclone-peers.xml: |
    <?xml version="1.0" encoding="UTF-8"?>
    <CycloneDDS xmlns="https://cdds.io/config">
      <Domain id="any">
        <General><AllowMulticast>false</AllowMulticast></General>
        <Discovery>
          <ParticipantIndex>auto</ParticipantIndex>
          <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
          <Peers><Peer address="hhadp-coordinator"/></Peers>
        </Discovery>
        <Internal>
          <SocketReceiveBufferSize min="4MB"/>
          <SocketSendBufferSize min="1MB"/>
        </Internal>
      </Domain>
    </CycloneDDS>
---
# Headless: the name resolves straight to the coordinator pod's IP, which is what
# DDS needs (it announces and expects pod IPs, no NAT). publishNotReadyAddresses:
# the name resolves as soon as the pod has an IP (the coordinator has no readiness
# probe to pass anyway).
apiVersion: v1
kind: Service
metadata:
  name: hhadp-coordinator
  labels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: coordinator}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: coordinator}
  ports:   # domain 0, participant index 0 (ports: docs/DEPLOY.md "Firewall")
    - {name: dds-discovery, port: 7410, protocol: UDP}
    - {name: dds-data, port: 7411, protocol: UDP}
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: hhadp-runs
  labels: {app.kubernetes.io/name: hhadp}
spec:
  accessModes: [ReadWriteOnce]
  resources: {requests: {storage: 2Gi}}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: hhadp-coordinator
  labels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: coordinator}
spec:
  replicas: 1                    # never more: one coordinator owns the table
  strategy: {type: Recreate}     # the old pod is gone before the new one resumes
  selector:
    matchLabels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: coordinator}
  template:
    metadata:
      labels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: coordinator}
    spec:
      containers:
        - name: coordinator
          image: registry.example.com/hhadp:0.1.0    # EDIT
          envFrom: [{configMapRef: {name: hhadp-config}}]
          # A restarted pod finds the checkpoint on the volume and resumes (sync mode:
          # same final table). After a completed run it exits 0; the Deployment then
          # restarts it and --resume finishes at once: delete the run when done.
          command: ["/bin/sh", "-c"]
          args:
            - |
              out="/var/lib/hhadp/$HHADP_RUN_ID"; resume=""
              [ -e "$out/checkpoint/checkpoint.bin" ] && resume=--resume
              # $HHADP_DDS_ARGS is split on spaces on purpose (two or four flags).
              exec /usr/local/bin/hhadp coordinator --scenario /usr/local/share/hhadp/scenarios/case1.toml \
                --run-id "$HHADP_RUN_ID" --dds "$HHADP_DDS" --domain "$HHADP_DOMAIN" \
                --mode async --iterations 20000 --checkpoint-every-s 60 --out "$out" \
                $HHADP_DDS_ARGS $resume
          resources:
            requests: {cpu: "1", memory: 1Gi}
          volumeMounts:
            - {name: runs, mountPath: /var/lib/hhadp}
            - {name: dds, mountPath: /etc/hhadp/dds, readOnly: true}
      terminationGracePeriodSeconds: 60   # SIGTERM: stop early, write the outputs
      volumes:
        - {name: runs, persistentVolumeClaim: {claimName: hhadp-runs}}
        - {name: dds, configMap: {name: hhadp-dds}}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: hhadp-worker
  labels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: worker}
spec:
  replicas: 4                    # scale at any time: kubectl scale deploy/hhadp-worker --replicas=8
  selector:
    matchLabels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: worker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: hhadp, app.kubernetes.io/component: worker}
    spec:
      initContainers:
        # Both vendors resolve the peer name once, when the participant starts; wait
        # until the coordinator's Service name resolves so that it is not dropped.
        - name: wait-for-coordinator
          image: registry.example.com/hhadp:0.1.0    # EDIT (any image with getent)
          command: ["/bin/sh", "-c", "until getent hosts hhadp-coordinator; do sleep 2; done"]
      containers:
        - name: worker
          image: registry.example.com/hhadp:0.1.0    # EDIT
          envFrom: [{configMapRef: {name: hhadp-config}}]
          env:
            - name: POD_NAME     # unique worker id per pod
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
          # The timeout makes a worker exit when the coordinator is gone (or moved to
          # a new pod IP); the kubelet restarts it and it resolves the name again.
          command: ["/bin/sh", "-c"]
          args:
            - |
              exec /usr/local/bin/hhadp worker --run-id "$HHADP_RUN_ID" --dds "$HHADP_DDS" \
                --domain "$HHADP_DOMAIN" --worker-id "$POD_NAME" --coordinator-timeout-s 120 \
                $HHADP_DDS_ARGS
          resources:
            requests: {cpu: "1", memory: 512Mi}
          volumeMounts:
            - {name: dds, mountPath: /etc/hhadp/dds, readOnly: true}
      terminationGracePeriodSeconds: 30
      volumes:
        - {name: dds, configMap: {name: hhadp-dds}}
