tag_cc_library(NAME common
  HDRS status.h config_schema.h
  SRCS config_schema.cc
  DEPS yaml-cpp)
