# monitor_core: the Foxglove WebSocket server and the channels' JSON, no DDS
# (Boost.Beast, nlohmann-json).  monitor_node wires it to the DDS topics.
find_package(Boost 1.74 REQUIRED)
tag_cc_library(NAME monitor_core
  HDRS foxglove_server.h fleet_json.h
  SRCS foxglove_server.cc fleet_json.cc
  DEPS tag::common tag::messages Boost::headers nlohmann_json::nlohmann_json spdlog::spdlog
       Threads::Threads)

tag_cc_library(NAME monitor_node
  HDRS monitor_node.h
  SRCS monitor_node.cc
  DEPS tag::monitor_core tag::dds tag::wire_checks)

tag_cc_binary(NAME monitor_cli OUTPUT_NAME monitor SRCS monitor_main.cc
  DEPS tag::monitor_node CLI11::CLI11)
target_compile_definitions(monitor_cli PRIVATE
  TAG_MONITOR_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")
