# One image for every role of the system (learner, envsim, actors, monitor,
# discovery server), in two stages: the first installs the build packages and
# compiles the services with the project's own setup script; the second holds
# only the run-time packages and the binaries (1.4 GB, against 3.5 GB for the
# single stage it replaces).
#   docker build -f deploy/containers/Dockerfile -t tag-mappo .
#   docker compose -f deploy/containers/compose.yaml up
# Without a registry (podman, a debootstrapped base): deploy/containers/image.py.
ARG BASE=debian:12

FROM ${BASE} AS build
WORKDIR /opt/tag
# Packages before sources: a change to the code rebuilds from the compile on.
COPY deploy/setup.sh deploy/setup.sh
RUN bash deploy/setup.sh packages build
# Only what the services are built from: a change to the tests or the docs
# does not invalidate the compile.
COPY CMakeLists.txt ./
COPY cmake cmake
COPY idl idl
COPY common common
COPY services services
# The learner's settings presets, compiled into the learner.
COPY deploy/configs/learner deploy/configs/learner
# ccache's files survive between builds of the image (BuildKit and podman).
RUN --mount=type=cache,target=/root/.cache/ccache bash deploy/setup.sh services

FROM ${BASE}
WORKDIR /opt/tag
COPY deploy/setup.sh deploy/setup.sh
RUN bash deploy/setup.sh packages runtime && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin
COPY --from=build /opt/tag/build/services/learner/learner \
                  /opt/tag/build/services/envsim/envsim_node \
                  /opt/tag/build/services/actor/actor \
                  /opt/tag/build/services/monitor/monitor bin/
COPY deploy/containers/entry.sh deploy/containers/alive.sh deploy/
COPY deploy/qos/make_profile.py deploy/qos/
COPY deploy/configs deploy/configs
COPY services/monitor/web web
ENTRYPOINT ["/opt/tag/deploy/entry.sh"]
