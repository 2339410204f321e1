# actor: one UAV agent's policy as a DDS service (Eigen inference, no LibTorch).
tag_cc_library(NAME actor
  HDRS actor_node.h
  SRCS actor_node.cc
  DEPS tag::policy tag::dds tag::wire_checks tag::run_summary)

tag_cc_binary(NAME actor_cli OUTPUT_NAME actor SRCS actor_main.cc DEPS tag::actor CLI11::CLI11)
