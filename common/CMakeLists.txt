tag_cc_library(NAME common
  HDRS status.h config_schema.h signals.h quantile.h
  SRCS config_schema.cc
  DEPS yaml-cpp)

# The actor policy as UAVs run it (Eigen, no LibTorch) and its weight blob.
tag_cc_library(NAME policy
  HDRS policy.h
  SRCS policy.cc
  DEPS tag::common Eigen3::Eigen)

# The receivers' checks of the wire contract's messages (no DDS).
tag_cc_library(NAME wire_checks
  HDRS wire_checks.h
  SRCS wire_checks.cc
  DEPS tag::common tag::idl)

# DDS helpers (Fast DDS participant from XML profiles, envelope writers and
# readers with drop counters); used by the service nodes only.
tag_cc_library(NAME dds
  HDRS dds/dds.h dds/topics.h
  SRCS dds/dds.cc
  DEPS tag::common tag::idl spdlog::spdlog)
