# One image for every role of the system (learner, envsim, actors, discovery
# server), built by the project's own setup script on Debian 12.
#   docker build -f deploy/Dockerfile -t tag-mappo .
#   docker compose -f deploy/compose.yaml up
FROM debian:12
WORKDIR /opt/tag
COPY . .
RUN bash deploy/setup.sh build && rm -rf /var/lib/apt/lists/*
ENTRYPOINT ["/opt/tag/deploy/container_entry.sh"]
