# common/: what every part shares, no DDS and no LibTorch (CTest
# library_layering checks it):
#   status, config_schema, signals, quantile   small utilities
#   agent_interface   the observation layout and the actions (sim <-> agents)
#   phases            the mobility phases and their schedule by episode
#   seeds             every seed of a run, from the run seed
#   policy            the actor policy as UAVs run it (Eigen) and its weight blob
#   action_choice     greedy / sampled / epsilon-greedy choice: one rule for all
#   wire_checks       the receivers' checks of the wire contract's messages
#   run_summary       the summary.json each service writes at exit
#   rollout/          the contract between simulator and learner: the shapes
#                     (EnvSpec and the state and graph layouts), the step
#                     record, the episode row, and their wire codec
#   dds/              Fast DDS helpers, for the service nodes only
tag_cc_library(NAME common
  HDRS status.h config_schema.h signals.h quantile.h agent_interface.h phases.h seeds.h
  SRCS config_schema.cc phases.cc seeds.cc
  DEPS yaml-cpp)

# The rollout contract between simulator and learner (no DDS, no protobuf).
tag_cc_library(NAME rollout
  HDRS rollout/env_spec.h rollout/step_record.h rollout/episode_row.h
  SRCS rollout/step_record.cc
  DEPS tag::common)

# The actor policy as UAVs run it (Eigen, no LibTorch), its weight blob, and
# how an agent chooses its action from it.
tag_cc_library(NAME policy
  HDRS policy.h action_choice.h
  SRCS policy.cc action_choice.cc
  DEPS tag::common Eigen3::Eigen)

if(NOT TAG_PYTHON_ONLY)  # what only the services need: message checks, summaries, DDS
# The receivers' checks of the wire contract's messages (no DDS).
tag_cc_library(NAME wire_checks
  HDRS wire_checks.h
  SRCS wire_checks.cc
  DEPS tag::common tag::messages)

# The rollout contract on the wire: StepRecord <-> RolloutStep, EpisodeRow
# <-> EpisodeMetrics (idl/messages.proto).
tag_cc_library(NAME rollout_codec
  HDRS rollout/rollout_codec.h
  SRCS rollout/rollout_codec.cc
  DEPS tag::rollout tag::messages tag::wire_checks)

# The summary.json a service writes at exit (nlohmann-json).
tag_cc_library(NAME run_summary
  HDRS run_summary.h
  SRCS run_summary.cc
  DEPS tag::common nlohmann_json::nlohmann_json)

# DDS helpers (Fast DDS participant from XML profiles, envelope writers and
# readers with drop counters, the thread id cache under Fast DDS's lock
# checks); used by the service nodes only.
tag_cc_library(NAME dds
  HDRS dds/dds.h dds/topics.h dds/thread_id_cache.h
  SRCS dds/dds.cc dds/thread_id_cache.cc
  DEPS tag::common tag::idl tag::run_summary spdlog::spdlog ${CMAKE_DL_LIBS})
endif()
