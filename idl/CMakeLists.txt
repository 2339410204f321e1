# The wire contract, generated at build time into the build tree (never
# committed), in two targets so that code which only reads and checks
# messages needs no DDS:
#   tag::messages  the protobuf payloads (protoc, from messages.proto)
#   tag::idl       the DDS topic type that carries them (fastddsgen, from
#                  envelope.idl), for the DDS helpers (common/dds)
set(TAG_GEN_DIR ${PROJECT_BINARY_DIR}/generated)
set(TAG_IDL_OUT ${TAG_GEN_DIR}/idl)
file(MAKE_DIRECTORY ${TAG_IDL_OUT})

find_program(TAG_FASTDDSGEN fastddsgen REQUIRED)
set(TAG_ENVELOPE_SRCS
  ${TAG_IDL_OUT}/envelope.cxx ${TAG_IDL_OUT}/envelope.h
  ${TAG_IDL_OUT}/envelopePubSubTypes.cxx ${TAG_IDL_OUT}/envelopePubSubTypes.h)
add_custom_command(
  OUTPUT ${TAG_ENVELOPE_SRCS}
  COMMAND ${TAG_FASTDDSGEN} -replace -d ${TAG_IDL_OUT} ${CMAKE_CURRENT_SOURCE_DIR}/envelope.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/envelope.idl
  COMMENT "fastddsgen envelope.idl"
  VERBATIM)

add_library(tag_messages STATIC messages.proto)
add_library(tag::messages ALIAS tag_messages)
protobuf_generate(TARGET tag_messages LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${TAG_IDL_OUT})
target_include_directories(tag_messages PUBLIC ${TAG_GEN_DIR} ${TAG_IDL_OUT})
target_link_libraries(tag_messages PUBLIC protobuf::libprotobuf)

add_library(tag_idl STATIC ${TAG_ENVELOPE_SRCS})
add_library(tag::idl ALIAS tag_idl)
target_include_directories(tag_idl PUBLIC ${TAG_GEN_DIR} ${TAG_IDL_OUT})
target_link_libraries(tag_idl PUBLIC tag::messages fastrtps fastcdr)
