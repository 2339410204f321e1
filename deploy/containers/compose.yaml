# The multi-host deployment as containers: the topology that
# tests/system/multihost_test.sh runs in network namespaces (learner, envsim
# and the 4 actors on three hosts, Discovery Server discovery), plus the
# discovery server itself.  tests/system/container_test.py starts it from this
# file with podman (a short run, actor 2 killed in its container).
#   docker compose -f deploy/containers/compose.yaml up --build
name: tag-mappo

x-service: &service
  image: tag-mappo:latest
  environment:
    TAG_DISCOVERY_SERVER: "10.231.0.10:11811"
  restart: "no"

services:
  discovery:
    <<: *service
    build:
      context: ../..
      dockerfile: deploy/containers/Dockerfile
    command: ["discovery-server", "10.231.0.10", "11811"]
    # As a container's first process it ignores SIGTERM; it stops on SIGINT.
    stop_signal: SIGINT
    networks:
      tagnet: {ipv4_address: 10.231.0.10}
  learner:
    <<: *service
    command: ["learner", "--run-dir", "/runs/compose", "--episodes", "5000", "--envs", "8"]
    volumes: ["runs:/runs"]
    depends_on: [discovery]
    networks:
      tagnet: {ipv4_address: 10.231.0.11}
  envsim:
    <<: *service
    command: ["envsim", "--envs", "8"]
    depends_on: [discovery]
    networks:
      tagnet: {ipv4_address: 10.231.0.12}
  actors:
    <<: *service
    command: ["actors", "4"]
    depends_on: [discovery]
    networks:
      tagnet: {ipv4_address: 10.231.0.13}

networks:
  tagnet:
    ipam:
      config:
        - subnet: 10.231.0.0/24

volumes:
  runs: {}
